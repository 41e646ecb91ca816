"""Compiled (numba) chipmunk calls: building and freeing a crowd's space, iterating its
bodies. The C functions come as addresses (:data:`crowdnav_env.sim.chipmunk.DISC_CALLS`,
``FREE_CALLS``, ``EACH_BODY``) and are called through :mod:`crowdnav_env.sim.native`."""

from __future__ import annotations

import numpy as np
from numba.core import types

from crowdnav_env.geometry_kernels import jit
from crowdnav_env.sim.native import c_function

_P, _D, _VOID = types.uintp, types.float64, types.void
_body_new = c_function(_P, _D, _D)
_set_user_data = c_function(_VOID, _P, _P)
_set_position = c_function(_VOID, _P, _D, _D)  # cpVect by value: its two doubles
_circle_new = c_function(_P, _P, _D, _D, _D)  # body, radius, cpVect offset
_add = c_function(_P, _P, _P)
_free = c_function(_VOID, _P)
#: ``cpSpaceEachBody(space, iterator, data)``; ``cpSpaceStep(space, dt)``.
call_each_body = c_function(_VOID, _P, _P, _P)
call_space_step = c_function(_VOID, _P, _D)


@jit
def add_discs(
    space,
    positions,
    radii,
    bodies,
    shapes,
    body_new,
    body_set_user_data,
    body_set_position,
    circle_new,
    space_add_body,
    space_add_shape,
):
    """Add a disc of radius ``radii[i]`` at ``positions[i]`` on a body of mass 1 and
    infinite moment, user data ``i + 1`` (its row marker), for each ``i``, in order: the
    calls of pymunk's ``Body(1, inf)``, ``body.position = p``, ``Circle(body, r)`` and
    ``space.add(body, circle)``. Writes the bodies' and shapes' addresses."""
    for i in range(positions.shape[0]):
        body = _body_new(body_new, (1.0, np.inf))
        _set_user_data(body_set_user_data, (body, i + 1))
        _set_position(body_set_position, (body, positions[i, 0], positions[i, 1]))
        circle = _circle_new(circle_new, (body, radii[i], 0.0, 0.0))
        _add(space_add_body, (space, body))
        _add(space_add_shape, (space, circle))
        bodies[i] = body
        shapes[i] = circle


@jit
def free_space(space, shapes, bodies, space_free, shape_free, body_free):
    """Free ``space``, then its ``shapes`` and ``bodies`` (addresses), as pymunk does."""
    _free(space_free, (space,))
    for i in range(shapes.shape[0]):
        _free(shape_free, (shapes[i],))
    for i in range(bodies.shape[0]):
        _free(body_free, (bodies[i],))


@jit
def each_body(space, iterator, data, each_body_address):
    """``cpSpaceEachBody(space, iterator, data)``."""
    call_each_body(each_body_address, (space, iterator, data))


_poly_new_raw = c_function(_P, _P, types.int32, _P, _D)  # body, count, cpVect *, radius


@jit
def add_boxes(space, static, corners, shapes, poly_new_raw, space_add_shape):
    """Add each box ``corners[k]`` (4, 2), counter-clockwise, to ``static`` and ``space``:
    the shape pymunk's ``Poly(static, corners)`` makes. Its ``cpPolyShapeNew`` (which takes
    the transform by value) maps the corners by the identity transform and orders them by
    their convex hull, which for a counter-clockwise convex quadrilateral is the same corners
    from the one with the least x (then y): that is done here and the corners handed to
    ``cpPolyShapeNewRaw``. Writes the shapes' addresses."""
    verts = np.empty((4, 2))
    for k in range(corners.shape[0]):
        first = 0
        for i in range(4):
            x, y = corners[k, i, 0], corners[k, i, 1]
            verts[i, 0] = 1.0 * x + 0.0 * y + 0.0  # cpTransformPoint(identity, corner)
            verts[i, 1] = 0.0 * x + 1.0 * y + 0.0
            if verts[i, 0] < verts[first, 0] or (
                verts[i, 0] == verts[first, 0] and verts[i, 1] < verts[first, 1]
            ):
                first = i
        hull = np.empty((4, 2))
        for i in range(4):
            hull[i, 0], hull[i, 1] = verts[(first + i) % 4, 0], verts[(first + i) % 4, 1]
        poly = _poly_new_raw(poly_new_raw, (static, 4, hull.ctypes.data, 0.0))
        _add(space_add_shape, (space, poly))
        shapes[k] = poly


_space_new = c_function(_P)
_set_solver = c_function(types.uint8, _P, types.int32)
_set_iterations = c_function(_VOID, _P, types.int32)


@jit
def new_space(iterations, solver, calls):
    """An empty space and its static body, as :class:`~crowdnav_env.sim.chipmunk.CrowdSpace`
    makes them (``cpSpaceNew``, the contact solver ``solver`` unless ``calls[1]`` is 0, the
    solver's ``iterations``, ``cpBodyNewStatic``, ``cpSpaceAddBody``): ``calls`` is
    :data:`~crowdnav_env.sim.chipmunk.SPACE_CALLS`. Returns (space, static body)."""
    space = _space_new(calls[0], ())
    if calls[1] != 0:
        _set_solver(calls[1], (space, solver))
    _set_iterations(calls[2], (space, iterations))
    static = _space_new(calls[3], ())
    _add(calls[4], (space, static))
    return space, static


@jit
def point_block(block, records, ids, layout, fields):
    """Lay out the batch structs in ``block`` (int64 words) over ``records`` ((R, 4)
    float64) and ``ids`` (uintp), as ``CrowdSpace.attach`` does (``layout``:
    :data:`~crowdnav_env.sim.chipmunk.BLOCK_LAYOUT`); returns the batched data's address."""
    words = block.view(np.int32)
    base = block.ctypes.data
    words[layout[0]] = 0
    words[layout[1]] = records.size
    words[layout[2]] = 0
    words[layout[3]] = ids.size
    words[layout[4]] = fields
    block[layout[5]] = records.ctypes.data
    block[layout[6]] = ids.ctypes.data
    block[layout[7]] = base
    block[layout[8]] = base + layout[9]
    return base + layout[10]


@jit
def index_bodies(space, block, ids, rows, layout, fields, body_id, get_bodies, each_body_address):
    """The batch rows of a new space's discs: one batch read of the bodies' markers (user
    data ``i + 1`` for disc ``i``, 0 for the static body) into ``ids``, disc ``i``'s row into
    ``rows[i]``, then one read of every body's position and velocity into the records and
    the batch fields set to ``fields``, as a crowd's kernels read them. ``block`` is the
    space's batch structs laid out by :func:`point_block`. Returns the bodies iterated."""
    words = block.view(np.int32)
    data = block.ctypes.data + layout[10]
    words[layout[4]] = body_id
    each_body(space, get_bodies, data, each_body_address)
    n = words[layout[2]]
    for b in range(n):
        marker = np.int64(ids[b])
        if marker > 0:
            rows[marker - 1] = b
    words[layout[4]] = fields
    words[layout[0]] = 0
    each_body(space, get_bodies, data, each_body_address)
    return n
