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
        self._attach_records(len(bodies), len(positions))

    def _attach_records(self, n_bodies: int, n_discs: int) -> None:
        capacity = n_bodies + _SPARE_ROWS
        self._records = np.zeros((capacity, 4))
        self._ids = np.zeros(capacity, dtype=np.uintp)
        f_size, i_size = ffi.sizeof("pmFloatArray"), ffi.sizeof("pmIntArray")
        n_bytes = f_size + i_size + ffi.sizeof("pmBatchedData")
        self._block = np.zeros(-(-n_bytes // 8), dtype=np.int64)  # 8-byte aligned
        base = ffi.cast("char *", self._block.ctypes.data)
        floats = ffi.cast("pmFloatArray *", base)
        ints = ffi.cast("pmIntArray *", base + f_size)
        data = ffi.cast("pmBatchedData *", base + f_size + i_size)
        floats.arr = ffi.cast("cpFloat *", self._records.ctypes.data)
        floats.max = self._records.size
        ints.arr = ffi.cast("uintptr_t *", self._ids.ctypes.data)
        ints.max = self._ids.size
        data.floatArray, data.intArray = floats, ints
        self.data = int(ffi.cast("uintptr_t", data))
        offset = ffi.offsetof("pmFloatArray", "num")
        assert ffi.sizeof("int") == 4 and offset % 4 == 0  # counter is an int32 view
        self.counter = self._block.view(np.int32)[offset // 4 : offset // 4 + 1]
        # One read of the row markers, then of positions and velocities.
        read = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        space = ffi.cast("cpSpace *", self.space)
        data.fields = pymunk.batch.BodyFields.BODY_ID.value
        lib.cpSpaceEachBody(space, read, data)
        if ints.num != n_bodies:
            raise RuntimeError(f"chipmunk iterated {ints.num} bodies, {n_bodies} were added")
        markers = self._ids[:n_bodies].astype(np.int64)
        data.fields = _FIELDS
        floats.num = 0
        lib.cpSpaceEachBody(space, read, data)
        self.records = self._records[:n_bodies]
        row = np.full(n_discs + 1, -1, dtype=np.int64)
        row[markers] = np.arange(n_bodies)  # the static body's marker is 0
        self.rows = row[1:]

    def friction_and_elasticity(self) -> list[tuple[float, float]]:
        """(friction, elasticity) of every shape."""
        return [
            (
                lib.cpShapeGetFriction(ffi.cast("cpShape *", s)),
                lib.cpShapeGetElasticity(ffi.cast("cpShape *", s)),
            )
            for s in self.shapes
        ]
