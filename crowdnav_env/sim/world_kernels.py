"""Compiled (numba) kernels of the batched world: candidate points, action masks,
observations, transitions with continuous collision checks, rewards (see
:mod:`crowdnav_env.geometry_kernels` for the shared primitives)."""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import (
    EPS,
    clip_abs,
    goal_frame,
    inline,
    jit,
    point_segment_distance,
    swept_clear,
)

#: Observation clipping (loose physical bounds that make the Box finite): metres, m/s.
OBS_MAX_DISTANCE = 100.0
OBS_MAX_SPEED = 10.0


@jit
def goal_frames(positions, goal):
    """cos, sin of the robot-to-goal direction and the goal distance, each (B,)."""
    b = positions.shape[0]
    cos, sin, dist = np.empty(b), np.empty(b), np.empty(b)
    for i in range(b):
        cos[i], sin[i], dist[i] = goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
    return cos, sin, dist


@jit
def candidate_points(positions, goal, lattice):
    """(B, n, 2) world end points of every lattice action (lattice in the goal frame)."""
    b, n = positions.shape[0], lattice.shape[0]
    out = np.empty((b, n, 2))
    for i in range(b):
        c, s, _ = goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
        for m in range(n):
            out[i, m, 0] = positions[i, 0] + lattice[m, 0] * c - lattice[m, 1] * s
            out[i, m, 1] = positions[i, 1] + lattice[m, 0] * s + lattice[m, 1] * c
    return out


@inline
def _masks_row(px, py, c, s, lattice, seg_a, seg_b, radius, reach, out_row):
    # One pass over the segments gives both phases. Broad: far from every segment (their
    # least distance, as min_point_distance computes it), every candidate is clear. Narrow:
    # only segments within reach + radius of the robot can come within radius of a move (a
    # move is at most reach long), so the candidates are tested against those alone. The
    # others are farther than radius + 1 um from every move, far beyond the distances'
    # rounding, so the masks are the same (tested against all segments on 480,000 positions).
    cut = reach + radius + 1e-6
    near_a, near_b = np.empty_like(seg_a), np.empty_like(seg_b)
    k, nearest = 0, np.inf
    for j in range(seg_a.shape[0]):
        d = point_segment_distance(px, py, seg_a[j, 0], seg_a[j, 1], seg_b[j, 0], seg_b[j, 1])
        nearest = min(nearest, d)
        if d <= cut:
            near_a[k], near_b[k] = seg_a[j], seg_b[j]
            k += 1
    if nearest > reach + radius:
        for m in range(lattice.shape[0]):
            out_row[m] = True
        return
    for m in range(lattice.shape[0]):
        qx = px + lattice[m, 0] * c - lattice[m, 1] * s
        qy = py + lattice[m, 0] * s + lattice[m, 1] * c
        out_row[m] = swept_clear(px, py, qx, qy, near_a[:k], near_b[:k], radius)


@jit
def action_masks(positions, goal, lattice, seg_a, seg_b, radius, reach):
    """(B, n) bool: the robot disc swept to each candidate stays clear of every segment."""
    out = np.empty((positions.shape[0], lattice.shape[0]), dtype=np.bool_)
    for i in range(positions.shape[0]):
        c, s, _ = goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
        _masks_row(
            positions[i, 0], positions[i, 1], c, s, lattice, seg_a, seg_b, radius, reach, out[i]
        )
    return out


@inline
def observe_row(
    out_row,
    mask_row,
    px,
    py,
    dx,
    dy,
    step,
    horizon,
    goal,
    tape_pos,
    tape_vel,
    human_r,
    robot_r,
    sensor_range,
    k_nearest,
    ray_local,
    ray_range,
    seg_a,
    seg_b,
    lattice,
    reach,
    best_d,
    best_i,
):
    """One row of :func:`observe` into ``out_row`` / ``mask_row`` (``best_d`` / ``best_i``:
    scratch of ``max(k_nearest, 1)``); shared with the vector env's many-world kernels."""
    n_h = human_r.shape[0]
    n_rays, n_act = ray_local.shape[0], lattice.shape[0]
    c, s, dist = goal_frame(px, py, goal[0], goal[1])
    out_row[0] = min(dist, OBS_MAX_DISTANCE)
    out_row[1] = dx * c + dy * s
    out_row[2] = -dx * s + dy * c
    out_row[3] = min(max(1.0 - step / horizon, 0.0), 1.0)
    # K nearest visible people, nearest first (ties: lower index first).
    found = 0
    if k_nearest > 0 and n_h > 0:
        t = step
        for h in range(n_h):
            rx, ry = tape_pos[t, h, 0] - px, tape_pos[t, h, 1] - py
            d = math.sqrt(rx * rx + ry * ry)
            if d > sensor_range:
                continue
            j = found if found < k_nearest else k_nearest
            if j == k_nearest and d >= best_d[k_nearest - 1]:
                continue
            if j == k_nearest:
                j = k_nearest - 1
            else:
                found += 1
            while j > 0 and best_d[j - 1] > d:
                best_d[j], best_i[j] = best_d[j - 1], best_i[j - 1]
                j -= 1
            best_d[j], best_i[j] = d, h
        for slot in range(found):
            h = best_i[slot]
            rx, ry = tape_pos[t, h, 0] - px, tape_pos[t, h, 1] - py
            vx, vy = tape_vel[t, h, 0], tape_vel[t, h, 1]
            col = 4 + 6 * slot
            out_row[col] = clip_abs(rx * c + ry * s, OBS_MAX_DISTANCE)
            out_row[col + 1] = clip_abs(-rx * s + ry * c, OBS_MAX_DISTANCE)
            out_row[col + 2] = clip_abs(vx * c + vy * s, OBS_MAX_SPEED)
            out_row[col + 3] = clip_abs(-vx * s + vy * c, OBS_MAX_SPEED)
            out_row[col + 4] = clip_abs(best_d[slot] - human_r[h] - robot_r, OBS_MAX_DISTANCE)
            out_row[col + 5] = 1.0
    col = 4 + 6 * k_nearest
    for r in range(n_rays):
        ux = ray_local[r, 0] * c - ray_local[r, 1] * s
        uy = ray_local[r, 0] * s + ray_local[r, 1] * c
        best = ray_range
        for g in range(seg_a.shape[0]):
            sx, sy = seg_b[g, 0] - seg_a[g, 0], seg_b[g, 1] - seg_a[g, 1]
            den = ux * sy - uy * sx
            if abs(den) <= EPS:
                continue
            qx, qy = seg_a[g, 0] - px, seg_a[g, 1] - py
            tt = (qx * sy - qy * sx) / den
            uu = (qx * uy - qy * ux) / den
            if tt >= 0.0 and 0.0 <= uu <= 1.0 and tt < best:
                best = tt
        out_row[col + r] = best
    _masks_row(px, py, c, s, lattice, seg_a, seg_b, robot_r, reach, mask_row)
    col += n_rays
    for m in range(n_act):
        out_row[col + m] = 1.0 if mask_row[m] else 0.0


@jit
def observe(
    positions,
    displacements,
    steps,
    horizon,
    goal,
    tape_pos,
    tape_vel,
    human_r,
    robot_r,
    sensor_range,
    k_nearest,
    ray_local,
    ray_range,
    seg_a,
    seg_b,
    lattice,
    reach,
):
    """Flat observations (B, D) float32 and action masks (B, n); layout in env.py."""
    b = positions.shape[0]
    n_rays, n_act = ray_local.shape[0], lattice.shape[0]
    dim = 4 + 6 * k_nearest + n_rays + n_act
    out = np.zeros((b, dim), dtype=np.float32)
    masks = np.empty((b, n_act), dtype=np.bool_)
    best_d = np.empty(max(k_nearest, 1))
    best_i = np.empty(max(k_nearest, 1), dtype=np.int64)
    for i in range(b):
        observe_row(
            out[i],
            masks[i],
            positions[i, 0],
            positions[i, 1],
            displacements[i, 0],
            displacements[i, 1],
            steps[i],
            horizon,
            goal,
            tape_pos,
            tape_vel,
            human_r,
            robot_r,
            sensor_range,
            k_nearest,
            ray_local,
            ray_range,
            seg_a,
            seg_b,
            lattice,
            reach,
            best_d,
            best_i,
        )
    return out, masks


@inline
def _reward_row(prev_dist, dist, code, success, gap, reward_params, terms_row):
    # CrowdNav's exclusive terms (collision, else success, else discomfort) plus progress.
    success_reward, collision_penalty, discomfort_dist, discomfort_scale, progress_coef = (
        reward_params[0],
        reward_params[1],
        reward_params[2],
        reward_params[3],
        reward_params[4],
    )
    if code != 0:
        terms_row[1] = collision_penalty
    elif success:
        terms_row[0] = success_reward
    elif gap < discomfort_dist:
        terms_row[2] = (gap - discomfort_dist) * discomfort_scale
    terms_row[3] = progress_coef * (prev_dist - dist)
    return terms_row[0] + terms_row[1] + terms_row[2] + terms_row[3]


@inline
def transition_row(
    px, py, a, t, goal, lattice, tape_pos, human_r, robot_r, seg_a, seg_b, reward_params, terms_row
):
    """One row of :func:`transition` (terms into ``terms_row``): returns the end point, the
    collision code, the smallest gap, success, the goal distance and the reward."""
    c, s, prev_dist = goal_frame(px, py, goal[0], goal[1])
    qx = px + lattice[a, 0] * c - lattice[a, 1] * s
    qy = py + lattice[a, 0] * s + lattice[a, 1] * c
    gap = np.inf
    for h in range(human_r.shape[0]):
        r0x, r0y = tape_pos[t, h, 0] - px, tape_pos[t, h, 1] - py
        r1x, r1y = tape_pos[t + 1, h, 0] - qx, tape_pos[t + 1, h, 1] - qy
        dvx, dvy = r1x - r0x, r1y - r0y
        vv = dvx * dvx + dvy * dvy
        u = -(r0x * dvx + r0y * dvy) / vv if vv > 0.0 else 0.0
        u = min(max(u, 0.0), 1.0)
        cx, cy = r0x + u * dvx, r0y + u * dvy
        g = math.sqrt(cx * cx + cy * cy) - human_r[h] - robot_r
        gap = min(gap, g)
    code = 0
    if gap < 0.0:
        code = 1
    if not swept_clear(px, py, qx, qy, seg_a, seg_b, robot_r):
        code = 2
    dx, dy = goal[0] - qx, goal[1] - qy
    dist = math.sqrt(dx * dx + dy * dy)
    success = dist < robot_r and code == 0
    reward = _reward_row(prev_dist, dist, code, success, gap, reward_params, terms_row)
    return qx, qy, code, gap, success, dist, reward


@jit
def transition(
    positions,
    actions,
    steps,
    goal,
    lattice,
    tape_pos,
    human_r,
    robot_r,
    seg_a,
    seg_b,
    reward_params,
):
    """Move along lattice actions for one step; continuous collision checks; rewards.

    Returns end points (B, 2), collision codes (B,) int8 (0 none, 1 human, 2 obstacle),
    the smallest surface gap to a person during the step (B,), success (B,), the final goal
    distance (B,), the reward (B,) and its terms (B, 4) (see :func:`rewards`).
    """
    b = positions.shape[0]
    p1 = np.empty((b, 2))
    code = np.zeros(b, dtype=np.int8)
    gap = np.full(b, np.inf)
    dist = np.empty(b)
    success = np.empty(b, dtype=np.bool_)
    reward = np.empty(b)
    terms = np.zeros((b, 4))
    for i in range(b):
        p1[i, 0], p1[i, 1], code[i], gap[i], success[i], dist[i], reward[i] = transition_row(
            positions[i, 0],
            positions[i, 1],
            actions[i],
            steps[i],
            goal,
            lattice,
            tape_pos,
            human_r,
            robot_r,
            seg_a,
            seg_b,
            reward_params,
            terms[i],
        )
    return p1, code, gap, success, dist, reward, terms


@jit
def rewards(prev_dist, dist, code, success, gap, reward_params):
    """CrowdNav's exclusive terms plus progress shaping: total (B,), terms (B, 4) in the
    order success, collision, discomfort, progress. ``reward_params``: success reward,
    collision penalty, discomfort distance, discomfort factor * dt, progress coefficient."""
    b = dist.shape[0]
    total = np.empty(b)
    terms = np.zeros((b, 4))
    for i in range(b):
        total[i] = _reward_row(
            prev_dist[i], dist[i], code[i], success[i], gap[i], reward_params, terms[i]
        )
    return total, terms


@jit
def costmap(positions, cos, sin, goal, robot_r, human_pos, human_vel, human_r, sensor_range,
            grid, gres, origin, s, res):  # fmt: skip
    """(B, 5, S, S) float32 local goal-aligned images (``CrowdWorld.costmap``): obstacles,
    people, people's summed velocities along the frame's x and y, the goal disc.

    ``human_pos`` / ``human_vel`` (B, H, 2) are the people at each row's step. Each person
    touches only the cells of its bounding box (a margin of a cell), so a row costs
    O(S^2 + H r^2) instead of the numpy form's O(S^2 H); every cell test is the numpy form's.
    """
    b, h = positions.shape[0], human_pos.shape[1]
    out = np.zeros((b, 5, s, s), dtype=np.float32)
    half = (s - 1) / 2
    gy_n, gx_n = grid.shape[0], grid.shape[1]
    wx = np.empty((s, s))
    wy = np.empty((s, s))
    vel = np.zeros((2, s, s))  # summed in float64, as the numpy form does
    for r in range(b):
        c, sn = cos[r], sin[r]
        px, py = positions[r, 0], positions[r, 1]
        for i in range(s):
            lx = (i - half) * res
            for j in range(s):
                ly = (j - half) * res
                x = px + (lx * c - ly * sn)
                y = py + (lx * sn + ly * c)
                wx[i, j], wy[i, j] = x, y
                ix = math.floor((x - origin[0]) / gres)
                iy = math.floor((y - origin[1]) / gres)
                if 0 <= ix < gx_n and 0 <= iy < gy_n:
                    out[r, 0, i, j] = 1.0 if grid[iy, ix] else 0.0
                else:
                    out[r, 0, i, j] = 1.0
                dx, dy = x - goal[0], y - goal[1]
                if math.sqrt(dx * dx + dy * dy) < robot_r:
                    out[r, 4, i, j] = 1.0
        for k in range(h):
            hx, hy = human_pos[r, k, 0], human_pos[r, k, 1]
            rx, ry = hx - px, hy - py
            if math.sqrt(rx * rx + ry * ry) > sensor_range:
                continue
            rad = human_r[k]
            vx = human_vel[r, k, 0] * c + human_vel[r, k, 1] * sn
            vy = -human_vel[r, k, 0] * sn + human_vel[r, k, 1] * c
            # The person's centre in cell units of the local frame (the inverse rotation).
            ci = (rx * c + ry * sn) / res + half
            cj = (-rx * sn + ry * c) / res + half
            reach = rad / res + 1.0
            i0, i1 = max(0, math.floor(ci - reach)), min(s - 1, math.ceil(ci + reach))
            j0, j1 = max(0, math.floor(cj - reach)), min(s - 1, math.ceil(cj + reach))
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    dx, dy = wx[i, j] - hx, wy[i, j] - hy
                    if math.sqrt(dx * dx + dy * dy) < rad:
                        out[r, 1, i, j] = 1.0
                        vel[0, i, j] += vx
                        vel[1, i, j] += vy
        if h:
            for i in range(s):
                for j in range(s):
                    out[r, 2, i, j] = min(max(vel[0, i, j], -OBS_MAX_SPEED), OBS_MAX_SPEED)
                    out[r, 3, i, j] = min(max(vel[1, i, j], -OBS_MAX_SPEED), OBS_MAX_SPEED)
                    vel[0, i, j] = vel[1, i, j] = 0.0
    return out
