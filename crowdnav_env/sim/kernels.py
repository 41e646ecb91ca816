"""Compiled (numba) kernels of the hot paths: crowd steering, observations, transitions.

Each kernel loops over a batch in machine code, so one call serves a batch of one (a
``step()``) as cheaply as numpy cannot (numpy costs about a microsecond per array
operation, and an observation needs hundreds), and a batch of thousands (Monte-Carlo
rollouts) without building (batch x segments x rays) temporaries. The numpy functions of
:mod:`crowdnav_env.geometry` are the reference the tests check these kernels against.
Compiled code is cached on disk (``cache=True``): the first import on a machine compiles
for a few seconds, later ones load in milliseconds.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-12
#: Observation clipping (loose physical bounds that make the Box finite): metres, m/s.
OBS_MAX_DISTANCE = 100.0
OBS_MAX_SPEED = 10.0
_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")


# ------------------------------------------------------------------------ scalar geometry
@_inline
def _point_segment_distance(px, py, ax, ay, bx, by):
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    den = abx * abx + aby * aby
    t = (apx * abx + apy * aby) / den if den > _EPS else 0.0
    t = min(max(t, 0.0), 1.0)
    dx, dy = apx - t * abx, apy - t * aby
    return math.sqrt(dx * dx + dy * dy)


@_inline
def _segments_intersect(p0x, p0y, p1x, p1y, ax, ay, bx, by):
    rx, ry = p1x - p0x, p1y - p0y
    sx, sy = bx - ax, by - ay
    qx, qy = ax - p0x, ay - p0y
    den = rx * sy - ry * sx
    if abs(den) <= _EPS:
        return False
    t = (qx * sy - qy * sx) / den
    u = (qx * ry - qy * rx) / den
    return 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0


@_inline
def _segment_segment_distance(p0x, p0y, p1x, p1y, ax, ay, bx, by):
    if _segments_intersect(p0x, p0y, p1x, p1y, ax, ay, bx, by):
        return 0.0
    d = _point_segment_distance(p0x, p0y, ax, ay, bx, by)
    d = min(d, _point_segment_distance(p1x, p1y, ax, ay, bx, by))
    d = min(d, _point_segment_distance(ax, ay, p0x, p0y, p1x, p1y))
    return min(d, _point_segment_distance(bx, by, p0x, p0y, p1x, p1y))


@_inline
def _swept_clear(p0x, p0y, p1x, p1y, seg_a, seg_b, radius):
    for s in range(seg_a.shape[0]):
        d = _segment_segment_distance(
            p0x, p0y, p1x, p1y, seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1]
        )
        if d < radius:
            return False
    return True


@_inline
def _min_point_distance(px, py, seg_a, seg_b):
    best = np.inf
    for s in range(seg_a.shape[0]):
        best = min(
            best,
            _point_segment_distance(px, py, seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1]),
        )
    return best


@_inline
def _clip(x, limit):
    return min(max(x, -limit), limit)


@_inline
def _goal_frame(px, py, gx, gy):
    dx, dy = gx - px, gy - py
    dist = math.sqrt(dx * dx + dy * dy)
    if dist > 1e-9:
        return dx / dist, dy / dist, dist
    return 1.0, 0.0, dist


# ------------------------------------------------------------------------- batch kernels
@_jit
def point_clearance(points, seg_a, seg_b):
    """(P,) distance from points (P, 2) to the nearest segment."""
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        out[i] = _min_point_distance(points[i, 0], points[i, 1], seg_a, seg_b)
    return out


@_jit
def points_blocked(points, bounds, edge_a, edge_b, poly_start):
    """(P,) bool: outside the box ``bounds`` or inside a polygon (even-odd rule).

    Polygon ``k`` owns edges ``poly_start[k]:poly_start[k + 1]``.
    """
    out = np.empty(points.shape[0], dtype=np.bool_)
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        blocked = x < bounds[0] or x > bounds[2] or y < bounds[1] or y > bounds[3]
        k = 0
        while not blocked and k < poly_start.shape[0] - 1:
            inside = False
            for e in range(poly_start[k], poly_start[k + 1]):
                ay, by = edge_a[e, 1], edge_b[e, 1]
                if (ay > y) != (by > y):
                    xc = edge_a[e, 0] + (y - ay) * (edge_b[e, 0] - edge_a[e, 0]) / (by - ay)
                    if x < xc:
                        inside = not inside
            blocked = inside
            k += 1
        out[i] = blocked
    return out


@_jit
def segment_clearance(p0, p1, seg_a, seg_b):
    """(P,) distance from segments p0-p1 (P, 2) to the nearest static segment."""
    out = np.empty(p0.shape[0])
    for i in range(p0.shape[0]):
        best = np.inf
        for s in range(seg_a.shape[0]):
            best = min(
                best,
                _segment_segment_distance(
                    p0[i, 0],
                    p0[i, 1],
                    p1[i, 0],
                    p1[i, 1],
                    seg_a[s, 0],
                    seg_a[s, 1],
                    seg_b[s, 0],
                    seg_b[s, 1],
                ),
            )
        out[i] = best
    return out


@_jit
def goal_frames(positions, goal):
    """cos, sin of the robot-to-goal direction and the goal distance, each (B,)."""
    b = positions.shape[0]
    cos, sin, dist = np.empty(b), np.empty(b), np.empty(b)
    for i in range(b):
        cos[i], sin[i], dist[i] = _goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
    return cos, sin, dist


@_jit
def candidate_points(positions, goal, lattice):
    """(B, n, 2) world end points of every lattice action (lattice in the goal frame)."""
    b, n = positions.shape[0], lattice.shape[0]
    out = np.empty((b, n, 2))
    for i in range(b):
        c, s, _ = _goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
        for m in range(n):
            out[i, m, 0] = positions[i, 0] + lattice[m, 0] * c - lattice[m, 1] * s
            out[i, m, 1] = positions[i, 1] + lattice[m, 0] * s + lattice[m, 1] * c
    return out


@_inline
def _masks_row(px, py, c, s, lattice, seg_a, seg_b, radius, reach, out_row):
    # Broad phase: far from every static segment, every candidate is clear.
    if _min_point_distance(px, py, seg_a, seg_b) > reach + radius:
        for m in range(lattice.shape[0]):
            out_row[m] = True
        return
    for m in range(lattice.shape[0]):
        qx = px + lattice[m, 0] * c - lattice[m, 1] * s
        qy = py + lattice[m, 0] * s + lattice[m, 1] * c
        out_row[m] = _swept_clear(px, py, qx, qy, seg_a, seg_b, radius)


@_jit
def action_masks(positions, goal, lattice, seg_a, seg_b, radius, reach):
    """(B, n) bool: the robot disc swept to each candidate stays clear of every segment."""
    out = np.empty((positions.shape[0], lattice.shape[0]), dtype=np.bool_)
    for i in range(positions.shape[0]):
        c, s, _ = _goal_frame(positions[i, 0], positions[i, 1], goal[0], goal[1])
        _masks_row(
            positions[i, 0], positions[i, 1], c, s, lattice, seg_a, seg_b, radius, reach, out[i]
        )
    return out


@_jit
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
    b, n_h = positions.shape[0], human_r.shape[0]
    n_rays, n_act = ray_local.shape[0], lattice.shape[0]
    dim = 4 + 6 * k_nearest + n_rays + n_act
    out = np.zeros((b, dim), dtype=np.float32)
    masks = np.empty((b, n_act), dtype=np.bool_)
    best_d = np.empty(max(k_nearest, 1))
    best_i = np.empty(max(k_nearest, 1), dtype=np.int64)
    for i in range(b):
        px, py = positions[i, 0], positions[i, 1]
        c, s, dist = _goal_frame(px, py, goal[0], goal[1])
        dx, dy = displacements[i, 0], displacements[i, 1]
        out[i, 0] = min(dist, OBS_MAX_DISTANCE)
        out[i, 1] = dx * c + dy * s
        out[i, 2] = -dx * s + dy * c
        out[i, 3] = min(max(1.0 - steps[i] / horizon, 0.0), 1.0)
        # K nearest visible people, nearest first (ties: lower index first).
        found = 0
        if k_nearest > 0 and n_h > 0:
            t = steps[i]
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
                out[i, col] = _clip(rx * c + ry * s, OBS_MAX_DISTANCE)
                out[i, col + 1] = _clip(-rx * s + ry * c, OBS_MAX_DISTANCE)
                out[i, col + 2] = _clip(vx * c + vy * s, OBS_MAX_SPEED)
                out[i, col + 3] = _clip(-vx * s + vy * c, OBS_MAX_SPEED)
                out[i, col + 4] = _clip(best_d[slot] - human_r[h] - robot_r, OBS_MAX_DISTANCE)
                out[i, col + 5] = 1.0
        col = 4 + 6 * k_nearest
        for r in range(n_rays):
            ux = ray_local[r, 0] * c - ray_local[r, 1] * s
            uy = ray_local[r, 0] * s + ray_local[r, 1] * c
            best = ray_range
            for g in range(seg_a.shape[0]):
                sx, sy = seg_b[g, 0] - seg_a[g, 0], seg_b[g, 1] - seg_a[g, 1]
                den = ux * sy - uy * sx
                if abs(den) <= _EPS:
                    continue
                qx, qy = seg_a[g, 0] - px, seg_a[g, 1] - py
                tt = (qx * sy - qy * sx) / den
                uu = (qx * uy - qy * ux) / den
                if tt >= 0.0 and 0.0 <= uu <= 1.0 and tt < best:
                    best = tt
            out[i, col + r] = best
        _masks_row(px, py, c, s, lattice, seg_a, seg_b, robot_r, reach, masks[i])
        col += n_rays
        for m in range(n_act):
            out[i, col + m] = 1.0 if masks[i, m] else 0.0
    return out, masks


@_inline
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


@_jit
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
    b, n_h = positions.shape[0], human_r.shape[0]
    p1 = np.empty((b, 2))
    code = np.zeros(b, dtype=np.int8)
    gap = np.full(b, np.inf)
    dist = np.empty(b)
    success = np.empty(b, dtype=np.bool_)
    reward = np.empty(b)
    terms = np.zeros((b, 4))
    for i in range(b):
        px, py = positions[i, 0], positions[i, 1]
        c, s, prev_dist = _goal_frame(px, py, goal[0], goal[1])
        a = actions[i]
        qx = px + lattice[a, 0] * c - lattice[a, 1] * s
        qy = py + lattice[a, 0] * s + lattice[a, 1] * c
        p1[i, 0], p1[i, 1] = qx, qy
        t = steps[i]
        for h in range(n_h):
            r0x, r0y = tape_pos[t, h, 0] - px, tape_pos[t, h, 1] - py
            r1x, r1y = tape_pos[t + 1, h, 0] - qx, tape_pos[t + 1, h, 1] - qy
            dvx, dvy = r1x - r0x, r1y - r0y
            vv = dvx * dvx + dvy * dvy
            u = -(r0x * dvx + r0y * dvy) / vv if vv > 0.0 else 0.0
            u = min(max(u, 0.0), 1.0)
            cx, cy = r0x + u * dvx, r0y + u * dvy
            g = math.sqrt(cx * cx + cy * cy) - human_r[h] - robot_r
            gap[i] = min(gap[i], g)
        if gap[i] < 0.0:
            code[i] = 1
        if not _swept_clear(px, py, qx, qy, seg_a, seg_b, robot_r):
            code[i] = 2
        dx, dy = goal[0] - qx, goal[1] - qy
        dist[i] = math.sqrt(dx * dx + dy * dy)
        success[i] = dist[i] < robot_r and code[i] == 0
        reward[i] = _reward_row(
            prev_dist, dist[i], code[i], success[i], gap[i], reward_params, terms[i]
        )
    return p1, code, gap, success, dist, reward, terms


# ------------------------------------------------------------------------------- crowd
@_jit
def social_force_velocity(
    pos,
    vel,
    waypoints,
    waypoint_index,
    speeds,
    stopped,
    cap,
    radii,
    robot_pos,
    robot_r,
    has_robot,
    seg_a,
    seg_b,
    tau,
    a_h,
    b_h,
    anisotropy,
    a_o,
    b_o,
    dt,
    records,
    rows,
):
    """Desired velocities (H, 2) after one explicit social-force step of ``dt``.

    Also writes each person's position and desired velocity into its row ``rows[i]`` of
    ``records`` (pymunk's batch layout: x, y, vx, vy).
    """
    n = pos.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        px, py = pos[i, 0], pos[i, 1]
        w = waypoint_index[i]
        tx, ty = waypoints[i, w, 0] - px, waypoints[i, w, 1] - py
        dg = math.sqrt(tx * tx + ty * ty)
        ex, ey = tx / max(dg, 1e-9), ty / max(dg, 1e-9)
        speed = 0.0 if stopped[i] else min(speeds[i], dg / tau)  # slow down on arrival
        fx = (speed * ex - vel[i, 0]) / tau
        fy = (speed * ey - vel[i, 1]) / tau
        m = n + 1 if has_robot else n
        for j in range(m):
            if j == i:
                continue
            if j < n:
                ox, oy, orr = pos[j, 0], pos[j, 1], radii[j]
            else:
                ox, oy, orr = robot_pos[0], robot_pos[1], robot_r
            dx, dy = px - ox, py - oy
            d = math.sqrt(dx * dx + dy * dy)
            nx, ny = dx / max(d, 1e-9), dy / max(d, 1e-9)
            mag = a_h * math.exp((radii[i] + orr - d) / b_h)
            cos_phi = -(ex * nx + ey * ny)
            mag *= anisotropy + (1.0 - anisotropy) * (1.0 + cos_phi) / 2.0
            fx += mag * nx
            fy += mag * ny
        for g in range(seg_a.shape[0]):
            ax, ay = seg_a[g, 0], seg_a[g, 1]
            sx, sy = seg_b[g, 0] - ax, seg_b[g, 1] - ay
            den = sx * sx + sy * sy
            u = ((px - ax) * sx + (py - ay) * sy) / den if den > _EPS else 0.0
            u = min(max(u, 0.0), 1.0)
            dx, dy = px - (ax + u * sx), py - (ay + u * sy)
            d = math.sqrt(dx * dx + dy * dy)
            mag = a_o * math.exp((radii[i] - d) / b_o)
            fx += mag * dx / max(d, 1e-9)
            fy += mag * dy / max(d, 1e-9)
        vx, vy = vel[i, 0] + fx * dt, vel[i, 1] + fy * dt
        sp = math.sqrt(vx * vx + vy * vy)
        scale = min(1.0, max(cap[i], 1e-9) / max(sp, 1e-9))
        out[i, 0], out[i, 1] = vx * scale, vy * scale
        r = rows[i]
        records[r, 0], records[r, 1], records[r, 2], records[r, 3] = px, py, out[i, 0], out[i, 1]
    return out


@_jit
def crowd_update(
    records,
    rows,
    pos,
    vel,
    heading,
    waypoints,
    waypoint_index,
    stopped,
    dt,
    tolerance,
    cycle,
):
    """After a physics step: positions, velocities (displacement / dt) and headings from the
    pymunk records, then advance (``cycle``) or stop people who reached their waypoint.
    Updates the arrays in place."""
    n_w = waypoints.shape[1]
    for i in range(pos.shape[0]):
        x, y = records[rows[i], 0], records[rows[i], 1]
        vx, vy = (x - pos[i, 0]) / dt, (y - pos[i, 1]) / dt
        pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1] = x, y, vx, vy
        if vx * vx + vy * vy > 0.05 * 0.05:
            heading[i] = math.atan2(vy, vx)
        w = waypoint_index[i]
        dx, dy = waypoints[i, w, 0] - x, waypoints[i, w, 1] - y
        if dx * dx + dy * dy < tolerance * tolerance:
            if cycle:
                waypoint_index[i] = (w + 1) % n_w
            else:
                stopped[i] = True


@_jit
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


@_jit
def first_clear_pair(
    starts,
    goals,
    placed_starts,
    placed_goals,
    need,
    robot_start,
    robot_goal,
    robot_gap,
    occupied,
    occupied_need,
    separate_goals,
):
    """Index of the first proposed (start, goal) pair keeping every required gap, or -1.

    A start keeps ``robot_gap`` from the robot's start, ``need[j]`` from ``placed_starts[j]``
    and ``occupied_need[j]`` from ``occupied[j]``; a goal keeps ``robot_gap`` from the
    robot's goal and (if ``separate_goals``) ``need[j]`` from ``placed_goals[j]``.
    """
    for k in range(starts.shape[0]):
        sx, sy, gx, gy = starts[k, 0], starts[k, 1], goals[k, 0], goals[k, 1]
        ok = math.hypot(sx - robot_start[0], sy - robot_start[1]) >= robot_gap
        ok = ok and math.hypot(gx - robot_goal[0], gy - robot_goal[1]) >= robot_gap
        j = 0
        while ok and j < occupied.shape[0]:
            ok = math.hypot(sx - occupied[j, 0], sy - occupied[j, 1]) >= occupied_need[j]
            j += 1
        j = 0
        while ok and j < placed_starts.shape[0]:
            ok = math.hypot(sx - placed_starts[j, 0], sy - placed_starts[j, 1]) >= need[j]
            if ok and separate_goals:
                ok = math.hypot(gx - placed_goals[j, 0], gy - placed_goals[j, 1]) >= need[j]
            j += 1
        if ok:
            return k
    return -1


@_jit
def waypoint_chain(candidates, usable, start, n_legs, min_leg, clearance, seg_a, seg_b):
    """(n_legs, 2) waypoints: each the first unused usable candidate at least ``min_leg`` from
    the previous point whose straight leg keeps ``clearance`` from every segment (a point
    with no such candidate repeats the previous one: the person stands)."""
    out = np.empty((n_legs, 2))
    used = ~usable.copy()
    px, py = start[0], start[1]
    for leg in range(n_legs):
        for k in range(candidates.shape[0]):
            if used[k]:
                continue
            qx, qy = candidates[k, 0], candidates[k, 1]
            if math.hypot(qx - px, qy - py) < min_leg:
                continue
            if _swept_clear(px, py, qx, qy, seg_a, seg_b, clearance):
                used[k] = True
                px, py = qx, qy
                break
        out[leg, 0], out[leg, 1] = px, py
    return out
