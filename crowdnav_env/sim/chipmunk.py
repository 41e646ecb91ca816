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

import platform
import weakref

import numpy as np
import pymunk
import pymunk.batch
from pymunk._chipmunk import ffi, lib

from crowdnav_env.sim import chipmunk_kernels


def _address(name: str) -> int:
    return int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))


def _as_int(pointer: object) -> int:
    return int(ffi.cast("uintptr_t", pointer))


#: Addresses of the C functions a crowd's kernels call (:mod:`crowdnav_env.sim.native`):
#: ``cpSpaceStep(space, dt)``, ``cpSpaceEachBody(space, iterator, data)`` and pymunk's batch
#: iterators, which write each body from the records / append it to them.
SPACE_STEP = _address("cpSpaceStep")
EACH_BODY = _address("cpSpaceEachBody")
SET_BODIES = _address("pmSpaceBodySetIteratorFuncBatched")
GET_BODIES = _address("pmSpaceBodyGetIteratorFuncBatched")

_FIELDS = (pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY).value
_BODY_ID = pymunk.batch.BodyFields.BODY_ID.value
_SPARE_ROWS = 8  # room past the bodies pymunk reports, so a batch read can never realloc

#: Addresses of the C calls that add a disc (:func:`chipmunk_kernels.add_discs`) and that
#: free a space. A ``cpVect`` argument is passed as its two doubles: the same registers under
#: the System V x86-64 and the AArch64 ABIs. (Windows x64 passes it by reference: there the
#: discs are added through cffi, :data:`NATIVE_DISCS`.)
DISC_CALLS = tuple(
    _address(f)
    for f in (
        "cpBodyNew",
        "cpBodySetUserData",
        "cpBodySetPosition",
        "cpCircleShapeNew",
        "cpSpaceAddBody",
        "cpSpaceAddShape",
    )
)
#: chipmunk's original contact solver, chosen explicitly: pymunk 7.4 also has an AVX2 one,
#: picked by CPU under ``SolverMode.AUTO`` (which pymunk means to make its default), that
#: orders contacts differently, so a crowd would differ between CPUs. None before pymunk 7.4,
#: which has only the original.
CONTACT_SOLVER: int | None = getattr(lib, "CP_CONTACT_SOLVER_BASELINE", None)
#: ``cpPolyShapeNewRaw`` and ``cpSpaceAddShape``: :func:`chipmunk_kernels.add_boxes`.
BOX_CALLS = (_address("cpPolyShapeNewRaw"), _address("cpSpaceAddShape"))
FREE_CALLS = tuple(_address(f) for f in ("cpSpaceFree", "cpShapeFree", "cpBodyFree"))
#: Addresses of the C calls that make an empty space (:func:`chipmunk_kernels.new_space`):
#: ``cpSpaceNew``, ``cpSpaceSetContactSolver`` (0 before pymunk 7.4: none),
#: ``cpSpaceSetIterations``, ``cpBodyNewStatic`` and ``cpSpaceAddBody``.
SPACE_CALLS = np.array(
    [
        _address("cpSpaceNew"),
        _address("cpSpaceSetContactSolver") if CONTACT_SOLVER is not None else 0,
        _address("cpSpaceSetIterations"),
        _address("cpBodyNewStatic"),
        _address("cpSpaceAddBody"),
    ],
    dtype=np.int64,
)
NATIVE_DISCS = platform.system() != "Windows" and platform.machine().lower() in (
    "x86_64",
    "amd64",
    "aarch64",
    "arm64",
)

# The batch structs (pmFloatArray, pmIntArray, pmBatchedData) one after the other in a block
# of int64 words: byte offsets of their fields.
_F_SIZE, _I_SIZE = ffi.sizeof("pmFloatArray"), ffi.sizeof("pmIntArray")
_DATA = _F_SIZE + _I_SIZE
_INT32_AT = {
    "floats.num": ffi.offsetof("pmFloatArray", "num"),
    "floats.max": ffi.offsetof("pmFloatArray", "max"),
    "ints.num": _F_SIZE + ffi.offsetof("pmIntArray", "num"),
    "ints.max": _F_SIZE + ffi.offsetof("pmIntArray", "max"),
    "fields": _DATA + ffi.offsetof("pmBatchedData", "fields"),
}
_POINTER_AT = {
    "floats.arr": ffi.offsetof("pmFloatArray", "arr"),
    "ints.arr": _F_SIZE + ffi.offsetof("pmIntArray", "arr"),
    "data.floatArray": _DATA + ffi.offsetof("pmBatchedData", "floatArray"),
    "data.intArray": _DATA + ffi.offsetof("pmBatchedData", "intArray"),
}
assert ffi.sizeof("int") == 4 and all(v % 4 == 0 for v in _INT32_AT.values())
assert ffi.sizeof("void *") == 8 and all(v % 8 == 0 for v in _POINTER_AT.values())
#: int64 words of a space's batch structs.
BLOCK_WORDS = -(-(_DATA + ffi.sizeof("pmBatchedData")) // 8)
#: Index of the float array's element count in a block viewed as int32.
COUNTER_INDEX = _INT32_AT["floats.num"] // 4
#: Where :meth:`CrowdSpace.attach` writes a block's fields, for compiled code
#: (:func:`chipmunk_kernels.point_block`): int32 indices of floats.num, floats.max, ints.num,
#: ints.max and fields, int64 indices of floats.arr, ints.arr, data.floatArray and
#: data.intArray, then the byte offsets of the int array struct and of the batched data.
BLOCK_LAYOUT = np.array(
    [
        *(
            _INT32_AT[k] // 4
            for k in ("floats.num", "floats.max", "ints.num", "ints.max", "fields")
        ),
        *(
            _POINTER_AT[k] // 8
            for k in ("floats.arr", "ints.arr", "data.floatArray", "data.intArray")
        ),
        _F_SIZE,
        _DATA,
    ],
    dtype=np.int64,
)
#: The batch fields a crowd reads and writes (positions, velocities), and the body ids'.
FIELDS, BODY_ID_FIELD = _FIELDS, _BODY_ID


def record_rows(n_discs: int) -> int:
    """Rows of batch records a space of ``n_discs`` discs needs (its bodies and spare rows)."""
    return n_discs + 1 + _SPARE_ROWS


def _free(space: int, shapes: np.ndarray, bodies: np.ndarray) -> None:
    """Free a space built by :class:`CrowdSpace`: the space first (its destructor wakes the
    bodies), then its shapes and bodies."""
    chipmunk_kernels.free_space(space, shapes, bodies, *FREE_CALLS)


class CrowdSpace:
    """A chipmunk space of static polygons and dynamic discs, with batch records.

    :param obstacles: convex polygons (k, 2) attached to one static body.
    :param positions: (H, 2) disc centres; ``radii``: (H,). Each disc has mass 1 and
        infinite moment (no rotation).
    :param iterations: the solver's iterations.
    :param records, block: memory for the batch records and structs (see :meth:`attach`);
        None allocates them.
    :param native_discs: add the discs in one compiled call (default where the ABI allows,
        :data:`NATIVE_DISCS`) rather than through cffi; the space is the same.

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
        native_discs: bool = NATIVE_DISCS,
    ) -> None:
        space, static = chipmunk_kernels.new_space(iterations, CONTACT_SOLVER or 0, SPACE_CALLS)
        identity = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        body = ffi.cast("cpBody *", static)
        polys = [lib.cpPolyShapeNew(body, len(v), v.tolist(), identity, 0.0) for v in obstacles]
        for poly in polys:
            lib.cpSpaceAddShape(ffi.cast("cpSpace *", space), poly)
        self.space: int = space
        h = len(positions)
        bodies = np.empty(h + 1, dtype=np.int64)
        shapes = np.empty(len(polys) + h, dtype=np.int64)
        bodies[0] = static
        shapes[: len(polys)] = [_as_int(p) for p in polys]
        add = chipmunk_kernels.add_discs if native_discs else _add_discs_cffi
        add(
            self.space,
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(radii, dtype=np.float64),
            bodies[1:],
            shapes[len(polys) :],
            *DISC_CALLS,
        )
        #: Addresses of the shapes: the polygons, then the discs.
        self.shapes = shapes
        weakref.finalize(self, _free, self.space, shapes, bodies)
        self._attach_records(h + 1, h, records, block)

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
        # One read of the row markers, then of positions and velocities.
        rows = np.full(n_discs, -1, dtype=np.int64)
        got = chipmunk_kernels.index_bodies(
            self.space, self._block, self._ids, rows, BLOCK_LAYOUT, _FIELDS, _BODY_ID,
            GET_BODIES, EACH_BODY,
        )  # fmt: skip
        if got != n_bodies:
            raise RuntimeError(f"chipmunk iterated {got} bodies, {n_bodies} were added")
        self.rows = rows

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
        self.data: int = chipmunk_kernels.point_block(
            block, records, self._ids, BLOCK_LAYOUT, _FIELDS
        )
        self._block = block
        self.records: np.ndarray = records[:n]  # a view: it keeps the caller's memory alive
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


def _add_discs_cffi(
    space: int,
    positions: np.ndarray,
    radii: np.ndarray,
    bodies: np.ndarray,
    shapes: np.ndarray,
    *calls: object,
) -> None:
    """:func:`chipmunk_kernels.add_discs` through cffi (``calls`` unused)."""
    s = ffi.cast("cpSpace *", space)
    inf = float("inf")
    for i, (p, r) in enumerate(zip(positions.tolist(), radii.tolist(), strict=True)):
        body = lib.cpBodyNew(1.0, inf)
        lib.cpBodySetUserData(body, ffi.cast("void *", i + 1))  # its row marker
        lib.cpBodySetPosition(body, p)
        circle = lib.cpCircleShapeNew(body, r, (0.0, 0.0))
        lib.cpSpaceAddBody(s, body)
        lib.cpSpaceAddShape(s, circle)
        bodies[i], shapes[i] = _as_int(body), _as_int(circle)
