"""Compiled (numba) kernels of scenario sampling: uniform points, free points, clear
start/goal pairs, walkers' waypoint chains, path existence on a grid."""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import (
    inline,
    jit,
    min_point_distance,
    point_blocked,
    swept_clear,
)


@jit
def scale_rows(u: np.ndarray, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    """``u[i, j] = low[j] + span[j] * u[i, j]`` in place: numpy's ``Generator.uniform``
    expression, element by element, without a broadcast over a 2-wide inner axis."""
    for i in range(u.shape[0]):
        for j in range(u.shape[1]):
            u[i, j] = low[j] + span[j] * u[i, j]
    return u


@jit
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
    min_clearance,
    bounds,
    edge_a,
    edge_b,
    poly_start,
    seg_a,
    seg_b,
):
    """Index of the first proposed (start, goal) pair keeping every required gap, or -1.

    A start keeps ``robot_gap`` from the robot's start, ``need[j]`` from ``placed_starts[j]``
    and ``occupied_need[j]`` from ``occupied[j]``; a goal keeps ``robot_gap`` from the
    robot's goal and (if ``separate_goals``) ``need[j]`` from ``placed_goals[j]``. A start
    also has a static clearance (0 where blocked by the map of ``bounds``, the polygons and
    the segments) of at least ``min_clearance`` (not tested when it is -inf).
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
        if ok and min_clearance > -np.inf:
            d = 0.0
            if not point_blocked(sx, sy, bounds, edge_a, edge_b, poly_start):
                d = min_point_distance(sx, sy, seg_a, seg_b)
            ok = d >= min_clearance
        if ok:
            return k
    return -1


#: Proposal layouts of :func:`place_from_draws` (what each family's (start, goal) pairs are
#: made of), and the uniform draws one round of ``k`` proposals takes in each.
CIRCLE, SQUARE, BOX, CORRIDOR = 0, 1, 2, 3
DRAWS_PER_PROPOSAL = (3, 5, 2, 4)


@inline
def _proposals(kind, prm, side, v, k, starts, goals):
    """Fill ``starts`` / ``goals`` (k, 2) from one round's uniform draws ``v``, laid out as the
    numpy expressions of each family drew them (same draws, same operations, same order):

    - CIRCLE, ``prm`` (radius, speed): ``angle = u(k) * 2 * pi``, ``noise = (u(k, 2) - 0.5) *
      speed``, start ``radius * (cos, sin) + noise``, goal ``-start``;
    - SQUARE, ``prm`` (width,): ``sign = -1 if u(k) > 0.5 else 1``, then ``u(k, 4)``: start
      ``(u0 * w * 0.5 * sign, (u1 - 0.5) * w)``, goal ``(u2 * w * 0.5 * -sign, (u3 - 0.5) * w)``;
    - BOX, ``prm`` (x0, y0, x1, y1): ``low + (high - low) * u(k, 2)``, start = goal;
    - CORRIDOR, ``prm`` (y_low, y_high, x_low, x_high, half_length), ``side`` +-1:
      ``y = uniform(y_low, y_high, (k, 2))``, ``x = uniform(x_low, x_high, k)``,
      ``end = side * (half_length - uniform(0.4, 0.4 * half_length, k))``: start ``(x, y0)``,
      goal ``(end, y1)`` (``uniform(a, b)`` is numpy's ``a + (b - a) * u``).
    """
    if kind == CIRCLE:
        radius, speed = prm[0], prm[1]
        for j in range(k):
            angle = v[j] * 2 * np.pi
            sx = radius * math.cos(angle) + (v[k + 2 * j] - 0.5) * speed
            sy = radius * math.sin(angle) + (v[k + 2 * j + 1] - 0.5) * speed
            starts[j, 0], starts[j, 1], goals[j, 0], goals[j, 1] = sx, sy, -sx, -sy
    elif kind == SQUARE:
        w = prm[0]
        for j in range(k):
            sign = -1.0 if v[j] > 0.5 else 1.0
            u = v[k + 4 * j : k + 4 * j + 4]
            starts[j, 0], starts[j, 1] = u[0] * w * 0.5 * sign, (u[1] - 0.5) * w
            goals[j, 0], goals[j, 1] = u[2] * w * 0.5 * -sign, (u[3] - 0.5) * w
    elif kind == BOX:
        span_x, span_y = prm[2] - prm[0], prm[3] - prm[1]
        for j in range(k):
            starts[j, 0] = prm[0] + span_x * v[2 * j]
            starts[j, 1] = prm[1] + span_y * v[2 * j + 1]
            goals[j, 0], goals[j, 1] = starts[j, 0], starts[j, 1]
    else:
        y_lo, y_span = prm[0], prm[1] - prm[0]
        x_lo, x_span = prm[2], prm[3] - prm[2]
        half_l = prm[4]
        e_span = 0.4 * half_l - 0.4
        for j in range(k):
            starts[j, 0] = x_lo + x_span * v[2 * k + j]
            starts[j, 1] = y_lo + y_span * v[2 * j]
            goals[j, 0] = side * (half_l - (0.4 + e_span * v[3 * k + j]))
            goals[j, 1] = y_lo + y_span * v[2 * j + 1]


@jit
def place_from_draws(
    draws,
    kind,
    prm,
    sides,
    k,
    first,
    starts,
    goals,
    radii,
    robot_start,
    robot_goal,
    robot_radius,
    spawn_gap,
    occupied,
    occupied_radii,
    separate_goals,
    min_clearances,
    bounds,
    edge_a,
    edge_b,
    poly_start,
    seg_a,
    seg_b,
):
    """Place people ``first``, ``first + 1``, ... one round of ``k`` proposals each, person
    ``i``'s made by :func:`_proposals` from its slice of ``draws`` (the rounds laid end to
    end, ``DRAWS_PER_PROPOSAL[kind] * k`` each), taking the first pair
    :func:`first_clear_pair` accepts into ``starts[i]`` / ``goals[i]``. Returns the first
    person whose round found none (its draws are used; the later rounds' are not), or the
    number of people when all were placed. The gaps are numpy's ``r + robot_radius + gap``,
    ``radii[:i] + r + gap`` and ``occupied_radii + r + gap``, evaluated in that order."""
    n = radii.shape[0]
    per_round = DRAWS_PER_PROPOSAL[kind] * k
    s = np.empty((k, 2))
    g = np.empty((k, 2))
    need = np.empty(n)
    occ_need = np.empty(occupied_radii.shape[0])
    for i in range(first, n):
        if (i - first + 1) * per_round > draws.shape[0]:
            return i
        r = radii[i]
        _proposals(kind, prm, sides[i], draws[(i - first) * per_round :], k, s, g)
        for j in range(i):
            need[j] = radii[j] + r + spawn_gap
        for j in range(occupied_radii.shape[0]):
            occ_need[j] = occupied_radii[j] + r + spawn_gap
        hit = first_clear_pair(
            s,
            g,
            starts[:i],
            goals[:i],
            need[:i],
            robot_start,
            robot_goal,
            r + robot_radius + spawn_gap,
            occupied,
            occ_need,
            separate_goals,
            min_clearances[i],
            bounds,
            edge_a,
            edge_b,
            poly_start,
            seg_a,
            seg_b,
        )
        if hit < 0:
            return i
        starts[i, 0], starts[i, 1] = s[hit, 0], s[hit, 1]
        goals[i, 0], goals[i, 1] = g[hit, 0], g[hit, 1]
    return n


@jit
def waypoint_chains(
    candidates,
    starts,
    n_legs,
    min_leg,
    clearances,
    seg_a,
    seg_b,
    usable_clearances,
    bounds,
    edge_a,
    edge_b,
    poly_start,
):
    """(W, n_legs, 2) waypoints of W walkers, walker i's from its own candidates
    ``candidates[i]`` (C, 2), ``starts[i]``, ``clearances[i]`` and ``usable_clearances[i]``:
    each the first unused usable candidate at least ``min_leg`` from the previous point whose
    straight leg keeps the clearance from every segment (a point with no such candidate
    repeats the previous one: the person stands).

    A candidate is usable when its static clearance (0 inside an obstacle or out of
    ``bounds``, see :func:`~crowdnav_env.geometry_kernels.static_clearance`) is at least the
    usable clearance; it is evaluated only for the candidates the chain visits.
    """
    n_walkers, n_cand = candidates.shape[0], candidates.shape[1]
    out = np.empty((n_walkers, n_legs, 2))
    # 0: not yet known, 1: usable, 2: unusable or taken by an earlier leg.
    state = np.empty(n_cand, dtype=np.int8)
    for w in range(n_walkers):
        state[:] = 0
        px, py = starts[w, 0], starts[w, 1]
        for leg in range(n_legs):
            for k in range(n_cand):
                if state[k] == 2:
                    continue
                qx, qy = candidates[w, k, 0], candidates[w, k, 1]
                if math.hypot(qx - px, qy - py) < min_leg:
                    continue
                if state[k] == 0:
                    d = 0.0
                    if not point_blocked(qx, qy, bounds, edge_a, edge_b, poly_start):
                        d = min_point_distance(qx, qy, seg_a, seg_b)
                    state[k] = 1 if d >= usable_clearances[w] else 2
                    if state[k] == 2:
                        continue
                if swept_clear(px, py, qx, qy, seg_a, seg_b, clearances[w]):
                    state[k] = 2
                    px, py = qx, qy
                    break
            out[w, leg, 0], out[w, leg, 1] = px, py
    return out


@jit
def first_free_point(
    points, min_clearance, away, min_distance, bounds, edge_a, edge_b, poly_start, seg_a, seg_b
):
    """Index of the first of ``points`` (P, 2) whose static clearance (0 where blocked) is at
    least ``min_clearance`` and whose distance to ``away`` (2,) is at least ``min_distance``
    (skipped when ``away`` is empty; the distance rounds as numpy's ``norm`` does), or -1."""
    for k in range(points.shape[0]):
        x, y = points[k, 0], points[k, 1]
        if away.shape[0]:
            dx, dy = x - away[0], y - away[1]
            if math.sqrt(dx * dx + dy * dy) < min_distance:
                continue
        d = 0.0
        if not point_blocked(x, y, bounds, edge_a, edge_b, poly_start):
            d = min_point_distance(x, y, seg_a, seg_b)
        if d >= min_clearance:
            return k
    return -1


@inline
def _nearest_cell(x, centres):
    """Index of the cell centre nearest to ``x`` (uniform centres; as ``np.rint`` rounds)."""
    n = centres.shape[0]
    step = centres[1] - centres[0] if n > 1 else 1.0
    return min(max(int(np.rint((x - centres[0]) / step)), 0), n - 1)


@jit
def grid_reachable(free, xs, ys, a, b):
    """Whether point ``b`` is in the 4-connected free component of point ``a`` on the bool
    grid ``free`` (ny, nx) of cell centres ``xs`` x ``ys`` (each point in its nearest cell):
    a flood fill from ``a`` that stops on reaching ``b``."""
    ny, nx = free.shape
    j0, i0 = _nearest_cell(a[1], ys), _nearest_cell(a[0], xs)
    j1, i1 = _nearest_cell(b[1], ys), _nearest_cell(b[0], xs)
    if not (free[j0, i0] and free[j1, i1]):
        return False
    seen = np.zeros((ny, nx), dtype=np.bool_)
    stack = np.empty(ny * nx, dtype=np.int64)
    seen[j0, i0] = True
    stack[0] = j0 * nx + i0
    top = 1
    target = j1 * nx + i1
    while top:
        top -= 1
        c = stack[top]
        if c == target:
            return True
        j, i = c // nx, c % nx
        for dj, di in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            jj, ii = j + dj, i + di
            if 0 <= jj < ny and 0 <= ii < nx and free[jj, ii] and not seen[jj, ii]:
                seen[jj, ii] = True
                stack[top] = jj * nx + ii
                top += 1
    return False
