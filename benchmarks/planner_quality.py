"""RRT* quality and speed: its path cost against the grid optimum, and its planning time.

Quality: on static snapshots (the people of a room scenario frozen at t = 0, so the cost
field does not change in time) the true cost of the planner's path (re-integrated every
0.02 m) after its default budget is compared with the optimum of the same cost field found
by Dijkstra (scipy.sparse.csgraph) on a 0.05 m, 16-connected grid with the same hard
constraints (robot disc clear of the static map and of every person by the collision
margin). Gap = C_rrt / C_grid - 1 over ``--scenarios`` room scenarios (test seeds).

Speed: planning time of one default plan (room, 5 people, moving) and how the time per
iteration grows with the number of samples and of people.

    python benchmarks/planner_quality.py [--scenarios 100]
"""

from __future__ import annotations

import argparse
import platform
import time
from functools import partial

import gymnasium as gym
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from timing import per_call

import crowdnav_env
from crowdnav_env import geometry
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot, FeatureParams, point_costs
from crowdnav_env.planning import RRTStarConfig, plan
from crowdnav_env.planning.rrtstar import _edge as _edge_kernel
from crowdnav_env.planning.rrtstar import edge_world

GRID = 0.05
OFFSETS = np.array(
    [(1, 0), (0, 1), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1)]
)  # half of the 16-neighbourhood; edges are added both ways


def frozen(snapshot: CrowdSnapshot) -> CrowdSnapshot:
    """The same snapshot with every person standing still."""
    return CrowdSnapshot(**{**snapshot.__dict__, "people_vel": np.zeros_like(snapshot.people_vel)})


def grid_optimum(snapshot: CrowdSnapshot, start: np.ndarray, cfg: RRTStarConfig) -> float:
    """Least cost from ``start`` to within ``goal_tolerance`` of the goal on the grid."""
    smap = snapshot.static_map
    if smap is None:
        raise ValueError("grid_optimum needs the snapshot's static map (CrowdSnapshot.from_env)")
    x0, y0, x1, y1 = snapshot.bounds
    xs, ys = np.arange(x0, x1 + 1e-9, GRID), np.arange(y0, y1 + 1e-9, GRID)
    nx, ny = len(xs), len(ys)
    pts = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    free = smap.clearance(pts) >= snapshot.robot_radius
    if len(snapshot.people_pos):
        d = np.linalg.norm(pts[:, None] - snapshot.people_pos[None], axis=-1)
        need = snapshot.people_radius + snapshot.robot_radius + cfg.collision_margin
        free &= (d >= need).all(axis=1)
    cost = point_costs(snapshot, pts)
    ij = np.stack(np.meshgrid(np.arange(nx), np.arange(ny)), -1).reshape(-1, 2)  # (i_x, i_y)
    rows, cols, weights = [], [], []
    for ox, oy in OFFSETS:
        tx, ty = ij[:, 0] + ox, ij[:, 1] + oy
        ok = (tx >= 0) & (tx < nx) & (ty >= 0) & (ty < ny)
        a = np.flatnonzero(ok)
        b = ty[ok] * nx + tx[ok]
        # Both end points free, and the midpoint (knight moves pass between nodes) too.
        mid = (pts[a] + pts[b]) / 2
        keep = free[a] & free[b]
        keep[keep] = smap.clearance(mid[keep]) >= snapshot.robot_radius
        a, b = a[keep], b[keep]
        length = GRID * np.hypot(ox, oy)
        # Trapezoid with the midpoint: (c_a + 2 c_mid + c_b) / 4 * length.
        c_mid = point_costs(snapshot, mid[keep])
        w = (cost[a] + 2 * c_mid + cost[b]) / 4 * length
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(len(pts), len(pts)),
    ).tocsr()
    s = int(np.argmin(np.linalg.norm(pts - start, axis=1)))
    dist = dijkstra(graph, indices=s)
    goal = np.linalg.norm(pts - snapshot.goal, axis=1) <= cfg.goal_tolerance
    # The short hop from the real start to its grid node.
    hop = np.linalg.norm(pts[s] - start) * point_costs(snapshot, start[None])[0]
    return float(dist[goal].min() + hop)


def numpy_edge_cost(
    snapshot: CrowdSnapshot, a: np.ndarray, b: np.ndarray, ta: float, resolution: float = 0.1
) -> float:
    """One edge's cost integral in numpy (the planner's inner step, for the speed ratio)."""
    length = float(np.linalg.norm(b - a))
    k = max(int(np.ceil(length / resolution)), 1)
    f = np.linspace(0.0, 1.0, k + 1)
    pts = a + f[:, None] * (b - a)
    t = ta + f * length / snapshot.robot_speed
    people = snapshot.people_pos[None] + t[:, None, None] * snapshot.people_vel[None]
    rel = pts[:, None, :] - people
    c, s_ = np.cos(snapshot.people_heading), np.sin(snapshot.people_heading)
    xl, yl = rel[..., 0] * c + rel[..., 1] * s_, -rel[..., 0] * s_ + rel[..., 1] * c
    sx = np.where(xl >= 0, 1.2, 0.8)
    g = np.exp(-(xl**2 / (2 * sx**2) + yl**2 / (2 * 0.8**2)))
    f2 = np.minimum(np.prod(g + 1, axis=1) - 1, 1.0)
    d = geometry.point_segment_distance(pts, snapshot.seg_a, snapshot.seg_b).min(axis=1)
    f3 = 2.0 / (10.0 * (np.maximum(d - snapshot.robot_radius, 0.0) + 0.2))
    f1 = np.linalg.norm(pts - snapshot.goal, axis=1) / 10.0
    cost = DEFAULT_WEIGHTS @ np.stack([f1, f2, f3])
    return float(((cost[1:] + cost[:-1]) / 2).sum() * length / k)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=100)
    parser.add_argument(
        "--goal-bias",
        type=float,
        default=None,
        help="override the planner's goal bias (default: its default, 0.05)",
    )
    parser.add_argument("--quality-only", action="store_true", help="skip the timing part")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, python {platform.python_version()}")
    cfg = RRTStarConfig() if args.goal_bias is None else RRTStarConfig(goal_bias=args.goal_bias)
    env = gym.make("CrowdNav-v0")  # room, 5 people
    base = unwrapped_crowdnav(env)
    test = crowdnav_env.SPLITS["test"].start
    gaps, t_grid = [], []
    for i in range(args.scenarios):
        env.reset(options={"scenario_seed": test + i})
        snap = frozen(CrowdSnapshot.from_env(env))
        start = base.robot_position
        p = plan(snap, start, cfg, DEFAULT_WEIGHTS, seed=i)
        t0 = time.perf_counter()
        best = grid_optimum(snap, start, cfg)
        t_grid.append(time.perf_counter() - t0)
        if not p.reached_goal or not np.isfinite(best):
            print(f"  scenario {test + i}: rrt reached goal {p.reached_goal}, grid {best:.3f}")
            continue
        gaps.append(p.true_cost(snap) / best - 1)
    g = np.array(gaps)
    print(
        f"quality over {len(g)} room scenarios (static people), default budget "
        f"{cfg.n_samples} samples: gap median {100 * np.median(g):.1f}%, "
        f"p90 {100 * np.percentile(g, 90):.1f}%, max {100 * g.max():.1f}% "
        f"(grid Dijkstra {np.median(t_grid):.2f} s each), goal bias {cfg.goal_bias}, "
        f"plans reaching the goal {len(g)}/{args.scenarios}"
    )
    if args.quality_only:
        return

    times = []
    for i in range(50):
        env.reset(options={"scenario_seed": test + i})
        snap = CrowdSnapshot.from_env(env)
        times.append(plan(snap, base.robot_position, cfg, seed=i).planning_time)
    print(
        f"planning time, room, 5 moving people, {cfg.n_samples} samples: median "
        f"{1e3 * np.median(times):.1f} ms, p90 {1e3 * np.percentile(times, 90):.1f} ms"
    )
    env.reset(options={"scenario_seed": test})
    snap = CrowdSnapshot.from_env(env)
    for n in (300, 600, 1200, 2400):
        t = np.median(
            [
                plan(snap, base.robot_position, RRTStarConfig(n_samples=n), seed=s).planning_time
                for s in range(5)
            ]
        )
        print(f"  {n:>5} samples: {1e3 * t:7.1f} ms, {1e6 * t / n:6.1f} us per iteration")
    # The planner's inner step, one 0.5 m edge's cost, compiled vs numpy.
    a, b = base.robot_position, base.robot_position + np.array([0.5, 0.0])
    edge = partial(_edge_cost_compiled, snap, a, b)
    t_kernel = per_call(edge)
    t_numpy = per_call(partial(numpy_edge_cost, snap, a, b, 0.0))
    # The compiled edge reads f3 from the 0.05 m clearance grid: equal to ~0.5%.
    np.testing.assert_allclose(edge(), numpy_edge_cost(snap, a, b, 0.0), rtol=5e-3)
    print(
        f"  one 0.5 m edge cost (room, 5 people): compiled {1e6 * t_kernel:.1f} us, numpy "
        f"{1e6 * t_numpy:.1f} us ({t_numpy / t_kernel:.0f}x)"
    )
    for people in (0, 5, 10, 20):
        e = gym.make("CrowdNav-v0", n_humans=people)
        e.reset(options={"scenario_seed": test})
        snap = CrowdSnapshot.from_env(e)
        start = unwrapped_crowdnav(e).robot_position
        t = np.median([plan(snap, start, cfg, seed=s).planning_time for s in range(5)])
        print(f"  {people:>5} people: {1e3 * t:7.1f} ms")


def _edge_cost_compiled(snapshot: CrowdSnapshot, a: np.ndarray, b: np.ndarray) -> float:
    world = edge_world(snapshot, RRTStarConfig(), DEFAULT_WEIGHTS, FeatureParams().as_array())
    _, cost, _ = _edge_kernel(a[0], a[1], 0.0, b[0], b[1], world, False)
    return cost


if __name__ == "__main__":
    main()
