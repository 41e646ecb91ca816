"""Time-aware RRT* over the cost field of :mod:`crowdnav_env.features`.

The tree lives in the plane; a node's arrival time is its path length / the robot's
preferred speed, and the people cost f2 and the collision checks use the people predicted at
constant velocity to that time (from a :class:`~crowdnav_env.features.CrowdSnapshot`: what a
robot sees now, never the crowd's future). Edges are checked continuously: the robot's disc
swept along the edge against every static segment, and its closest approach to every person
moving linearly over the edge's time span (within ``collision_horizon``). Each edge's cost is
the trapezoidal integral of c = w . f sub-sampled every ``resolution`` m.

Standard RRT* otherwise (Karaman & Frazzoli 2011): uniform samples with a goal bias, steer
by at most ``step`` m, near neighbours within gamma (log n / n)^(1/2) (capped), choose the
parent of least cost, rewire the near nodes through the new one. A rewired node's subtree
gets the cost change added without re-timing it (its people costs keep the old arrival
times: the usual approximation of time-aware RRT*). All samples are drawn up front from a
seeded numpy generator, so a plan is deterministic for a seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from crowdnav_env import libm
from crowdnav_env.features import (
    DEFAULT_WEIGHTS,
    CrowdSnapshot,
    FeatureParams,
    _obstacle_cost_grid,
    _people_cost,
    check_weights,
    path_feature_counts,
)
from crowdnav_env.geometry_kernels import point_clearance, swept_clear

_jit = numba.njit(cache=True, nogil=True)
#: Resolution of the clearance grid the obstacle cost f3 is interpolated from inside the
#: planner (the collision checks stay exact), m.
GRID_RESOLUTION = 0.05


@dataclass(frozen=True)
class RRTStarConfig:
    """Planner settings.

    :param n_samples: iterations (samples drawn) per plan.
    :param step: maximum edge length, m.
    :param goal_bias: probability of sampling the goal itself.
    :param goal_tolerance: a node this close to the goal reaches it, m.
    :param near_cap: upper bound of the near-neighbour radius, m.
    :param resolution: sub-sampling of the edge cost integral, m.
    :param collision_margin: extra gap kept from predicted people, m.
    :param collision_horizon: predicted people are collision-checked up to this time, s.
    """

    n_samples: int = 1200
    step: float = 0.5
    goal_bias: float = 0.05
    goal_tolerance: float = 0.2
    near_cap: float = 1.0
    resolution: float = 0.1
    collision_margin: float = 0.05
    collision_horizon: float = 4.0

    def __post_init__(self) -> None:
        if self.n_samples < 1:
            raise ValueError(f"n_samples must be >= 1, got {self.n_samples}")
        for name in ("step", "goal_tolerance", "near_cap", "resolution"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.goal_bias < 1:
            raise ValueError(f"goal_bias must be in [0, 1), got {self.goal_bias}")
        if self.collision_margin < 0 or self.collision_horizon < 0:
            raise ValueError("collision_margin and collision_horizon must be >= 0")


@dataclass
class Plan:
    """A planned path and how it was found.

    Only its first part is checked against people: ``path[:checked_until + 1]`` (until
    ``times[checked_until]`` s) keeps ``collision_margin`` from every person predicted at
    constant velocity (and is clear of the obstacles); the rest, planned beyond the
    planner's ``collision_horizon``, may pass through predicted people. Follow the checked part
    and replan (as :class:`~crowdnav_env.planning.RRTStarExpert` does).
    """

    path: np.ndarray  # (T, 2) from the start to the goal (or to the node nearest it)
    times: np.ndarray  # (T,) arrival times, s
    cost: float  # the planner's cost of the path
    reached_goal: bool
    n_nodes: int
    planning_time: float  # s (wall clock)
    #: Index of the last point of the checked part (0: none of it is checked).
    checked_until: int = 0

    @property
    def checked_time(self) -> float:
        """The arrival time at ``path[checked_until]``, s: the path is checked against
        predicted people up to then."""
        return float(self.times[self.checked_until])

    def true_cost(
        self,
        snapshot: CrowdSnapshot,
        weights: np.ndarray = DEFAULT_WEIGHTS,
        resolution: float = 0.02,
        params: FeatureParams | None = None,
    ) -> float:
        """The path's cost re-integrated finely (people predicted at the arrival times)."""
        counts = path_feature_counts(snapshot, self.path, self.times, resolution, params)
        return float(counts @ check_weights(weights))


@numba.njit(cache=True, nogil=True, inline="always")
def _edge(ax, ay, ta, bx, by, world, check):
    """(feasible, cost, arrival time at b) of the straight edge a -> b leaving at ``ta``.

    ``world`` is the tuple :func:`edge_world` builds (snapshot, map, weights, settings).
    """
    (
        speed,
        snap_pos,
        snap_vel,
        pcos,
        psin,
        hx,
        hy,
        radii,
        goal,
        seg_a,
        seg_b,
        grid,
        origin,
        grid_res,
        robot_r,
        weights,
        params,
        resolution,
        margin,
        horizon,
    ) = world
    length = math.hypot(bx - ax, by - ay)
    tb = ta + length / speed
    if check:
        if not swept_clear(ax, ay, bx, by, seg_a, seg_b, robot_r):
            return False, 0.0, tb
        if ta < horizon:
            for h in range(snap_pos.shape[0]):
                # Person h from its predicted position at ta to the one at tb (linear).
                r0x = snap_pos[h, 0] + ta * snap_vel[h, 0] - ax
                r0y = snap_pos[h, 1] + ta * snap_vel[h, 1] - ay
                r1x = snap_pos[h, 0] + tb * snap_vel[h, 0] - bx
                r1y = snap_pos[h, 1] + tb * snap_vel[h, 1] - by
                dvx, dvy = r1x - r0x, r1y - r0y
                vv = dvx * dvx + dvy * dvy
                u = -(r0x * dvx + r0y * dvy) / vv if vv > 0.0 else 0.0
                u = min(max(u, 0.0), 1.0)
                if math.hypot(r0x + u * dvx, r0y + u * dvy) < radii[h] + robot_r + margin:
                    return False, 0.0, tb
    pieces = max(math.ceil(length / resolution), 1)
    cost, prev = 0.0, 0.0
    for k in range(pieces + 1):
        f = k / pieces
        px, py, t = ax + f * (bx - ax), ay + f * (by - ay), ta + f * (tb - ta)
        for h in range(snap_pos.shape[0]):
            hx[h] = snap_pos[h, 0] + t * snap_vel[h, 0]
            hy[h] = snap_pos[h, 1] + t * snap_vel[h, 1]
        c = weights[0] * math.hypot(px - goal[0], py - goal[1]) / params[0]
        c += weights[1] * _people_cost(px, py, hx, hy, pcos, psin, params)
        c += weights[2] * _obstacle_cost_grid(px, py, grid, origin, grid_res, robot_r, params)
        if k > 0:
            cost += (prev + c) / 2.0 * length / pieces
        prev = c
    return True, cost, tb


@numba.njit(cache=True, nogil=True, inline="always")
def _edge_lower_bound(ax, ay, bx, by, goal, weights, params):
    """A lower bound of an edge's cost: the goal term at the edge's point nearest the goal,
    times its length (f2, f3 >= 0; the trapezoid of the convex goal distance is above it),
    shrunk by 1e-9 against rounding. Pruning with it changes no plan."""
    ex, ey = bx - ax, by - ay
    length_sq = ex * ex + ey * ey
    u = ((goal[0] - ax) * ex + (goal[1] - ay) * ey) / length_sq if length_sq > 0.0 else 0.0
    u = min(max(u, 0.0), 1.0)
    d = math.hypot(ax + u * ex - goal[0], ay + u * ey - goal[1])
    return weights[0] * d / params[0] * math.sqrt(length_sq) * (1.0 - 1e-9)


@_jit
def _grow(samples, start, goal, bounds, world, step, goal_tol, near_cap, gamma):
    n_max = samples.shape[0] + 1
    xy = np.empty((n_max, 2))
    parent = np.full(n_max, -1, dtype=np.int64)
    cost = np.zeros(n_max)
    arrival = np.zeros(n_max)
    weights, params = world[15], world[16]  # for the pruning bound
    xy[0, 0], xy[0, 1] = start[0], start[1]
    n = 1
    near = np.empty(n_max, dtype=np.int64)
    best_goal, best_goal_cost = -1, np.inf
    for it in range(samples.shape[0]):
        sx, sy = samples[it, 0], samples[it, 1]
        # Nearest node (brute force: n is at most a few thousand).
        j_best, d_best = 0, np.inf
        for j in range(n):
            d = (xy[j, 0] - sx) ** 2 + (xy[j, 1] - sy) ** 2
            if d < d_best:
                j_best, d_best = j, d
        d_best = math.sqrt(d_best)
        if d_best < 1e-9:
            continue
        f = min(1.0, step / d_best)
        qx = xy[j_best, 0] + f * (sx - xy[j_best, 0])
        qy = xy[j_best, 1] + f * (sy - xy[j_best, 1])
        if qx < bounds[0] or qx > bounds[2] or qy < bounds[1] or qy > bounds[3]:
            continue
        radius = min(near_cap, max(gamma * math.sqrt(math.log(n + 1) / (n + 1)), step))
        m = 0
        for j in range(n):
            if (xy[j, 0] - qx) ** 2 + (xy[j, 1] - qy) ** 2 <= radius * radius:
                near[m] = j
                m += 1
        # Choose the parent of least cost among the near nodes (the nearest one included).
        p_best, c_best, t_best = -1, np.inf, 0.0
        for k in range(m):
            j = near[k]
            # Exact pruning: an edge costs at least its goal term's minimum times its length.
            lb = _edge_lower_bound(xy[j, 0], xy[j, 1], qx, qy, goal, weights, params)
            if cost[j] + lb >= c_best:
                continue
            ok, c, t = _edge(xy[j, 0], xy[j, 1], arrival[j], qx, qy, world, True)
            if ok and cost[j] + c < c_best:
                p_best, c_best, t_best = j, cost[j] + c, t
        if p_best < 0:
            continue
        new = n
        xy[new, 0], xy[new, 1] = qx, qy
        parent[new], cost[new], arrival[new] = p_best, c_best, t_best
        n += 1
        # Rewire the near nodes through the new one.
        for k in range(m):
            j = near[k]
            if j == p_best:
                continue
            lb = _edge_lower_bound(qx, qy, xy[j, 0], xy[j, 1], goal, weights, params)
            if cost[new] + lb >= cost[j] - 1e-12:
                continue
            ok, c, t = _edge(qx, qy, arrival[new], xy[j, 0], xy[j, 1], world, True)
            if ok and cost[new] + c < cost[j] - 1e-12:
                delta = cost[new] + c - cost[j]
                parent[j], cost[j], arrival[j] = new, cost[new] + c, t
                # Propagate the cost change to j's subtree (linear scan over children).
                _shift_subtree(j, delta, parent, cost, n)
        if math.hypot(qx - goal[0], qy - goal[1]) <= goal_tol and c_best < best_goal_cost:
            best_goal, best_goal_cost = new, c_best
    # The best goal node may have been rewired since: pick the cheapest now.
    best_goal, best_goal_cost = -1, np.inf
    for j in range(n):
        if (
            math.hypot(xy[j, 0] - goal[0], xy[j, 1] - goal[1]) <= goal_tol
            and cost[j] < best_goal_cost
        ):
            best_goal, best_goal_cost = j, cost[j]
    return xy[:n], parent[:n], cost[:n], arrival[:n], best_goal


@_jit
def _shift_subtree(root, delta, parent, cost, n):
    stack = np.empty(n, dtype=np.int64)
    top = 1
    stack[0] = root
    while top > 0:
        top -= 1
        j = stack[top]
        for c in range(n):
            if parent[c] == j:
                cost[c] += delta
                stack[top] = c
                top += 1


def plan(
    snapshot: CrowdSnapshot,
    start: np.ndarray,
    config: RRTStarConfig | None = None,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    seed: int = 0,
    params: FeatureParams | None = None,
    resample: Callable[[np.random.Generator, np.ndarray], None] | None = None,
) -> Plan:
    """Plan from ``start`` to the snapshot's goal. Deterministic for ``seed``.

    If no node reaches the goal the path ends at the node nearest to it
    (``reached_goal=False``). People are checked only up to ``config.collision_horizon``: the
    result's ``checked_until`` marks the part of the path checked against them (see
    :class:`Plan`); beyond it the path may cross predicted people.

    :param resample: a hook that may overwrite samples in place, called with the planner's
        generator and its (n_samples, 2) samples (uniform in the arena, goal-biased) before
        the tree grows; e.g. the FCN-RRT* baseline draws some from a learned path map.
    """
    cfg = config or RRTStarConfig()
    w = check_weights(weights)
    prm = (params or FeatureParams()).as_array()
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = (float(v) for v in snapshot.bounds)
    samples = rng.uniform([x0, y0], [x1, y1], size=(cfg.n_samples, 2))
    samples[rng.random(cfg.n_samples) < cfg.goal_bias] = snapshot.goal
    if resample is not None:
        resample(rng, samples)
    area = (x1 - x0) * (y1 - y0)
    gamma = 2.0 * math.sqrt(1.5) * math.sqrt(area / math.pi)
    start = np.asarray(start, dtype=np.float64)
    world = edge_world(snapshot, cfg, w, prm)
    xy, parent, cost, _, best = _grow(
        samples,
        start,
        snapshot.goal,
        snapshot.bounds,
        world,
        cfg.step,
        cfg.goal_tolerance,
        cfg.near_cap,
        gamma,
    )
    reached = best >= 0
    if not reached:
        best = int(np.argmin(np.linalg.norm(xy - snapshot.goal, axis=1)))
    chain = [best]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    idx = np.array(chain[::-1])
    path = xy[idx].copy()
    # Arrival times along the final path (a rewired subtree keeps stale times in the tree).
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    times = arc / snapshot.robot_speed
    return Plan(
        path=path,
        times=times,
        cost=float(cost[best]),
        reached_goal=bool(reached),
        n_nodes=len(xy),
        planning_time=time.perf_counter() - t0,
        checked_until=_checked_prefix(path, times, world),
    )


@_jit
def _checked_prefix(path, times, world):
    """The last index k such that every edge of ``path[:k + 1]`` leaves before the collision
    horizon and passes the edge check at the final path's times (the tree checked its edges
    at arrival times that rewiring may have made stale)."""
    horizon = world[-1]
    k = 0
    for i in range(path.shape[0] - 1):
        if times[i] >= horizon:
            break
        ok, _, _ = _edge(
            path[i, 0], path[i, 1], times[i], path[i + 1, 0], path[i + 1, 1], world, True
        )
        if not ok:
            break
        k = i + 1
    return k


def edge_world(
    snapshot: CrowdSnapshot, config: RRTStarConfig, weights: np.ndarray, params: np.ndarray
) -> tuple:
    """The tuple :func:`_edge` reads: the snapshot, its clearance grid, the weights, the
    feature constants (``FeatureParams.as_array()``), the planner's settings and two scratch
    arrays for predicted people."""
    grid, origin = _clearance_grid(snapshot)
    n = len(snapshot.people_pos)
    heading = snapshot.people_heading
    return (
        snapshot.robot_speed,
        snapshot.people_pos,
        snapshot.people_vel,
        *libm.cos_sin(heading),
        np.empty(n),
        np.empty(n),
        snapshot.people_radius,
        snapshot.goal,
        snapshot.seg_a,
        snapshot.seg_b,
        grid,
        origin,
        GRID_RESOLUTION,
        snapshot.robot_radius,
        weights,
        params,
        config.resolution,
        config.collision_margin,
        config.collision_horizon,
    )


def _clearance_grid(snapshot: CrowdSnapshot) -> tuple[np.ndarray, np.ndarray]:
    if snapshot.static_map is not None:
        return snapshot.static_map.clearance_grid(GRID_RESOLUTION)
    x0, y0, x1, y1 = (float(v) for v in snapshot.bounds)
    xs = x0 + np.arange(int(np.ceil((x1 - x0) / GRID_RESOLUTION)) + 1) * GRID_RESOLUTION
    ys = y0 + np.arange(int(np.ceil((y1 - y0) / GRID_RESOLUTION)) + 1) * GRID_RESOLUTION
    pts = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    grid = point_clearance(pts, snapshot.seg_a, snapshot.seg_b).reshape(len(ys), len(xs))
    return grid, np.array([x0, y0])


def shortcut(
    snapshot: CrowdSnapshot,
    path: np.ndarray,
    config: RRTStarConfig | None = None,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    params: FeatureParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A path (T, 2) refined off its points by shortcuts: from each kept point, the farthest
    later point whose straight edge passes the planner's edge check (obstacles, and the
    people predicted from ``snapshot`` within ``collision_horizon``) and costs no more than
    the stretch of path it replaces is kept next. Returns (points (T', 2), arrival times
    (T',) at the robot's preferred speed), the first and last points unchanged; a path of
    one point comes back as it is.

    The seed of a continuous plan: a path found on the env's lattice (a sampled candidate)
    is as jagged as the lattice, the expert's is not.
    """
    pts = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    cfg = config or RRTStarConfig()
    world = edge_world(
        snapshot, cfg, check_weights(weights), (params or FeatureParams()).as_array()
    )
    keep, times = _shortcut(pts, world)
    return pts[keep].copy(), times


@_jit
def _shortcut(path, world):
    """(kept indices, their arrival times) of :func:`shortcut`."""
    n = path.shape[0]
    keep = np.zeros(n, dtype=np.int64)
    times = np.zeros(n)
    sub = np.zeros(n)
    m, i, ti = 1, 0, 0.0
    while i < n - 1:
        t = ti  # the cost of the path's own stretch from i to each later point
        for j in range(i + 1, n):
            _, c, t = _edge(path[j - 1, 0], path[j - 1, 1], t, path[j, 0], path[j, 1], world, False)
            sub[j] = (sub[j - 1] if j > i + 1 else 0.0) + c
        best = i + 1
        for j in range(n - 1, i + 1, -1):
            ok, c, _ = _edge(path[i, 0], path[i, 1], ti, path[j, 0], path[j, 1], world, True)
            if ok and c <= sub[j]:
                best = j
                break
        _, _, ti = _edge(path[i, 0], path[i, 1], ti, path[best, 0], path[best, 1], world, False)
        keep[m], times[m] = best, ti
        m += 1
        i = best
    return keep[:m], times[:m]
