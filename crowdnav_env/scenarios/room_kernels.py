"""The ``room`` family's scenarios made in compiled code, from a PCG64 state.

:func:`room_scene` is the whole generator of :func:`~crowdnav_env.scenarios.room.room`: the
people's attributes, the furniture layouts redrawn until the robot has a path, the standing
groups, the walkers' starts and their waypoint chains. It draws from a
:mod:`~crowdnav_env.scenarios.pcg64` state (plus the buffered 32-bit half that bounded
integers use), so ``room`` runs it on a numpy generator's state and a vector env's batched
resets run it on states seeded in compiled code: the same scenario either way. Every
expression is the one numpy evaluated before (elementwise, in the same order), so the
scenarios are those of the former numpy generator (``tests/reference.py`` keeps it as the
reference the tests compare with).
"""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import (
    box_corners,
    cell_centres,
    free_cells,
    inline,
    jit,
    map_segments,
)
from crowdnav_env.scenarios import kernels, pcg64
from crowdnav_env.scenarios.open_kernels import human_attributes
from crowdnav_env.scenarios.sampling import BATCH, MAX_TRIES, SPAWN_GAP

N_WAYPOINTS = 6
GROUP_RADIUS = 0.6
PATH_GRID = 0.15  # m, resolution of the path-existence check
MAX_FURNITURE = 50
#: Layout draws before the family gives up.
LAYOUT_DRAWS = 100
#: Candidates of a walker's waypoint chain.
CHAIN_CANDIDATES = N_WAYPOINTS * 48
#: :func:`room_scene`'s outcomes: a scenario, or why there is none.
OK, NO_LAYOUT, NO_GROUP_SPACE, NO_GROUPS, NO_WALKERS = 0, 1, 2, 3, 4


@inline
def uniform_points(state, bounds, out):
    """``sampling.uniform_points``: ``out`` (k, 2) uniform in ``bounds`` (x0, y0, x1, y1),
    x then y of each point, as ``rng.random((k, 2))`` draws them."""
    span_x, span_y = bounds[2] - bounds[0], bounds[3] - bounds[1]
    for k in range(out.shape[0]):
        out[k, 0] = bounds[0] + span_x * pcg64.next_double(state)
        out[k, 1] = bounds[1] + span_y * pcg64.next_double(state)


@jit
def free_point(state, bounds, clearance, away, min_distance, static, points):
    """The room's ``_free_point``: rounds of 32 uniform points of ``bounds`` (one draw of
    (32, 2) each), the first with ``clearance`` from the static map (``static``: its
    blocked-point and segment arrays) and ``min_distance`` from ``away`` (2,) or (0,),
    written to ``points[0]``; False after ``MAX_TRIES // 32`` rounds."""
    s_bounds, edge_a, edge_b, poly_start, seg_a, seg_b = static
    for _ in range(MAX_TRIES // 32):
        uniform_points(state, bounds, points)
        hit = kernels.first_free_point(
            points, clearance, away, min_distance, s_bounds, edge_a, edge_b, poly_start,
            seg_a, seg_b,
        )  # fmt: skip
        if hit >= 0:
            points[0, 0], points[0, 1] = points[hit, 0], points[hit, 1]
            return True
    return False


@jit
def _path_exists(static, inflate, start, goal):
    """Whether a disc reaches ``goal`` from ``start`` on the room's ``PATH_GRID`` grid of
    cells with clearance ``inflate`` (``StaticMap.free_grid`` and ``path_exists``)."""
    bounds = static[0]
    xs = cell_centres(bounds[0], bounds[2], PATH_GRID)
    ys = cell_centres(bounds[1], bounds[3], PATH_GRID)
    free = free_cells(xs, ys, inflate, *static)
    return kernels.grid_reachable(free, xs, ys, start, goal)


@jit
def layout(state, half_buf, n_range, size_range, half, robot_radius, min_separation, furniture,
           robot):  # fmt: skip
    """Furniture (into ``furniture``, (MAX_FURNITURE, 4, 2)) and the robot's start and goal
    (into ``robot`` (2, 2)), drawn again up to ``LAYOUT_DRAWS`` times until a disc of
    ``robot_radius`` has a path. Returns the number of boxes and the furniture's static
    map (its arrays), or -1 and an empty map when no draw gave a path."""
    bounds = np.array([-half, -half, half, half])
    points = np.empty((32, 2))
    nowhere = np.zeros(0)
    lo, hi = n_range
    for _ in range(LAYOUT_DRAWS):
        n = pcg64.integer(state, half_buf, lo, hi + 1)
        corners = np.empty((n * 4, 2))
        for f in range(n):
            w = pcg64.uniform(state, size_range[0], size_range[1])
            h = pcg64.uniform(state, size_range[0], size_range[1])
            cx = pcg64.uniform(state, -half + 1.0, half - 1.0)
            cy = pcg64.uniform(state, -half + 1.0, half - 1.0)
            box_corners(cx, cy, w, h, pcg64.uniform(state, 0.0, np.pi), furniture[f])
            corners[4 * f : 4 * f + 4] = furniture[f]
        edge_a, edge_b, _, poly_start, seg_a, seg_b = map_segments(
            corners, np.full(n, 4, dtype=np.int64), bounds
        )
        static = (bounds, edge_a, edge_b, poly_start, seg_a, seg_b)
        if not free_point(state, bounds, robot_radius + 0.3, nowhere, 0.0, static, points):
            continue
        robot[0, 0], robot[0, 1] = points[0, 0], points[0, 1]
        start = robot[0].copy()
        if not free_point(state, bounds, robot_radius + 0.3, start, min_separation, static,
                          points):  # fmt: skip
            continue
        robot[1, 0], robot[1, 1] = points[0, 0], points[0, 1]
        if _path_exists(static, robot_radius + PATH_GRID / 2, start, robot[1].copy()):
            return n, static
    empty = np.zeros((0, 2))
    return -1, (bounds, empty, empty, np.zeros(1, dtype=np.int64), empty, empty)


@jit
def standing_groups(state, half_buf, n, static, robot, robot_radius, out):
    """``n`` people standing in groups of 2-3 on circles of GROUP_RADIUS into ``out``
    (n, 2) (the room's ``_standing_groups``). Returns OK, NO_GROUP_SPACE or NO_GROUPS."""
    bounds = static[0]
    points = np.empty((32, 2))
    nowhere = np.zeros(0)
    count = 0
    while count < n:
        remaining = n - count
        size = min(remaining, pcg64.integer(state, half_buf, 2, 4))
        if remaining - size == 1:
            size = 5 - size  # 3 left: one group of 3; 4 left: 2 + 2
        placed = False
        for _ in range(MAX_TRIES):
            if not free_point(state, bounds, GROUP_RADIUS + 0.6, nowhere, 0.0, static, points):
                return NO_GROUP_SPACE
            cx, cy = points[0, 0], points[0, 1]
            dx, dy = cx - robot[0, 0], cy - robot[0, 1]
            to_start = math.sqrt(dx * dx + dy * dy)
            dx, dy = cx - robot[1, 0], cy - robot[1, 1]
            to_goal = math.sqrt(dx * dx + dy * dy)
            if min(to_start, to_goal) < GROUP_RADIUS + robot_radius + 0.5 + SPAWN_GAP:
                continue
            near = np.inf
            for k in range(count):
                dx, dy = out[k, 0] - cx, out[k, 1] - cy
                near = min(near, math.sqrt(dx * dx + dy * dy))
            if count and near < 2 * GROUP_RADIUS + 0.8:
                continue
            phase = pcg64.uniform(state, 0.0, 2 * np.pi)
            radius = GROUP_RADIUS if size > 1 else 0.0
            for k in range(size):
                angle = phase + 2 * np.pi * k / max(size, 1)
                out[count + k, 0] = cx + radius * math.cos(angle)
                out[count + k, 1] = cy + radius * math.sin(angle)
            count += size
            placed = True
            break
        if not placed:
            return NO_GROUPS
    return OK


@jit
def place_walkers(state, radii, bounds, robot, robot_radius, standing, standing_radii, static,
                  starts):  # fmt: skip
    """The walkers' starts (into ``starts`` (W, 2)): uniform points of ``bounds`` clear of
    each other, of the robot's start and goal, of the standing people and (by their radius
    plus 0.1) of the furniture, one round of BATCH proposals a call (``place_people``'s
    draws). Returns how many were placed (fewer than W: one found none in MAX_TRIES)."""
    w = radii.shape[0]
    goals = np.empty((w, 2))
    draws = np.empty(kernels.DRAWS_PER_PROPOSAL[kernels.BOX] * BATCH)
    sides = np.zeros(w)
    min_clear = radii + 0.1
    s_bounds, edge_a, edge_b, poly_start, seg_a, seg_b = static
    for i in range(w):
        placed = i
        for _ in range(MAX_TRIES // BATCH):
            pcg64.fill_doubles(state, draws)
            placed = kernels.place_from_draws(
                draws, kernels.BOX, bounds, sides, BATCH, i, starts, goals, radii, robot[0],
                robot[1], robot_radius, SPAWN_GAP, standing, standing_radii, True, min_clear,
                s_bounds, edge_a, edge_b, poly_start, seg_a, seg_b,
            )  # fmt: skip
            if placed > i:
                break
        if placed == i:
            return i
    return w


@jit
def room_scene(state, half_buf, attributes, options, robot, furniture, starts, waypoints, radii,
               speeds):  # fmt: skip
    """A room scenario from ``state`` (4,) and ``half_buf`` (2,) (stepped in place).

    ``attributes``: (randomize, human radius, human speed, robot radius, people standing);
    ``options``: (half side, (lo, hi) boxes, (lo, hi) box sides, min separation). Writes the
    robot's start and goal ``robot`` (2, 2), the boxes ``furniture`` (MAX_FURNITURE, 4, 2)
    and the people's ``starts`` (n, 2), ``waypoints`` (n, N_WAYPOINTS, 2), ``radii`` and
    ``speeds`` (n,): standing people first. Returns (outcome, boxes, walkers placed)."""
    randomize, h_radius, h_speed, robot_radius, n_standing = attributes
    half, n_range, size_range, min_separation = options
    n = radii.shape[0]
    human_attributes(state, randomize, h_radius, h_speed, radii, speeds)
    n_boxes, static = layout(
        state, half_buf, n_range, size_range, half, robot_radius, min_separation, furniture,
        robot,
    )  # fmt: skip
    if n_boxes < 0:
        return NO_LAYOUT, 0, 0
    outcome = standing_groups(state, half_buf, n_standing, static, robot, robot_radius, starts)
    if outcome != OK:
        return outcome, n_boxes, 0
    walkers = radii[n_standing:]
    standing = starts[:n_standing].copy()
    w_starts = np.zeros((n - n_standing, 2))
    placed = place_walkers(
        state, walkers, static[0], robot, robot_radius, standing, radii[:n_standing], static,
        w_starts,
    )  # fmt: skip
    if placed < n - n_standing:
        return NO_WALKERS, n_boxes, placed
    starts[n_standing:] = w_starts
    for i in range(n_standing):
        speeds[i] = 0.0
        for k in range(N_WAYPOINTS):
            waypoints[i, k, 0], waypoints[i, k, 1] = starts[i, 0], starts[i, 1]
    bounds = static[0]
    w = n - n_standing
    candidates = np.empty((w, CHAIN_CANDIDATES, 2))
    for i in range(w):
        uniform_points(state, bounds, candidates[i])
    _, edge_a, edge_b, poly_start, seg_a, seg_b = static
    waypoints[n_standing:] = kernels.waypoint_chains(
        candidates, w_starts, N_WAYPOINTS, 2.0, walkers + 0.05, seg_a, seg_b, walkers + 0.1,
        bounds, edge_a, edge_b, poly_start,
    )  # fmt: skip
    return OK, n_boxes, w
