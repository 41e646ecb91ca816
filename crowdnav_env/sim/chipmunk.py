"""Chipmunk (pymunk's C engine) driven directly: the crowd's space, and kernels' C calls.

pymunk's Python API costs about 1 us per ``Space.step`` and 3 us per batch read or write in
wrappers, against 0.3 us of C work for a handful of people, and about 20 us a person to build
a space's objects and as much to free them. So the crowd's space is built through the C
calls pymunk itself makes (:class:`CrowdSpace`, from pymunk's compiled module), and this
module hands numba kernels the three C functions a frame needs (``cpSpaceStep``,
``cpSpaceEachBody`` and pymunk's batch iterators), so a kernel steps many frames with no
Python in between. The calls are exactly those of pymunk's ``Space.step`` and
``pymunk.batch``, so the physics is the same bit for bit.

The batch structs (``pmBatchedData`` and its arrays) live in numpy memory, laid out by
cffi's own offsets, pointing at a numpy (rows, 4) array of x, y, vx, vy: pymunk's
iterators write it in place and nothing is allocated in C for it (pymunk 7.4 never frees a
``Buffer``'s arrays).
"""

from __future__ import annotations

import ctypes
import weakref

import numpy as np
import pymunk
import pymunk.batch
from pymunk._chipmunk import ffi, lib


def _address(name: str) -> int:
    return int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))


# Pointers are passed as size_t: the same register class on every 64-bit ABI numba targets.
#: ``cpSpaceStep(space, dt)``.
SPACE_STEP = ctypes.CFUNCTYPE(None, ctypes.c_size_t, ctypes.c_double)(_address("cpSpaceStep"))
#: ``cpSpaceEachBody(space, iterator, data)``.
EACH_BODY = ctypes.CFUNCTYPE(None, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_size_t)(
    _address("cpSpaceEachBody")
)
#: pymunk's batch iterators: write each body from the records / append it to them.
SET_BODIES = _address("pmSpaceBodySetIteratorFuncBatched")
GET_BODIES = _address("pmSpaceBodyGetIteratorFuncBatched")

_FIELDS = (pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY).value
_SPARE_ROWS = 8  # room past the bodies pymunk reports, so a batch read can never realloc
#: int64 words of a space's batch structs (``pmFloatArray``, ``pmIntArray``, ``pmBatchedData``).
BLOCK_WORDS = -(
    -(ffi.sizeof("pmFloatArray") + ffi.sizeof("pmIntArray") + ffi.sizeof("pmBatchedData")) // 8
)
#: Index of the float array's element count in a block viewed as int32.
COUNTER_INDEX = ffi.offsetof("pmFloatArray", "num") // 4
assert ffi.sizeof("int") == 4 and ffi.offsetof("pmFloatArray", "num") % 4 == 0


def record_rows(n_discs: int) -> int:
    """Rows of batch records a space of ``n_discs`` discs needs (its bodies and spare rows)."""
    return n_discs + 1 + _SPARE_ROWS


def _free(space: int, shapes: list[int], bodies: list[int]) -> None:
    """Free a space built by :class:`CrowdSpace`: the space first (its destructor wakes the
    bodies), then its shapes and bodies."""
    lib.cpSpaceFree(ffi.cast("cpSpace *", space))
    for shape in shapes:
        lib.cpShapeFree(ffi.cast("cpShape *", shape))
    for body in bodies:
        lib.cpBodyFree(ffi.cast("cpBody *", body))


class CrowdSpace:
    """A chipmunk space of static polygons and dynamic discs, with batch records.

    :param obstacles: convex polygons (k, 2) attached to one static body.
    :param positions: (H, 2) disc centres; ``radii``: (H,). Each disc has mass 1 and
        infinite moment (no rotation).
    :param iterations: the solver's iterations.
    :param records, block: memory for the batch records and structs (see :meth:`attach`);
        None allocates them.

    Built with the C calls pymunk makes for ``Space()``, ``space.iterations``,
    ``space.static_body``, ``Poly(static, vertices)``, ``Body(1, inf)``, ``body.position``,
    ``Circle(body, r)`` and ``space.add``, in the same order, so it simulates exactly as
    that pymunk space does, at a tenth of the cost (pymunk's Python objects cost about 20 us
    a person to build and as much to free). Freed when collected.

    ``records`` is (bodies, 4): x, y, vx, vy of every body in chipmunk's batch order (the
    static body too); ``rows`` is each disc's row. ``counter`` is the float array's element
    count, which a kernel zeroes before each batch pass (pymunk's ``set_space_bodies`` does
    the same). ``space`` and ``data`` are the addresses kernels take.
    """

    def __init__(
        self,
        obstacles: tuple[np.ndarray, ...],
        positions: np.ndarray,
        radii: np.ndarray,
        iterations: int = 10,
        records: np.ndarray | None = None,
        block: np.ndarray | None = None,
    ) -> None:
        space = lib.cpSpaceNew()
        lib.cpSpaceSetIterations(space, iterations)
        static = lib.cpBodyNewStatic()
        lib.cpSpaceAddBody(space, static)
        bodies, shapes = [static], []
        identity = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        polys = [lib.cpPolyShapeNew(static, len(v), v.tolist(), identity, 0.0) for v in obstacles]
        for poly in polys:
            lib.cpSpaceAddShape(space, poly)
        shapes += polys
        inf = float("inf")
        for i, (p, r) in enumerate(zip(positions.tolist(), radii.tolist(), strict=True)):
            body = lib.cpBodyNew(1.0, inf)
            lib.cpBodySetUserData(body, ffi.cast("void *", i + 1))  # its row marker
            lib.cpBodySetPosition(body, p)
            circle = lib.cpCircleShapeNew(body, r, (0.0, 0.0))
            lib.cpSpaceAddBody(space, body)
            lib.cpSpaceAddShape(space, circle)
            bodies.append(body)
            shapes.append(circle)
        as_int = [int(ffi.cast("uintptr_t", c)) for c in (space, *shapes, *bodies)]
        self.space = as_int[0]
        self.shapes = as_int[1 : 1 + len(shapes)]
        weakref.finalize(self, _free, self.space, self.shapes, as_int[1 + len(shapes) :])
        self._attach_records(len(bodies), len(positions), records, block)

    def _attach_records(
        self, n_bodies: int, n_discs: int, records: np.ndarray | None, block: np.ndarray | None
    ) -> None:
        capacity = n_bodies + _SPARE_ROWS
        self._ids = np.zeros(capacity, dtype=np.uintp)
        self.attach(
            np.zeros((capacity, 4)) if records is None else records,
            np.zeros(BLOCK_WORDS, dtype=np.int64) if block is None else block,
            n_bodies,
        )
        data = ffi.cast("pmBatchedData *", self.data)
        # One read of the row markers, then of positions and velocities.
        read = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        space = ffi.cast("cpSpace *", self.space)
        data.fields = pymunk.batch.BodyFields.BODY_ID.value
        lib.cpSpaceEachBody(space, read, data)
        if data.intArray.num != n_bodies:
            raise RuntimeError(
                f"chipmunk iterated {data.intArray.num} bodies, {n_bodies} were added"
            )
        markers = self._ids[:n_bodies].astype(np.int64)
        data.fields = _FIELDS
        data.floatArray.num = 0
        lib.cpSpaceEachBody(space, read, data)
        row = np.full(n_discs + 1, -1, dtype=np.int64)
        row[markers] = np.arange(n_bodies)  # the static body's marker is 0
        self.rows = row[1:]

    def attach(self, records: np.ndarray, block: np.ndarray, n_bodies: int | None = None) -> None:
        """Keep the batch records in ``records`` ((capacity, 4) float64, C-contiguous,
        capacity >= bodies + 8) and the batch structs in ``block`` ((BLOCK_WORDS,) int64):
        memory a caller owns, such as a vector env's rows of padded arrays. Moving a space's
        records (after the first call, with ``n_bodies`` None) copies the rows it holds."""
        n = len(self.records) if n_bodies is None else n_bodies
        if records.dtype != np.float64 or records.ndim != 2 or records.shape[1] != 4:
            raise ValueError(f"records must be (capacity, 4) float64, got {records.shape}")
        if not records.flags.c_contiguous or len(records) < n + _SPARE_ROWS:
            raise ValueError(f"records must be C-contiguous with >= {n + _SPARE_ROWS} rows")
        if block.dtype != np.int64 or block.shape != (BLOCK_WORDS,):
            raise ValueError(f"block must be ({BLOCK_WORDS},) int64, got {block.shape}")
        if n_bodies is None:
            records[:n] = self.records
        f_size, i_size = ffi.sizeof("pmFloatArray"), ffi.sizeof("pmIntArray")
        base = ffi.cast("char *", block.ctypes.data)
        floats = ffi.cast("pmFloatArray *", base)
        ints = ffi.cast("pmIntArray *", base + f_size)
        data = ffi.cast("pmBatchedData *", base + f_size + i_size)
        floats.arr = ffi.cast("cpFloat *", records.ctypes.data)
        floats.max = records.size
        floats.num = 0
        ints.arr = ffi.cast("uintptr_t *", self._ids.ctypes.data)
        ints.max = self._ids.size
        ints.num = 0
        data.floatArray, data.intArray, data.fields = floats, ints, _FIELDS
        self._records, self._block = records, block
        self.records: np.ndarray = records[:n]
        self.data: int = int(ffi.cast("uintptr_t", data))
        self.counter: np.ndarray = block.view(np.int32)[COUNTER_INDEX : COUNTER_INDEX + 1]

    def friction_and_elasticity(self) -> list[tuple[float, float]]:
        """(friction, elasticity) of every shape."""
        return [
            (
                lib.cpShapeGetFriction(ffi.cast("cpShape *", s)),
                lib.cpShapeGetElasticity(ffi.cast("cpShape *", s)),
            )
            for s in self.shapes
        ]
