"""Compiled kernels over many worlds at once: row ``j`` is env ``rows[j]`` of a
:class:`~crowdnav_env.vector.batch.WorldBatch`, with its own goal, tape, people and static
segments. Each row runs the single-world kernels' row functions
(:func:`~crowdnav_env.sim.world_kernels.observe_row`, ``transition_row``), so a vector env's
step gives bit for bit what one env per world gives."""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import box_corners, inline, jit, map_segments
from crowdnav_env.metrics_kernels import path_shape
from crowdnav_env.scenarios import pcg64, room_kernels
from crowdnav_env.scenarios.corridor import WALL_THICKNESS
from crowdnav_env.scenarios.crossing import ROBOT_GOAL, ROBOT_START
from crowdnav_env.scenarios.kernels import CORRIDOR
from crowdnav_env.scenarios.open_kernels import corridor_size, open_people_from
from crowdnav_env.scenarios.room_kernels import MAX_FURNITURE, N_WAYPOINTS, room_scene
from crowdnav_env.sim.chipmunk_kernels import (
    add_boxes,
    add_discs,
    free_space,
    index_bodies,
    new_space,
    point_block,
)
from crowdnav_env.sim.crowd_kernels import advance
from crowdnav_env.sim.world_kernels import observe_row, transition_row

ROBOT_GOAL_X, ROBOT_GOAL_Y = float(ROBOT_GOAL[0]), float(ROBOT_GOAL[1])
ROBOT_START_X, ROBOT_START_Y = float(ROBOT_START[0]), float(ROBOT_START[1])
#: The mixed family's kind of the room (the open families' and corridor's are
#: ``scenarios.kernels``' proposal kinds).
ROOM = 4


@jit
def observe_many(
    rows,
    positions,
    displacements,
    steps,
    horizon,
    goals,
    tape_pos,
    tape_vel,
    human_r,
    n_humans,
    robot_r,
    sensor_range,
    k_nearest,
    ray_local,
    ray_range,
    seg_a,
    seg_b,
    n_segments,
    lattice,
    reach,
):
    """Flat observations (R, D) float32 and action masks (R, n) of envs ``rows`` (R,).

    Per env ``e``: ``positions[e]``, ``displacements[e]``, ``steps[e]``, ``goals[e]``,
    ``robot_r[e]``, tape ``tape_pos[e]`` / ``tape_vel[e]`` (T, H_max, 2), people
    ``human_r[e, :n_humans[e]]``, static segments ``seg_a[e, :n_segments[e]]`` (likewise
    ``seg_b``): the padded arrays of a :class:`~crowdnav_env.vector.batch.WorldBatch`.
    """
    b = rows.shape[0]
    n_rays, n_act = ray_local.shape[0], lattice.shape[0]
    dim = 4 + 6 * k_nearest + n_rays + n_act
    out = np.zeros((b, dim), dtype=np.float32)
    masks = np.empty((b, n_act), dtype=np.bool_)
    best_d = np.empty(max(k_nearest, 1))
    best_i = np.empty(max(k_nearest, 1), dtype=np.int64)
    robot = (positions, displacements, steps)
    world = (goals, tape_pos, tape_vel, human_r, n_humans, robot_r, seg_a, seg_b, n_segments)
    sense = (horizon, sensor_range, k_nearest, ray_local, ray_range, lattice, reach)
    for j in range(b):
        observe_env(rows[j], out[j], masks[j], robot, world, sense, best_d, best_i)
    return out, masks


@jit
def observe_env(e, out_row, mask_row, robot, world, sense, best_d, best_i):
    """Env ``e``'s observation into ``out_row`` (zeros on entry) and its action mask into
    ``mask_row``: ``world_kernels.observe_row`` on the env's rows of the padded arrays
    (grouped as :func:`observe_many` groups them; ``best_d`` / ``best_i`` its scratch)."""
    positions, displacements, steps = robot
    goals, tape_pos, tape_vel, human_r, n_humans, robot_r, seg_a, seg_b, n_segments = world
    horizon, sensor_range, k_nearest, ray_local, ray_range, lattice, reach = sense
    n_seg = n_segments[e]
    observe_row(
        out_row,
        mask_row,
        positions[e, 0],
        positions[e, 1],
        displacements[e, 0],
        displacements[e, 1],
        steps[e],
        horizon,
        goals[e],
        tape_pos[e],
        tape_vel[e],
        human_r[e, : n_humans[e]],
        robot_r[e],
        sensor_range,
        k_nearest,
        ray_local,
        ray_range,
        seg_a[e, :n_seg],
        seg_b[e, :n_seg],
        lattice,
        reach,
        best_d,
        best_i,
    )


@jit
def step_many(
    rows,
    positions,
    actions,
    steps,
    displacements,
    paths,
    min_gap,
    discomfort,
    discomfort_dist,
    horizon,
    goals,
    lattice,
    tape_pos,
    human_r,
    n_humans,
    robot_r,
    seg_a,
    seg_b,
    n_segments,
    reward_params,
):
    """Move envs ``rows`` (R,) along ``actions`` (R,) for one step (continuous collision
    checks, rewards) and update their state in place: ``positions``, ``displacements``,
    ``steps``, ``paths[e, step]``, the smallest gap so far ``min_gap`` and the count of
    steps closer than ``discomfort_dist`` (``discomfort``). Returns per row the collision
    code (int8), smallest gap, success, reward, reward terms (R, 4), terminated (success or
    a collision) and truncated (``horizon`` steps reached); per-env arrays as in
    :func:`observe_many`."""
    b = rows.shape[0]
    code = np.zeros(b, dtype=np.int8)
    gap = np.full(b, np.inf)
    success = np.empty(b, dtype=np.bool_)
    reward = np.empty(b)
    terms = np.zeros((b, 4))
    terminated = np.empty(b, dtype=np.bool_)
    truncated = np.empty(b, dtype=np.bool_)
    robot = (positions, displacements, steps, paths, min_gap, discomfort)
    world = (goals, tape_pos, human_r, n_humans, robot_r, seg_a, seg_b, n_segments)
    rules = (lattice, reward_params, discomfort_dist, horizon)
    for j in range(b):
        code[j], gap[j], success[j], reward[j], terminated[j], truncated[j] = step_env(
            rows[j], actions[j], robot, world, rules, terms[j]
        )
    return code, gap, success, reward, terms, terminated, truncated


@jit
def step_env(e, action, robot, world, rules, terms_row):
    """Move env ``e``'s robot along ``action`` for one step (``world_kernels.transition_row``,
    its reward terms into ``terms_row``) and update its state (grouped as :func:`step_many`
    groups it). Returns the collision code, gap, success, reward, terminated, truncated."""
    positions, displacements, steps, paths, min_gap, discomfort = robot
    goals, tape_pos, human_r, n_humans, robot_r, seg_a, seg_b, n_segments = world
    lattice, reward_params, discomfort_dist, horizon = rules
    n_seg = n_segments[e]
    x0, y0 = positions[e, 0], positions[e, 1]
    x1, y1, code, gap, success, _, reward = transition_row(
        x0,
        y0,
        action,
        steps[e],
        goals[e],
        lattice,
        tape_pos[e],
        human_r[e, : n_humans[e]],
        robot_r[e],
        seg_a[e, :n_seg],
        seg_b[e, :n_seg],
        reward_params,
        terms_row,
    )
    displacements[e, 0], displacements[e, 1] = x1 - x0, y1 - y0
    positions[e, 0], positions[e, 1] = x1, y1
    t = steps[e] + 1
    steps[e] = t
    paths[e, t, 0], paths[e, t, 1] = x1, y1
    if not min_gap[e] <= gap:  # np.minimum
        min_gap[e] = gap
    if gap < discomfort_dist:
        discomfort[e] += 1
    return code, gap, success, reward, success or code != 0, t >= horizon


@jit
def advance_many(
    rows,
    starts,
    stops,
    tape_pos,
    tape_vel,
    pos,
    vel,
    heading,
    waypoints,
    n_waypoints,
    waypoint_index,
    speeds,
    stopped,
    cap,
    radii,
    n_humans,
    edge_a,
    edge_b,
    n_edges,
    cycle,
    params,
    substeps,
    records,
    record_rows,
    blocks32,
    counter_index,
    space,
    data,
    set_bodies,
    get_bodies,
    each_body,
    space_step,
):
    """Simulate frames ``starts[j]..stops[j] - 1`` of env ``rows[j]``'s crowd into
    ``tape_pos[e]`` / ``tape_vel[e]``: :func:`~crowdnav_env.sim.crowd_kernels.advance` on
    each env's rows of the padded crowd state (a :class:`~crowdnav_env.vector.batch.WorldBatch`),
    its chipmunk space ``space[e]`` and batch structs ``data[e]`` (their element count is
    ``blocks32[e, counter_index]``)."""
    robot = np.zeros(2)
    head_out = np.empty((tape_pos.shape[1], pos.shape[1]))
    tapes = (tape_pos, tape_vel, radii, n_humans)
    crowd = (pos, vel, heading, waypoints, n_waypoints, waypoint_index, speeds, stopped, cap, cycle)
    walls = (edge_a, edge_b, n_edges)
    chip = (records, record_rows, blocks32, counter_index, space, data)
    sim = (params, substeps, set_bodies, get_bodies, each_body, space_step)
    for j in range(rows.shape[0]):
        advance_env(rows[j], starts[j], stops[j], tapes, crowd, walls, chip, sim, head_out, robot)


@jit
def advance_env(e, start, stop, tapes, crowd, walls, chip, sim, head_out, robot):
    """Frames ``start..stop - 1`` of env ``e``'s crowd into its tape: ``crowd_kernels.advance``
    on the env's rows of the padded arrays (grouped as :func:`advance_many` groups them;
    ``head_out`` a (frames, people) scratch, ``robot`` an unused robot position)."""
    tape_pos, tape_vel, radii, n_humans = tapes
    pos, vel, heading, waypoints, n_waypoints, waypoint_index, speeds, stopped, cap, cycle = crowd
    edge_a, edge_b, n_edges = walls
    records, record_rows, blocks32, counter_index, space, data = chip
    params, substeps, set_bodies, get_bodies, each_body_at, space_step = sim
    h, w, n_e = n_humans[e], n_waypoints[e], n_edges[e]
    if h == 0 or stop <= start:
        return
    advance(
        stop - start,
        tape_pos[e, :, :h],
        tape_vel[e, :, :h],
        head_out[:, :h],
        start,
        pos[e, :h],
        vel[e, :h],
        heading[e, :h],
        waypoints[e, :h, :w],
        waypoint_index[e, :h],
        speeds[e, :h],
        stopped[e, :h],
        cap[e, :h],
        radii[e, :h],
        robot,
        0.3,
        False,
        edge_a[e, :n_e],
        edge_b[e, :n_e],
        params,
        cycle[e],
        substeps,
        records[e],
        record_rows[e, :h],
        blocks32[e, counter_index : counter_index + 1],
        space[e],
        data[e],
        set_bodies,
        get_bodies,
        each_body_at,
        space_step,
    )


@jit
def step_observe_all(stepping, actions, robot, world, crowd, chip, consts, out):
    """One step of every env ``e`` with ``stepping[e]`` and the observation of every env,
    in one call: for each stepping env, its crowd's missing frames simulated in whole
    chunks (as :meth:`WorldBatch.ensure`), its robot moved (as :func:`step_many`) and,
    when its episode ended, its path's shape (``metrics_kernels.path_shape``); then every
    env observed (as :func:`observe_many`). The same operations in the same order per env
    as ``step_rows`` then ``observe_rows``, so the same numbers.

    ``robot``, ``world``, ``crowd``, ``chip`` and ``consts`` are the vector env's and its
    :class:`~crowdnav_env.vector.batch.WorldBatch`'s arrays and constants, grouped (see
    ``CrowdNavVectorEnv._fused_arguments``); ``out`` the per-env outputs, written in place:
    reward, terminated, truncated, success, collision code, gap, reward terms (N, 4), path
    shapes (N, 3), observations (N, D) float32 (zeros on entry: slots of people out of
    sight stay 0) and action masks (N, n)."""
    steps, paths = robot[2], robot[3]
    goals, tape_pos, tape_vel, human_r, n_humans, robot_r, seg_a, seg_b, n_segments = world[:9]
    filled, n_waypoints, n_edges, edge_a, edge_b, cycle = world[9:]
    pos, vel, heading, waypoints, waypoint_index, speeds, stopped, cap = crowd
    records, record_rows, blocks32, space, data = chip
    horizon, chunk, frames, discomfort_dist, lattice, reach, ray_local = consts[:7]
    ray_range, sensor_range, k_nearest, reward_params, params, substeps = consts[7:13]
    counter_index, set_bodies, get_bodies, each_body_at, space_step, dt, min_step = consts[13:]
    reward, terminated, truncated, success, code, gap, terms, shapes, obs, masks = out
    n = stepping.shape[0]
    robot0 = np.zeros(2)
    head_out = np.empty((tape_pos.shape[1], pos.shape[1]))
    best_d = np.empty(max(k_nearest, 1))
    best_i = np.empty(max(k_nearest, 1), dtype=np.int64)
    tapes = (tape_pos, tape_vel, human_r, n_humans)
    crowd_rows = (
        pos, vel, heading, waypoints, n_waypoints, waypoint_index, speeds, stopped, cap, cycle
    )  # fmt: skip
    walls = (edge_a, edge_b, n_edges)
    chip_rows = (records, record_rows, blocks32, counter_index, space, data)
    sim = (params, substeps, set_bodies, get_bodies, each_body_at, space_step)
    step_world = (goals, tape_pos, human_r, n_humans, robot_r, seg_a, seg_b, n_segments)
    rules = (lattice, reward_params, discomfort_dist, horizon)
    sight_world = (goals, tape_pos, tape_vel, human_r, n_humans, robot_r, seg_a, seg_b, n_segments)
    sense = (float(horizon), sensor_range, k_nearest, ray_local, ray_range, lattice, reach)
    for e in range(n):
        reward[e], terminated[e], truncated[e], success[e] = 0.0, False, False, False
        code[e], gap[e] = 0, 0.0
        terms[e, :] = 0.0
        if not stepping[e]:
            continue
        t0 = steps[e]
        if filled[e] <= t0 + 1:  # the crowd's frames up to the end of the chunk
            last = min(t0 + 1, horizon)
            stop = min(1 + chunk * -(-last // chunk), frames)
            advance_env(
                e, filled[e], stop, tapes, crowd_rows, walls, chip_rows, sim, head_out, robot0
            )
            filled[e] = stop
        code[e], gap[e], success[e], reward[e], terminated[e], truncated[e] = step_env(
            e, actions[e], robot, step_world, rules, terms[e]
        )
        if terminated[e] or truncated[e]:
            done = paths[e, : t0 + 2]  # the path up to the step's end point
            shapes[e, 0], shapes[e, 1], shapes[e, 2] = path_shape(done, dt, min_step)
    for e in range(n):
        observe_env(e, obs[e], masks[e], robot[:3], sight_world, sense, best_d, best_i)


@jit
def begin_rows(rows, starts, positions, paths, displacements, steps, min_gap, discomfort, ready):
    """The robot's side of a new episode in envs ``rows``: at ``starts[j]`` (the path's first
    point), not moved, step 0, no gap or discomfort yet, ready. Returns whether every env
    is ready."""
    for j in range(rows.shape[0]):
        e = rows[j]
        positions[e, 0], positions[e, 1] = starts[j, 0], starts[j, 1]
        paths[e, 0, 0], paths[e, 0, 1] = starts[j, 0], starts[j, 1]
        displacements[e, 0] = displacements[e, 1] = 0.0
        steps[e] = 0
        min_gap[e] = np.inf
        discomfort[e] = 0
        ready[e] = True
    for e in range(ready.shape[0]):  # noqa: SIM110 (a plain loop: numba compiles it)
        if not ready[e]:
            return False
    return True


@jit
def out_of_range(actions, n):
    """Whether any of ``actions`` (int64) lies outside [0, n)."""
    for a in actions:  # noqa: SIM110 (a plain loop: numba compiles it)
        if a < 0 or a >= n:
            return True
    return False


@jit
def _load_crowd(e, starts, waypoints_in, radii, pref, boxes, world, crowd, chip, calls):
    """Env ``e``'s crowd from its people (``starts`` (h, 2), ``waypoints_in`` (h, W, 2),
    ``radii``, preferred speeds ``pref``) and static ``boxes`` (P, 4, 2): the padded arrays
    written as ``WorldBatch.load`` writes them (the start state as ``crowd_start`` makes it)
    and a fresh chipmunk space built by the calls ``CrowdSpace`` makes (the boxes, then the
    discs), the env's previous space freed first."""
    n_humans, human_r = world[2], world[3]
    tape_pos, tape_vel, pos, vel, head, waypoints, wp_index, speeds, stopped, cap = crowd[:10]
    filled, factor = crowd[10], crowd[11]
    records, record_rows, ids, blocks, space, data, bodies, shapes, owned, n_shapes = chip[:10]
    iterations, solver, space_calls, disc_calls, free_calls, layout, fields, body_id = calls[:8]
    each_body_address, get_bodies, box_calls = calls[8], calls[9], calls[10]
    h, w, p = radii.shape[0], waypoints_in.shape[1], boxes.shape[0]
    if owned[e]:
        free_space(
            space[e],
            shapes[e, : n_shapes[e]],
            bodies[e, : n_humans[e] + 1],
            free_calls[0],
            free_calls[1],
            free_calls[2],
        )
        owned[e] = False
    n_humans[e] = h
    human_r[e, :h] = radii
    for i in range(h):
        pos[e, i, 0], pos[e, i, 1] = starts[i, 0], starts[i, 1]
        tape_pos[e, 0, i, 0], tape_pos[e, 0, i, 1] = starts[i, 0], starts[i, 1]
        vel[e, i, 0] = vel[e, i, 1] = 0.0
        tape_vel[e, 0, i, 0] = tape_vel[e, 0, i, 1] = 0.0
        for k in range(w):
            waypoints[e, i, k, 0], waypoints[e, i, k, 1] = (
                waypoints_in[i, k, 0],
                waypoints_in[i, k, 1],
            )
        dx, dy = waypoints_in[i, 0, 0] - starts[i, 0], waypoints_in[i, 0, 1] - starts[i, 1]
        head[e, i] = math.atan2(dy, dx)
        wp_index[e, i] = 0
        speeds[e, i] = pref[i]
        stopped[e, i] = pref[i] <= 0.0
        cap[e, i] = factor * pref[i]
    # the space: empty, then the boxes and the discs, then the batch structs and row markers
    sp, static = new_space(iterations, solver, space_calls)
    bodies[e, 0] = static
    add_boxes(sp, static, boxes, shapes[e, :p], box_calls[0], box_calls[1])
    add_discs(
        sp,
        starts,
        radii,
        bodies[e, 1 : h + 1],
        shapes[e, p : p + h],
        disc_calls[0],
        disc_calls[1],
        disc_calls[2],
        disc_calls[3],
        disc_calls[4],
        disc_calls[5],
    )
    space[e], owned[e], n_shapes[e] = sp, True, p + h
    data[e] = point_block(blocks[e], records[e], ids[e], layout, fields)
    n_bodies = index_bodies(
        sp, blocks[e], ids[e], record_rows[e], layout, fields, body_id, get_bodies,
        each_body_address,
    )  # fmt: skip
    if n_bodies != h + 1:
        raise RuntimeError("chipmunk iterated another number of bodies than were added")
    filled[e] = 1


@jit
def _segments(e, bounds, corners, sizes, world):
    """Env ``e``'s static segments and obstacle edges: the scenario's ``StaticMap`` of the
    polygons ``corners`` (C, 2) laid end to end (``sizes`` corners each) in ``bounds``."""
    n_segments, seg_a, seg_b, n_edges, edge_a, edge_b = world[4:10]
    ea, eb, _, _, sa, sb = map_segments(corners, sizes, bounds)
    s, k = sa.shape[0], ea.shape[0]
    n_segments[e], n_edges[e] = s, k
    seg_a[e, :s], seg_b[e, :s] = sa, sb
    edge_a[e, :k], edge_b[e, :k] = ea, eb


@jit
def _open_row(e, j, kind, state, people, world, crowd, chip, calls, robot_starts):
    """Env ``e``'s new episode in an open family or the corridor (``kind``), its people drawn
    from ``state``: the world as :func:`_load_crowd` loads it (the corridor's walls as
    boxes), the robot's start into ``robot_starts[j]``. ``people``: (randomize, human
    radius, human speed, robot radius, layout size, arena option, goals kept apart, n
    people, people walk on). Returns the people placed (fewer than n: nothing is loaded)."""
    randomize, h_radius, h_speed, r_radius, size, arena, separate, h, cyc = people
    goals, robot_r, n_waypoints, cycle = world[0], world[1], world[10], chip[12]
    starts, ends = np.empty((h, 2)), np.empty((h, 2))
    radii, pref = np.empty(h), np.empty(h)
    half, placed = open_people_from(
        kind, state, randomize, h_radius, h_speed, r_radius, size, arena, separate, starts,
        ends, radii, pref,
    )  # fmt: skip
    if placed < h:
        return placed
    corridor = kind == CORRIDOR
    walls = np.empty((2 if corridor else 0, 4, 2))
    if corridor:  # ``half`` is the corridor's length
        _, half_l, half_w = corridor_size(half, size, h)
        box_corners(0.0, half_w + WALL_THICKNESS / 2, half, WALL_THICKNESS, 0.0, walls[0])
        box_corners(0.0, -half_w - WALL_THICKNESS / 2, half, WALL_THICKNESS, 0.0, walls[1])
        bounds = np.array([-half_l, -half_w, half_l, half_w])
        robot_starts[j, 0], robot_starts[j, 1] = -half_l + 1.0, 0.0
        goals[e, 0], goals[e, 1] = half_l - 1.0, 0.0
    else:
        bounds = np.array([-half, -half, half, half])
        robot_starts[j, 0], robot_starts[j, 1] = ROBOT_START_X, ROBOT_START_Y
        goals[e, 0], goals[e, 1] = ROBOT_GOAL_X, ROBOT_GOAL_Y
    robot_r[e] = r_radius
    sizes = np.full(walls.shape[0], 4, dtype=np.int64)
    _segments(e, bounds, walls.reshape(4 * walls.shape[0], 2), sizes, world)
    n_waypoints[e] = 2
    legs = np.empty((h, 2, 2))
    for i in range(h):  # the goal, then back: the start (the corridor's: the other end)
        legs[i, 0, 0], legs[i, 0, 1] = ends[i, 0], ends[i, 1]
        if corridor:
            legs[i, 1, 0], legs[i, 1, 1] = -ends[i, 0], ends[i, 1]
        else:
            legs[i, 1, 0], legs[i, 1, 1] = starts[i, 0], starts[i, 1]
    _load_crowd(e, starts, legs, radii, pref, walls, world, crowd, chip, calls)
    cycle[e] = cyc
    return h


@jit
def _room_row(e, j, state, half_buf, room, walls, world, crowd, chip, calls, robot_starts):
    """Env ``e``'s new episode in the room, its scenario from
    :func:`~crowdnav_env.scenarios.room_kernels.room_scene` on ``state`` and ``half_buf``,
    its ``walls`` (4, 4, 2) and furniture as chipmunk boxes. ``room``: (``room_scene``'s
    attributes and options, n people, people walk on). Returns ``room_scene``'s outcome and
    walkers placed (nothing is loaded unless the outcome is 0)."""
    attributes, options, h, cyc = room
    goals, robot_r, n_waypoints, cycle = world[0], world[1], world[10], chip[12]
    half = options[0]
    robot = np.empty((2, 2))
    furniture = np.empty((MAX_FURNITURE, 4, 2))
    starts, waypoints = np.zeros((h, 2)), np.zeros((h, N_WAYPOINTS, 2))
    radii, pref = np.zeros(h), np.zeros(h)
    outcome, n_boxes, placed = room_scene(
        state, half_buf, attributes, options, robot, furniture, starts, waypoints, radii, pref
    )
    if outcome != 0:
        return outcome, placed
    goals[e, 0], goals[e, 1] = robot[1, 0], robot[1, 1]
    robot_starts[j, 0], robot_starts[j, 1] = robot[0, 0], robot[0, 1]
    robot_r[e] = attributes[3]
    p = 4 + n_boxes
    boxes = np.empty((p, 4, 2))
    boxes[:4] = walls
    boxes[4:] = furniture[:n_boxes]
    bounds = np.array([-half, -half, half, half])
    _segments(e, bounds, boxes.reshape(4 * p, 2), np.full(p, 4, dtype=np.int64), world)
    n_waypoints[e] = N_WAYPOINTS
    _load_crowd(e, starts, waypoints, radii, pref, boxes, world, crowd, chip, calls)
    cycle[e] = cyc
    return 0, placed


@inline
def _seeded(seed, key, entropy, state):
    """``state`` seeded as ``seeded_generator(seed, key)`` seeds its PCG64."""
    pcg64.entropy_state(entropy[: pcg64.seed_words(seed, key, entropy)], state)


@jit
def load_open_many(rows, seeds, people, world, crowd, chip, calls, robot_starts):
    """Start a new episode in envs ``rows`` of an open family or the corridor, each in
    scenario ``seeds[j]``: its people from
    :func:`~crowdnav_env.scenarios.open_kernels.open_people`, loaded by :func:`_open_row`.

    ``people``: (kind, family key, then :func:`_open_row`'s people); ``world``, ``crowd``
    and ``chip`` the batch's arrays (see ``WorldBatch._batch_tuples``); ``calls`` the C
    addresses. Returns ``(loaded, placed)``: the rows loaded, fewer than ``len(rows)`` when
    row ``loaded``'s people could not be placed (that env is left as it was, and the rows
    after it are not loaded), and how many of its people were."""
    kind, key, row_people = people[0], people[1], people[2:]
    scenario_seeds, lazy = chip[10], chip[11]
    entropy = np.empty(4, dtype=np.uint64)
    state = np.empty(4, dtype=np.uint64)
    for j in range(rows.shape[0]):
        e = rows[j]
        _seeded(seeds[j], key, entropy, state)
        placed = _open_row(e, j, kind, state, row_people, world, crowd, chip, calls, robot_starts)
        if placed < row_people[7]:
            return j, placed
        scenario_seeds[e], lazy[e] = seeds[j], True
    return rows.shape[0], row_people[7]


@jit
def load_room_many(rows, seeds, people, walls, world, crowd, chip, calls, robot_starts):
    """:func:`load_open_many` for the room family (:func:`_room_row`), each scenario drawn
    from the state seeded by ``(seeds[j], family key)``. ``people``: (family key, then
    :func:`_room_row`'s ``room``). Returns ``(loaded, outcome, placed)``: the rows loaded
    and, when fewer than ``len(rows)``, ``room_scene``'s outcome and walkers placed for row
    ``loaded``."""
    key, room = people[0], people[1:]
    scenario_seeds, lazy = chip[10], chip[11]
    entropy = np.empty(4, dtype=np.uint64)
    state = np.empty(4, dtype=np.uint64)
    half_buf = np.zeros(2, dtype=np.uint64)
    for j in range(rows.shape[0]):
        e = rows[j]
        _seeded(seeds[j], key, entropy, state)
        half_buf[:] = 0
        outcome, placed = _room_row(
            e, j, state, half_buf, room, walls, world, crowd, chip, calls, robot_starts
        )
        if outcome != 0:
            return j, outcome, placed
        scenario_seeds[e], lazy[e] = seeds[j], True
    return rows.shape[0], 0, 0


@jit
def load_mixed_many(rows, seeds, people, families, room, walls, world, crowd, chip, calls,
                    robot_starts, drawn):  # fmt: skip
    """:func:`load_open_many` for the mixed family: each scenario's family drawn first from
    the state seeded by ``(seeds[j], mixed key)`` (``Generator.integers``, as ``mixed``
    draws it) into ``drawn[j]``, then made from the same state by :func:`_open_row` or
    :func:`_room_row`.

    ``people``: (mixed key, randomize, human radius, human speed, robot radius, n people);
    ``families``: per listed family, (kind (``ROOM`` for the room), layout size, arena
    option, goals kept apart, people walk on) as arrays; ``room``: :func:`_room_row`'s.
    Returns ``(loaded, outcome, placed)``: ``outcome`` is the room's, or 4 when an open
    family's or the corridor's people could not all be placed."""
    key, randomize, h_radius, h_speed, r_radius, h = people
    kinds, sizes, arenas, separates, cycles = families
    scenario_seeds, lazy = chip[10], chip[11]
    entropy = np.empty(4, dtype=np.uint64)
    state = np.empty(4, dtype=np.uint64)
    half_buf = np.zeros(2, dtype=np.uint64)
    for j in range(rows.shape[0]):
        e = rows[j]
        _seeded(seeds[j], key, entropy, state)
        half_buf[:] = 0
        k = pcg64.integer(state, half_buf, 0, kinds.shape[0])
        drawn[j] = k
        if kinds[k] == ROOM:
            outcome, placed = _room_row(
                e, j, state, half_buf, room, walls, world, crowd, chip, calls, robot_starts
            )
        else:
            row_people = (
                randomize, h_radius, h_speed, r_radius, sizes[k], arenas[k], separates[k], h,
                cycles[k],
            )  # fmt: skip
            placed = _open_row(
                e, j, kinds[k], state, row_people, world, crowd, chip, calls, robot_starts
            )
            outcome = 0 if placed == h else room_kernels.NO_WALKERS
        if outcome != 0:
            return j, outcome, placed
        scenario_seeds[e], lazy[e] = seeds[j], True
    return rows.shape[0], 0, 0
