"""Compiled (numba) kernels of the crowd: social-force steering and the per-step update."""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import EPS, jit
from crowdnav_env.sim.chipmunk_kernels import call_each_body, call_space_step


# ------------------------------------------------------------------------------- crowd
@jit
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
            u = ((px - ax) * sx + (py - ay) * sy) / den if den > EPS else 0.0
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


@jit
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


@jit
def advance(
    frames,
    out_pos,
    out_vel,
    out_head,
    start,
    pos,
    vel,
    heading,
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
    params,
    cycle,
    substeps,
    records,
    rows,
    counter,
    space,
    data,
    set_bodies,
    get_bodies,
    each_body,
    space_step,
):
    """Step the crowd ``frames`` frames and write frame ``f`` to ``out_*[start + f]``.

    Each frame: the social-force velocities into ``records``, pymunk's batch write of every
    body, ``substeps`` chipmunk steps, its batch read back into ``records`` (``counter`` is
    the records' element count, zeroed before each pass) and :func:`crowd_update`; the same
    C calls as ``pymunk.batch.set_space_bodies``, ``Space.step`` and ``get_space_bodies``.
    ``params``: tau, A and B of people, anisotropy, A and B of obstacles, dt, goal tolerance.
    """
    tau, a_h, b_h, anisotropy, a_o, b_o, dt, tolerance = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
        params[7],
    )
    h = dt / substeps
    for f in range(frames):
        social_force_velocity(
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
        )
        counter[0] = 0
        call_each_body(each_body, (space, set_bodies, data))
        for _ in range(substeps):
            call_space_step(space_step, (space, h))
        counter[0] = 0
        call_each_body(each_body, (space, get_bodies, data))
        crowd_update(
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
        )
        t = start + f
        out_pos[t] = pos
        out_vel[t] = vel
        out_head[t] = heading
