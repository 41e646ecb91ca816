"""Compiled kernels over many worlds at once: row ``j`` is env ``rows[j]`` of a
:class:`~crowdnav_env.vector.batch.WorldBatch`, with its own goal, tape, people and static
segments. Each row runs the single-world kernels' row functions
(:func:`~crowdnav_env.sim.world_kernels.observe_row`, ``transition_row``), so a vector env's
step gives bit for bit what one env per world gives."""

from __future__ import annotations

import numpy as np

from crowdnav_env.geometry_kernels import jit
from crowdnav_env.sim.crowd_kernels import advance
from crowdnav_env.sim.world_kernels import observe_row, transition_row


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
    for j in range(b):
        e = rows[j]
        n_seg = n_segments[e]
        observe_row(
            out[j],
            masks[j],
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
    return out, masks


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
    for j in range(b):
        e = rows[j]
        n_seg = n_segments[e]
        x0, y0 = positions[e, 0], positions[e, 1]
        x1, y1, code[j], gap[j], success[j], _, reward[j] = transition_row(
            x0,
            y0,
            actions[j],
            steps[e],
            goals[e],
            lattice,
            tape_pos[e],
            human_r[e, : n_humans[e]],
            robot_r[e],
            seg_a[e, :n_seg],
            seg_b[e, :n_seg],
            reward_params,
            terms[j],
        )
        displacements[e, 0], displacements[e, 1] = x1 - x0, y1 - y0
        positions[e, 0], positions[e, 1] = x1, y1
        t = steps[e] + 1
        steps[e] = t
        paths[e, t, 0], paths[e, t, 1] = x1, y1
        if not min_gap[e] <= gap[j]:  # np.minimum
            min_gap[e] = gap[j]
        if gap[j] < discomfort_dist:
            discomfort[e] += 1
        terminated[j] = success[j] or code[j] != 0
        truncated[j] = t >= horizon
    return code, gap, success, reward, terms, terminated, truncated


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
    for j in range(rows.shape[0]):
        e = rows[j]
        h, w, n_e = n_humans[e], n_waypoints[e], n_edges[e]
        if h == 0 or stops[j] <= starts[j]:
            continue
        advance(
            stops[j] - starts[j],
            tape_pos[e, :, :h],
            tape_vel[e, :, :h],
            head_out[:, :h],
            starts[j],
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
            each_body,
            space_step,
        )


@jit
def out_of_range(actions, n):
    """Whether any of ``actions`` (int64) lies outside [0, n)."""
    for a in actions:  # noqa: SIM110 (a plain loop: numba compiles it)
        if a < 0 or a >= n:
            return True
    return False
