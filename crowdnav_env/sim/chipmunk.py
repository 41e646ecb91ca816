"""Chipmunk (pymunk's C engine) called from compiled kernels, with numpy-owned batch records.

pymunk's Python API costs about 1 us per ``Space.step`` and 3 us per batch read or write in
wrappers, against 0.3 us of C work for a handful of people: most of a crowd frame. This
module hands numba kernels the three C functions a frame needs (``cpSpaceStep``,
``cpSpaceEachBody`` and pymunk's batch iterators), so a kernel steps many frames with no
Python in between. The calls are exactly those ``Space.step`` and ``pymunk.batch`` make,
so the physics is the same bit for bit.

:class:`BodyRecords` keeps pymunk's batch structs (``pmBatchedData`` and its arrays) in numpy
memory, laid out by cffi's own offsets, pointing at a numpy (rows, 4) array of x, y, vx, vy:
nothing is allocated in C, so nothing leaks (pymunk 7.4 never frees a ``Buffer``'s arrays).
"""

from __future__ import annotations

import ctypes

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


def space_address(space: pymunk.Space) -> int:
    """The C address of ``space``'s ``cpSpace``."""
    return int(ffi.cast("uintptr_t", space._space))


class BodyRecords:
    """Position and velocity records of every body of a space, in pymunk's batch order.

    :param space: the pymunk space (its bodies must not change afterwards).

    ``records`` is (bodies, 4): x, y, vx, vy. ``counter`` is the float array's element count,
    which a kernel zeroes before each batch pass (pymunk's ``set_space_bodies`` does the same).
    ``data`` is the address of the ``pmBatchedData`` the iterators take.
    """

    def __init__(self, space: pymunk.Space) -> None:
        self.space = space_address(space)
        capacity = len(space.bodies) + 1 + _SPARE_ROWS  # + the static body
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
        # One read of ids, then of positions and velocities, fixes the body count.
        read = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        data.fields = pymunk.batch.BodyFields.BODY_ID.value
        lib.cpSpaceEachBody(space._space, read, data)
        n = int(ints.num)
        self.ids = self._ids[:n].copy()
        data.fields = _FIELDS
        floats.num = 0
        lib.cpSpaceEachBody(space._space, read, data)
        assert floats.num == 4 * n
        self.records = self._records[:n]

    def rows_of(self, bodies: list[pymunk.Body]) -> np.ndarray:
        """Record row of each of ``bodies``."""
        row = {int(body_id): i for i, body_id in enumerate(self.ids)}
        return np.array([row[b.id] for b in bodies], dtype=np.int64)
