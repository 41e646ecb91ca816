"""Pure-numpy reference versions of the compiled kernels (:mod:`crowdnav_env.sim.world_kernels`,
and the room's path check ``scenarios.sampling.path_exists`` against scipy's labelling).

Written with the array functions of :mod:`crowdnav_env.geometry` and no loops, they are
what the tests check the kernels against and what ``benchmarks/kernels_vs_numpy.py`` times
them against (the measured reason the hot paths are compiled).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import ndimage

from crowdnav_env import geometry
from crowdnav_env.sim import world_kernels
from crowdnav_env.sim.world import (
    COSTMAP_CHANNELS,
    PERSON_FEATURES,
    CrowdWorld,
    Transition,
    _points,
)


def goal_frame(world: CrowdWorld, positions: np.ndarray) -> tuple[np.ndarray, ...]:
    g = world._goal - positions
    dist = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
    far = dist > 1e-9
    safe = np.where(far, dist, 1.0)
    return np.where(far, g[:, 0] / safe, 1.0), np.where(far, g[:, 1] / safe, 0.0), dist


def swept_clear(world: CrowdWorld, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Whether the robot disc swept from ``p0`` (B, 2) to ``p1`` (B, M, 2) stays clear."""
    q0 = np.broadcast_to(p0[:, None, :], p1.shape)
    d = geometry.segment_segment_distance(q0, p1, world._seg_a, world._seg_b)
    return d.min(-1) >= world._robot_r


def action_masks(world: CrowdWorld, positions: np.ndarray) -> np.ndarray:
    cos, sin, _ = goal_frame(world, positions)
    cand = positions[:, None, :] + geometry.rotate(world.lattice[None], cos[:, None], sin[:, None])
    return swept_clear(world, positions, cand)


def observe(
    world: CrowdWorld, positions: np.ndarray, disp: np.ndarray, steps: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`CrowdWorld.observe` in numpy."""
    c = world.config
    b, k = len(positions), c.k_nearest
    cos, sin, dist = goal_frame(world, positions)
    out = np.zeros((b, world.obs_dim), dtype=np.float32)
    out[:, 0] = np.minimum(dist, world_kernels.OBS_MAX_DISTANCE)
    out[:, 1] = disp[:, 0] * cos + disp[:, 1] * sin
    out[:, 2] = -disp[:, 0] * sin + disp[:, 1] * cos
    out[:, 3] = np.clip(1.0 - steps / world.horizon, 0.0, 1.0)
    if k and world.scenario.n_humans:
        rel = world.tape.positions[steps] - positions[:, None, :]
        vel = world.tape.velocities[steps]
        d = np.sqrt(rel[..., 0] ** 2 + rel[..., 1] ** 2)
        visible = d <= c.sensor_range
        order = np.argsort(np.where(visible, d, np.inf), axis=1, kind="stable")[:, :k]
        rows = np.arange(b)[:, None]
        m = order.shape[1]
        rx, ry = rel[rows, order, 0], rel[rows, order, 1]
        vx, vy = vel[rows, order, 0], vel[rows, order, 1]
        cs, sn = cos[:, None], sin[:, None]
        lim_d, lim_v = world_kernels.OBS_MAX_DISTANCE, world_kernels.OBS_MAX_SPEED
        slots = np.zeros((b, k, PERSON_FEATURES))
        slots[:, :m, 0] = np.clip(rx * cs + ry * sn, -lim_d, lim_d)
        slots[:, :m, 1] = np.clip(-rx * sn + ry * cs, -lim_d, lim_d)
        slots[:, :m, 2] = np.clip(vx * cs + vy * sn, -lim_v, lim_v)
        slots[:, :m, 3] = np.clip(-vx * sn + vy * cs, -lim_v, lim_v)
        gap = d[rows, order] - world._human_r[order] - world._robot_r
        slots[:, :m, 4] = np.clip(gap, -lim_d, lim_d)
        slots[:, :m, 5] = 1.0
        slots[:, :m] *= visible[rows, order][..., None]
        out[:, 4 : 4 + k * PERSON_FEATURES] = slots.reshape(b, -1)
    col = 4 + k * PERSON_FEATURES
    if c.n_rays:
        dirs = geometry.rotate(world._ray_local[None], cos[:, None], sin[:, None])
        out[:, col : col + c.n_rays] = geometry.ray_segment_distance(
            positions, dirs, world._seg_a, world._seg_b, c.ray_range
        )
    masks = action_masks(world, positions)
    out[:, col + c.n_rays :] = masks
    return out, masks


def transition(
    world: CrowdWorld, positions: np.ndarray, actions: np.ndarray, steps: np.ndarray
) -> Transition:
    """:meth:`CrowdWorld.transition` (without rewards) in numpy."""
    cos, sin, _ = goal_frame(world, positions)
    p1 = positions + geometry.rotate(world.lattice[actions], cos, sin)
    code = np.zeros(len(positions), dtype=np.int8)
    gap = np.full(len(positions), np.inf)
    if world.scenario.n_humans:
        h0, h1 = world.tape.positions[steps], world.tape.positions[steps + 1]
        dmin, _ = geometry.moving_points_min_distance(
            h0 - positions[:, None, :], h1 - p1[:, None, :]
        )
        gap = (dmin - world._human_r - world._robot_r).min(-1)
        code[gap < 0] = 1
    code[~swept_clear(world, positions, p1[:, None, :])[:, 0]] = 2
    g = world._goal - p1
    dist = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
    return Transition(p1, code, gap, (dist < world._robot_r) & (code == 0), dist)


def predicted_gaps(people: np.ndarray, lattice: np.ndarray, dt: float, horizon: float):
    """The safety layer's predicted gaps (B, n) in numpy (``crowdnav_env.safety_kernels``):
    people (B, K, 6) as observed, lattice (n, 2) move end points."""
    rel, vel, gap = people[..., 0:2], people[..., 2:4], people[..., 4]
    present = people[..., 5] > 0.5
    radii = np.linalg.norm(rel, axis=-1) - gap  # (B, K): both radii
    w = vel[:, None, :, :] - (lattice / dt)[None, :, None, :]  # (B, n, K, 2)
    p = rel[:, None, :, :]
    ww = np.einsum("bnkd,bnkd->bnk", w, w)
    t = -np.einsum("bnkd,bnkd->bnk", np.broadcast_to(p, w.shape), w) / np.maximum(ww, 1e-12)
    t = np.clip(t, 0.0, horizon)
    closest = np.linalg.norm(p + w * t[..., None], axis=-1) - radii[:, None, :]
    closest = np.where(present[:, None, :], closest, np.inf)
    return closest.min(axis=-1) if closest.shape[-1] else np.full(closest.shape[:2], np.inf)


def costmap(world: CrowdWorld, positions: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``CrowdWorld.costmap`` as numpy array expressions (every person tested at every
    cell)."""
    c = world.config
    s, res = c.costmap_size, c.costmap_resolution
    positions = _points(positions)
    b = len(positions)
    steps = world._steps(steps, b)
    cos, sin, _ = world.goal_frame(positions)
    ax = (np.arange(s) - (s - 1) / 2) * res
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    local = np.stack([gx, gy], -1)  # (S, S, 2)
    cells = positions[:, None, None, :] + geometry.rotate(
        local[None], cos[:, None, None], sin[:, None, None]
    )  # (B, S, S, 2)
    out = np.zeros((b, len(COSTMAP_CHANNELS), s, s), dtype=np.float32)
    grid, gres, origin = world.scenario.static_map.occupancy
    idx = np.floor((cells - origin) / gres).astype(np.int64)
    inside = (
        (idx[..., 0] >= 0)
        & (idx[..., 0] < grid.shape[1])
        & (idx[..., 1] >= 0)
        & (idx[..., 1] < grid.shape[0])
    )
    occ = np.ones(cells.shape[:-1], dtype=bool)
    occ[inside] = grid[idx[..., 1][inside], idx[..., 0][inside]]
    out[:, 0] = occ
    if world.scenario.n_humans:
        hp, hv = world.tape.positions[steps], world.tape.velocities[steps]  # (B, H, 2)
        rel = cells[:, :, :, None, :] - hp[:, None, None, :, :]
        on = np.sqrt((rel**2).sum(-1)) < world._human_r  # (B, S, S, H)
        visible = np.linalg.norm(hp - positions[:, None], axis=-1) <= c.sensor_range
        on &= visible[:, None, None, :]
        out[:, 1] = on.any(-1)
        vx = hv[..., 0] * cos[:, None] + hv[..., 1] * sin[:, None]
        vy = -hv[..., 0] * sin[:, None] + hv[..., 1] * cos[:, None]
        lim = world_kernels.OBS_MAX_SPEED
        out[:, 2] = np.clip(np.einsum("bijh,bh->bij", on, vx), -lim, lim)
        out[:, 3] = np.clip(np.einsum("bijh,bh->bij", on, vy), -lim, lim)
    out[:, 4] = np.linalg.norm(cells - world._goal, axis=-1) < world._robot_r
    return out


def connected(free: np.ndarray, xs: np.ndarray, ys: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For points (P, 2): whether each lies in the free component of the first point (scipy
    labelling; the reference of ``scenarios.sampling.path_exists``)."""
    labels, _ = ndimage.label(free)
    res = xs[1] - xs[0] if len(xs) > 1 else 1.0
    ix = np.clip(np.rint((points[:, 0] - xs[0]) / res).astype(int), 0, len(xs) - 1)
    iy = np.clip(np.rint((points[:, 1] - ys[0]) / res).astype(int), 0, len(ys) - 1)
    lab = labels[iy, ix]
    return (lab == lab[0]) & (lab > 0)


def goal_distance(
    free: np.ndarray, origin: np.ndarray, cell: tuple[float, float], goal: np.ndarray
) -> np.ndarray:
    """The free-path length field of ``crowdnav_env.geodesic`` by scipy's Dijkstra over an
    explicit graph: the same cells, 16-neighbour moves with both crossed cells free, and a
    virtual source joined to the free centres within two cells of the goal."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    ny, nx = free.shape
    rx, ry = cell
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []
    moves = [(di, dj) for di in range(-2, 3) for dj in range(-2, 3)]
    moves = [m for m in moves if m != (0, 0) and np.gcd(abs(m[0]), abs(m[1])) == 1]
    for i in range(ny):
        for j in range(nx):
            if not free[i, j]:
                continue
            for di, dj in moves:
                a, b = i + di, j + dj
                if not (0 <= a < ny and 0 <= b < nx and free[a, b]):
                    continue
                if abs(di) == 2:
                    crossed = [(i + di // 2, j), (i + di // 2, b)]
                elif abs(dj) == 2:
                    crossed = [(i, j + dj // 2), (a, j + dj // 2)]
                elif di and dj:
                    crossed = [(a, j), (i, b)]
                else:
                    crossed = []
                if all(free[c] for c in crossed):
                    rows.append(idx[i, j])
                    cols.append(idx[a, b])
                    w.append(np.hypot(di * ry, dj * rx))
    source = ny * nx
    ci = int(np.floor((goal[1] - origin[1]) / ry))
    cj = int(np.floor((goal[0] - origin[0]) / rx))
    for i in range(max(ci - 2, 0), min(ci + 3, ny)):
        for j in range(max(cj - 2, 0), min(cj + 3, nx)):
            if free[i, j]:
                centre = origin + np.array([(j + 0.5) * rx, (i + 0.5) * ry])
                rows.append(source)
                cols.append(idx[i, j])
                w.append(max(np.linalg.norm(centre - goal), 1e-12))  # 0 is "no edge"
    graph = coo_matrix((w, (rows, cols)), shape=(source + 1, source + 1)).tocsr()
    return dijkstra(graph, indices=source)[:-1].reshape(ny, nx)


# ------------------------------------------------------------------ scenario generation
def proposal_pairs(
    proposals: Any, r: np.random.Generator, i: int, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """``k`` (start, goal) proposals for person ``i``: the numpy expressions the generators
    drew them with, one draw call per array (what ``kernels.place_from_draws`` compiles)."""
    from crowdnav_env.scenarios import kernels

    prm = proposals.params
    if proposals.kind == kernels.CIRCLE:
        angle = r.random(k) * 2 * np.pi
        noise = (r.random((k, 2)) - 0.5) * prm[1]
        start = prm[0] * np.stack([np.cos(angle), np.sin(angle)], axis=1) + noise
        return start, -start
    if proposals.kind == kernels.SQUARE:
        w = prm[0]
        sign = np.where(r.random(k) > 0.5, -1.0, 1.0)
        u = r.random((k, 4))
        start = np.stack([u[:, 0] * w * 0.5 * sign, (u[:, 1] - 0.5) * w], 1)
        goal = np.stack([u[:, 2] * w * 0.5 * -sign, (u[:, 3] - 0.5) * w], 1)
        return start, goal
    if proposals.kind == kernels.BOX:
        p = r.uniform(np.array(prm[:2]), np.array(prm[2:]), (k, 2))
        return p, p
    half_l = prm[4]
    y = r.uniform(prm[0], prm[1], (k, 2))
    x = r.uniform(prm[2], prm[3], k)
    end = proposals.sides[i] * (half_l - r.uniform(0.4, 0.4 * half_l, k))
    return np.stack([x, y[:, 0]], 1), np.stack([end, y[:, 1]], 1)


def place_people_loop(
    rng: np.random.Generator,
    radii: np.ndarray,
    proposals: Any,
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    robot_radius: float,
    occupied: np.ndarray,
    occupied_radii: np.ndarray,
    separate_goals: bool = True,
) -> tuple[np.ndarray, np.ndarray] | int:
    """The rejection loop ``sampling.place_people`` stands for: person after person, rounds
    of BATCH :func:`proposal_pairs`, each checked with numpy; the placed (starts, goals), or
    the index of the person it gave up on (no static map)."""
    from crowdnav_env.scenarios.sampling import BATCH, MAX_TRIES, SPAWN_GAP

    n = len(radii)
    starts, goals = np.zeros((n, 2)), np.zeros((n, 2))
    for i, r in enumerate(radii):
        for _ in range(MAX_TRIES // BATCH):
            s, g = proposal_pairs(proposals, rng, i, BATCH)
            ok = np.linalg.norm(s - robot_start, axis=1) >= r + robot_radius + SPAWN_GAP
            ok &= np.linalg.norm(g - robot_goal, axis=1) >= r + robot_radius + SPAWN_GAP
            if len(occupied):
                d = np.linalg.norm(s[:, None] - occupied[None], axis=2)
                ok &= (d >= occupied_radii + r + SPAWN_GAP).all(1)
            if i:
                need = radii[:i] + r + SPAWN_GAP
                ok &= (np.linalg.norm(s[:, None] - starts[None, :i], axis=2) >= need).all(1)
                if separate_goals:
                    d = np.linalg.norm(g[:, None] - goals[None, :i], axis=2)
                    ok &= (d >= need).all(1)
            if ok.any():
                hit = int(np.argmax(ok))
                starts[i], goals[i] = s[hit], g[hit]
                break
        else:
            return i
    return starts, goals
