"""The vector env against its floor: one fused compiled kernel doing the same work.

The floor is a reference written for this benchmark only (nothing in the library uses it):
one numba call steps ``N`` envs for many steps with no Python and no chipmunk in between.
Per env-step it does the work a CrowdNav step does:

- **the crowd's frame**: the library's social-force steering (``social_force_velocity``), then
  ``SUBSTEPS`` position steps, each followed by ``PUSH_ITERATIONS`` passes that push
  overlapping people apart (and, in the room, out of the furniture's edges) instead of
  chipmunk's contact solver; velocities, headings and waypoint switches as ``crowd_update``
  does them; the frame goes into the env's tape;
- **the robot's step**: the library's ``transition_row`` (continuous collision checks against
  the people and the walls, the reward);
- **the reset** of every env whose episode ended (success, collision or 100 steps): people
  redrawn by rejection (circle crossing: on the circle, starts and goals apart, as the
  family does; room: uniform in the room, clear of the furniture and of each other), robot
  at its start, frame 0 written. The room's furniture comes from a pool of 64 room
  scenarios made by the library (cycled), so the floor's room reset skips the room
  generator's layout draws and its path check: the room's floor is a bound from above;
- **the observation and the 33-action mask**: the library's ``observe_row`` (goal frame,
  the k nearest people, 16 rays, the candidates' reach);
- a random allowed action per env for the next step, drawn inside the kernel.

Against it (one process, CPU time, cells taken in turn ``--repeats`` times, medians):
``CrowdNavVectorEnv`` at ``N`` envs and one ``gym.make`` env, both with random allowed
actions drawn as ``vector_env_throughput.py`` draws them. Printed: env-steps/s of each, the
vector env's and the single env's rates as fractions of the floor, and N / one env. Then,
in a separate run with the vector env's compiled calls timed, where its time goes: the
share inside each compiled call and the rest ("glue": Python and numpy).

    python benchmarks/vector_env_floor.py [--envs 64] [--humans 5 20]
        [--scenarios circle_crossing room] [--seconds 1.0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from vector_env_throughput import valid_actions

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.geometry_kernels import EPS, jit, min_point_distance
from crowdnav_env.scenarios import HumanParams, make_scenario
from crowdnav_env.sim.crowd import SocialForceParams, kernel_constants
from crowdnav_env.sim.crowd_kernels import social_force_velocity
from crowdnav_env.sim.world import lattice_and_reach, ray_directions, reward_params
from crowdnav_env.sim.world_kernels import observe_row, transition_row
from crowdnav_env.vector import CrowdNavVectorEnv
from crowdnav_env.vector import kernels as vector_kernels

HORIZON = 100  # steps of an episode (the envs' default)
SUBSTEPS = 2  # position steps a frame (SocialForceParams.substeps)
PUSH_ITERATIONS = 3  # push-apart passes per position step
ROOM_POOL = 64  # room layouts the floor's room resets cycle through
WARM_UP_STEPS = HORIZON  # steps before timing: the episodes no longer start together
CIRCLE, ROOM = 0, 1


# ---------------------------------------------------------------------- the fused kernel
@jit
def _push_apart(pos, radii, edge_a, edge_b):
    """One pass: overlapping people moved apart by half the overlap each, then people
    overlapping an edge moved out of it."""
    n = pos.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            overlap = radii[i] + radii[j] - d
            if overlap > 0.0:
                nx, ny = (dx / d, dy / d) if d > EPS else (1.0, 0.0)
                pos[i, 0] -= 0.5 * overlap * nx
                pos[i, 1] -= 0.5 * overlap * ny
                pos[j, 0] += 0.5 * overlap * nx
                pos[j, 1] += 0.5 * overlap * ny
        for g in range(edge_a.shape[0]):
            ax, ay = edge_a[g, 0], edge_a[g, 1]
            sx, sy = edge_b[g, 0] - ax, edge_b[g, 1] - ay
            den = sx * sx + sy * sy
            u = ((pos[i, 0] - ax) * sx + (pos[i, 1] - ay) * sy) / den if den > EPS else 0.0
            u = min(max(u, 0.0), 1.0)
            dx, dy = pos[i, 0] - (ax + u * sx), pos[i, 1] - (ay + u * sy)
            d = math.sqrt(dx * dx + dy * dy)
            overlap = radii[i] - d
            if overlap > 0.0 and d > EPS:
                pos[i, 0] += overlap * dx / d
                pos[i, 1] += overlap * dy / d


@jit
def _crowd_frame(
    e,
    t,
    tape_pos,
    tape_vel,
    pos,
    vel,
    head,
    waypoints,
    wp,
    speeds,
    stopped,
    cap,
    radii,
    edge_a,
    edge_b,
    n_edges,
    params,
    records,
    rows,
    scratch,
):
    """Env ``e``'s crowd from frame ``t`` to ``t + 1`` (into its tape)."""
    tau, a_h, b_h, aniso, a_o, b_o, dt, tol = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
        params[7],
    )
    ea, eb = edge_a[e, : n_edges[e]], edge_b[e, : n_edges[e]]
    p, v = pos[e], vel[e]
    desired = social_force_velocity(
        p,
        v,
        waypoints[e],
        wp[e],
        speeds[e],
        stopped[e],
        cap[e],
        radii[e],
        scratch,
        0.3,
        False,
        ea,
        eb,
        tau,
        a_h,
        b_h,
        aniso,
        a_o,
        b_o,
        dt,
        records,
        rows,
    )
    old = p.copy()
    h = dt / SUBSTEPS
    for _ in range(SUBSTEPS):
        p += desired * h
        for _ in range(PUSH_ITERATIONS):
            _push_apart(p, radii[e], ea, eb)
    for i in range(p.shape[0]):
        vx, vy = (p[i, 0] - old[i, 0]) / dt, (p[i, 1] - old[i, 1]) / dt
        v[i, 0], v[i, 1] = vx, vy
        if vx * vx + vy * vy > 0.05 * 0.05:
            head[e, i] = math.atan2(vy, vx)
        w = wp[e, i]
        dx, dy = waypoints[e, i, w, 0] - p[i, 0], waypoints[e, i, w, 1] - p[i, 1]
        if dx * dx + dy * dy < tol * tol:
            wp[e, i] = (w + 1) % waypoints.shape[2]
    tape_pos[e, t + 1] = p
    tape_vel[e, t + 1] = v


@jit
def _clear(x, y, r, pts, pr, k, gap):
    """Whether a disc (x, y, r) keeps ``gap`` from the first ``k`` discs of (pts, pr)."""
    for j in range(k):
        dx, dy = x - pts[j, 0], y - pts[j, 1]
        if dx * dx + dy * dy < (r + pr[j] + gap) ** 2:
            return False
    return True


@jit
def _reset(
    e,
    kind,
    layout,
    pool_seg_a,
    pool_seg_b,
    pool_n_seg,
    pool_edge_a,
    pool_edge_b,
    pool_n_edge,
    pool_bounds,
    pool_start,
    pool_goal,
    seg_a,
    seg_b,
    n_seg,
    edge_a,
    edge_b,
    n_edges,
    robot,
    goal,
    robot_r,
    tape_pos,
    tape_vel,
    pos,
    vel,
    head,
    waypoints,
    wp,
    stopped,
    radii,
    starts,
    goals_h,
    rng,
):
    """A new episode in env ``e``: layout ``layout`` of the pool (the room) and people drawn."""
    h = pos.shape[1]
    if kind == ROOM:
        s, g = pool_n_seg[layout], pool_n_edge[layout]
        n_seg[e], n_edges[e] = s, g
        seg_a[e, :s], seg_b[e, :s] = pool_seg_a[layout, :s], pool_seg_b[layout, :s]
        edge_a[e, :g], edge_b[e, :g] = pool_edge_a[layout, :g], pool_edge_b[layout, :g]
        robot[e], goal[e] = pool_start[layout], pool_goal[layout]
    else:
        robot[e, 0], robot[e, 1], goal[e, 0], goal[e, 1] = 0.0, -4.0, 0.0, 4.0
    rr = robot_r[e]
    x0, y0, x1, y1 = (
        pool_bounds[layout, 0],
        pool_bounds[layout, 1],
        pool_bounds[layout, 2],
        pool_bounds[layout, 3],
    )
    robot_disc = np.empty((2, 2))
    robot_disc[0], robot_disc[1] = robot[e], goal[e]
    rdr = np.full(2, rr)
    for i in range(h):
        for _ in range(10000):  # rejection, as the families' generators
            if kind == CIRCLE:
                a = rng.random() * 2.0 * math.pi
                sx = 4.0 * math.cos(a) + (rng.random() - 0.5)
                sy = 4.0 * math.sin(a) + (rng.random() - 0.5)
                gx, gy = -sx, -sy
            else:
                sx = x0 + (x1 - x0) * rng.random()
                sy = y0 + (y1 - y0) * rng.random()
                gx = x0 + (x1 - x0) * rng.random()
                gy = y0 + (y1 - y0) * rng.random()
                ea, eb = edge_a[e, : n_edges[e]], edge_b[e, : n_edges[e]]
                if min_point_distance(sx, sy, ea, eb) < radii[e, i] + 0.1:
                    continue
            r = radii[e, i]
            if not _clear(sx, sy, r, starts, radii[e], i, 0.2):
                continue
            if not _clear(gx, gy, r, goals_h, radii[e], i, 0.2):
                continue
            if not (
                _clear(sx, sy, r, robot_disc, rdr, 1, 0.2)
                and _clear(gx, gy, r, robot_disc[1:], rdr, 1, 0.2)
            ):
                continue
            break
        starts[i, 0], starts[i, 1], goals_h[i, 0], goals_h[i, 1] = sx, sy, gx, gy
    for i in range(h):
        pos[e, i] = starts[i]
        vel[e, i] = 0.0
        head[e, i] = math.atan2(goals_h[i, 1] - starts[i, 1], goals_h[i, 0] - starts[i, 0])
        waypoints[e, i, 0], waypoints[e, i, 1] = goals_h[i], starts[i]
        wp[e, i] = 0
        stopped[e, i] = False
    tape_pos[e, 0] = pos[e]
    tape_vel[e, 0] = vel[e]


@jit
def fused_run(
    steps,
    kind,
    rng,
    robot,
    disp,
    t,
    goal,
    robot_r,
    tape_pos,
    tape_vel,
    pos,
    vel,
    head,
    waypoints,
    wp,
    speeds,
    stopped,
    cap,
    radii,
    seg_a,
    seg_b,
    n_seg,
    edge_a,
    edge_b,
    n_edges,
    pool_seg_a,
    pool_seg_b,
    pool_n_seg,
    pool_edge_a,
    pool_edge_b,
    pool_n_edge,
    pool_bounds,
    pool_start,
    pool_goal,
    params,
    lattice,
    reach,
    ray_local,
    ray_range,
    k_nearest,
    reward_prm,
    obs,
    masks,
    actions,
    layouts,
):
    """``steps`` steps of every env (the module doc); returns the episodes ended."""
    n, h = robot.shape[0], pos.shape[1]
    records = np.zeros((h + 1, 4))
    rows = np.arange(h)
    scratch = np.zeros(2)
    terms = np.zeros(4)
    best_d = np.empty(max(k_nearest, 1))
    best_i = np.empty(max(k_nearest, 1), dtype=np.int64)
    starts, goals_h = np.empty((h, 2)), np.empty((h, 2))
    n_act = lattice.shape[0]
    ended = 0
    for _ in range(steps):
        for e in range(n):
            if t[e] < 0:  # first episode, or the last one ended: reset
                layouts[e] = (layouts[e] + 1) % pool_n_seg.shape[0]
                _reset(
                    e,
                    kind,
                    layouts[e],
                    pool_seg_a,
                    pool_seg_b,
                    pool_n_seg,
                    pool_edge_a,
                    pool_edge_b,
                    pool_n_edge,
                    pool_bounds,
                    pool_start,
                    pool_goal,
                    seg_a,
                    seg_b,
                    n_seg,
                    edge_a,
                    edge_b,
                    n_edges,
                    robot,
                    goal,
                    robot_r,
                    tape_pos,
                    tape_vel,
                    pos,
                    vel,
                    head,
                    waypoints,
                    wp,
                    stopped,
                    radii,
                    starts,
                    goals_h,
                    rng,
                )
                t[e] = 0
                disp[e] = 0.0
            else:
                te = t[e]
                _crowd_frame(
                    e,
                    te,
                    tape_pos,
                    tape_vel,
                    pos,
                    vel,
                    head,
                    waypoints,
                    wp,
                    speeds,
                    stopped,
                    cap,
                    radii,
                    edge_a,
                    edge_b,
                    n_edges,
                    params,
                    records,
                    rows,
                    scratch,
                )
                s = n_seg[e]
                x0, y0 = robot[e, 0], robot[e, 1]
                x1, y1, code, _, success, _, _ = transition_row(
                    x0,
                    y0,
                    actions[e],
                    te,
                    goal[e],
                    lattice,
                    tape_pos[e],
                    radii[e],
                    robot_r[e],
                    seg_a[e, :s],
                    seg_b[e, :s],
                    reward_prm,
                    terms,
                )
                disp[e, 0], disp[e, 1] = x1 - x0, y1 - y0
                robot[e, 0], robot[e, 1] = x1, y1
                t[e] = te + 1
                if success or code != 0 or te + 1 >= HORIZON:
                    ended += 1
                    t[e] = -1  # resets at its next step, as next-step autoreset does
                    continue
            s = n_seg[e]
            observe_row(
                obs[e],
                masks[e],
                robot[e, 0],
                robot[e, 1],
                disp[e, 0],
                disp[e, 1],
                t[e],
                float(HORIZON),
                goal[e],
                tape_pos[e],
                tape_vel[e],
                radii[e],
                robot_r[e],
                np.inf,
                k_nearest,
                ray_local,
                ray_range,
                seg_a[e, :s],
                seg_b[e, :s],
                lattice,
                reach,
                best_d,
                best_i,
            )
            best, pick = -1.0, 0
            for a in range(n_act):  # a random allowed action
                u = rng.random() * masks[e, a]
                if u > best:
                    best, pick = u, a
            actions[e] = pick
    return ended


class Floor:
    """The fused kernel's state for ``n`` envs of ``family`` with ``humans`` people."""

    def __init__(self, family: str, humans: int, n: int) -> None:
        config = CrowdNavConfig(scenario=family, n_humans=humans)
        self.kind = ROOM if family == "room" else CIRCLE
        self.lattice, self.reach = lattice_and_reach(config)
        self.ray_local = ray_directions(config.n_rays)
        self.config = config
        pool = [
            make_scenario(family, 10_000 + k, HumanParams(n_humans=humans))
            for k in range(ROOM_POOL if self.kind == ROOM else 1)
        ]
        maps = [s.static_map for s in pool]
        s_max = max(len(m.seg_a) for m in maps)
        g_max = max(max(len(m.edge_a) for m in maps), 1)
        k = len(pool)
        self.pool_seg_a, self.pool_seg_b = np.zeros((k, s_max, 2)), np.zeros((k, s_max, 2))
        self.pool_edge_a, self.pool_edge_b = np.zeros((k, g_max, 2)), np.zeros((k, g_max, 2))
        self.pool_n_seg = np.array([len(m.seg_a) for m in maps], dtype=np.int64)
        self.pool_n_edge = np.array([len(m.edge_a) for m in maps], dtype=np.int64)
        for j, m in enumerate(maps):
            self.pool_seg_a[j, : len(m.seg_a)], self.pool_seg_b[j, : len(m.seg_b)] = (
                m.seg_a,
                m.seg_b,
            )
            self.pool_edge_a[j, : len(m.edge_a)] = m.edge_a
            self.pool_edge_b[j, : len(m.edge_b)] = m.edge_b
        # the people's box: the room's bounds, the crossing's arena
        self.pool_bounds = np.array([s.bounds for s in pool], dtype=np.float64)
        self.pool_start = np.array([s.robot_start for s in pool], dtype=np.float64)
        self.pool_goal = np.array([s.robot_goal for s in pool], dtype=np.float64)
        f, h = HORIZON + 1, humans
        speed = float(pool[0].human_speeds[0]) if h else 1.0
        z = np.zeros
        self.state = dict(
            robot=z((n, 2)),
            disp=z((n, 2)),
            t=np.full(n, -1, dtype=np.int64),
            goal=z((n, 2)),
            robot_r=np.full(n, pool[0].robot_radius),
            tape_pos=z((n, f, h, 2)),
            tape_vel=z((n, f, h, 2)),
            pos=z((n, h, 2)),
            vel=z((n, h, 2)),
            head=z((n, h)),
            waypoints=z((n, h, 2, 2)),
            wp=z((n, h), dtype=np.int64),
            speeds=np.full((n, h), speed),
            stopped=z((n, h), dtype=np.bool_),
            cap=np.full((n, h), SocialForceParams().max_speed_factor * speed),
            radii=np.full((n, h), pool[0].human_radii[0] if h else 0.3),
            seg_a=z((n, s_max, 2)),
            seg_b=z((n, s_max, 2)),
            n_seg=z(n, dtype=np.int64),
            edge_a=z((n, g_max, 2)),
            edge_b=z((n, g_max, 2)),
            n_edges=z(n, dtype=np.int64),
        )
        d = 4 + 6 * config.k_nearest + config.n_rays + len(self.lattice)
        self.obs = np.zeros((n, d), dtype=np.float32)
        self.masks = np.zeros((n, len(self.lattice)), dtype=np.bool_)
        self.actions = np.zeros(n, dtype=np.int64)
        self.layouts = np.arange(n, dtype=np.int64) % k
        self.params = kernel_constants(SocialForceParams(), config.dt)
        self.reward = reward_params(config)
        self.n = n
        self.rng = np.random.default_rng(0)

    def run(self, steps: int) -> int:
        """``steps`` steps of every env; returns the env-steps made."""
        s = self.state
        fused_run(
            steps,
            self.kind,
            self.rng,
            s["robot"],
            s["disp"],
            s["t"],
            s["goal"],
            s["robot_r"],
            s["tape_pos"],
            s["tape_vel"],
            s["pos"],
            s["vel"],
            s["head"],
            s["waypoints"],
            s["wp"],
            s["speeds"],
            s["stopped"],
            s["cap"],
            s["radii"],
            s["seg_a"],
            s["seg_b"],
            s["n_seg"],
            s["edge_a"],
            s["edge_b"],
            s["n_edges"],
            self.pool_seg_a,
            self.pool_seg_b,
            self.pool_n_seg,
            self.pool_edge_a,
            self.pool_edge_b,
            self.pool_n_edge,
            self.pool_bounds,
            self.pool_start,
            self.pool_goal,
            self.params,
            self.lattice,
            self.reach,
            self.ray_local,
            float(self.config.ray_range),
            self.config.k_nearest,
            self.reward,
            self.obs,
            self.masks,
            self.actions,
            self.layouts,
        )
        return steps * self.n


# ------------------------------------------------------------------------------ the cells
def _timed(step: Callable[[], int], seconds: float) -> float:
    """env-steps/s of ``step`` over ``seconds`` of CPU time."""
    n, start = 0, time.process_time()
    while (elapsed := time.process_time() - start) < seconds:
        n += step()
    return n / elapsed


def floor_cell(family: str, humans: int, n: int) -> Callable[[float], float]:
    floor = Floor(family, humans, n)
    floor.run(WARM_UP_STEPS)

    def cell(seconds: float) -> float:
        return _timed(lambda: floor.run(10), seconds)

    return cell


def vector_cell(family: str, humans: int, n: int) -> Callable[[float], float]:
    env = CrowdNavVectorEnv(n, max_episode_steps=HORIZON, scenario=family, n_humans=humans)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(valid_actions(env.action_masks(), rng))
        return n

    for _ in range(WARM_UP_STEPS):
        step()
    return lambda seconds: _timed(step, seconds)


#: The vector env's compiled calls, by what they do (the split after the table).
KERNELS = {
    "step_observe_all": "crowd + robot + observation",
    "load_open_many": "open-family resets",
    "load_room_many": "room resets",
    "begin_rows": "resets (robot)",
}


def kernel_split(family: str, humans: int, n: int, seconds: float) -> dict[str, float]:
    """Shares of the vector env's CPU time inside each of its compiled calls (KERNELS),
    and the rest ("glue": Python and numpy), over ``seconds``."""
    spent = dict.fromkeys([*KERNELS, "glue"], 0.0)
    originals = {name: getattr(vector_kernels, name) for name in KERNELS}

    def timed(name: str, f: Callable[..., object]) -> Callable[..., object]:
        def call(*args: object) -> object:
            start = time.process_time()
            result = f(*args)
            spent[name] += time.process_time() - start
            return result

        return call

    env = CrowdNavVectorEnv(n, max_episode_steps=HORIZON, scenario=family, n_humans=humans)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(WARM_UP_STEPS):
        env.step(valid_actions(env.action_masks(), rng))
    try:
        for name, f in originals.items():
            setattr(vector_kernels, name, timed(name, f))
        start = time.process_time()
        while (total := time.process_time() - start) < seconds:
            env.step(valid_actions(env.action_masks(), rng))
    finally:
        for name, f in originals.items():
            setattr(vector_kernels, name, f)
    spent["glue"] = total - sum(spent[k] for k in KERNELS)
    return {k: v / total for k, v in spent.items()}


def single_cell(family: str, humans: int) -> Callable[[float], float]:
    env = gym.make("CrowdNav-v0", scenario=family, n_humans=humans)
    env.reset(seed=0)
    base = env.unwrapped
    rng = np.random.default_rng(0)

    def step() -> int:
        a = int(valid_actions(base.action_masks()[None], rng)[0])  # type: ignore[attr-defined]
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
        return 1

    for _ in range(WARM_UP_STEPS):
        step()
    return lambda seconds: _timed(step, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 20])
    parser.add_argument("--scenarios", nargs="+", default=["circle_crossing", "room"])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {platform.processor() or platform.system()}, "
        f"python {platform.python_version()}; CPU time, median of {args.repeats} "
        f"alternated cells of {args.seconds} s; N = {args.envs}"
    )
    print(
        f"{'scenario':<16}{'people':>7}{'floor /s':>11}{'vector /s':>11}{'one env /s':>11}"
        f"{'vector/floor':>13}{'one/floor':>10}{'N/one':>7}{'floor us':>9}"
    )
    splits: dict[tuple[str, int], dict[str, float]] = {}
    for family in args.scenarios:
        for humans in args.humans:
            cells = {
                "floor": floor_cell(family, humans, args.envs),
                "vector": vector_cell(family, humans, args.envs),
                "one": single_cell(family, humans),
            }
            rates: dict[str, list[float]] = {k: [] for k in cells}
            for _ in range(args.repeats):
                for name, cell in cells.items():
                    rates[name].append(cell(args.seconds))
            m = {k: statistics.median(v) for k, v in rates.items()}
            print(
                f"{family:<16}{humans:>7}{m['floor']:>11,.0f}{m['vector']:>11,.0f}"
                f"{m['one']:>11,.0f}{m['vector'] / m['floor']:>13.3f}"
                f"{m['one'] / m['floor']:>10.3f}{m['vector'] / m['one']:>7.1f}"
                f"{1e6 / m['floor']:>9.2f}"
            )
            splits[(family, humans)] = kernel_split(family, humans, args.envs, args.seconds)
    print("\nwhere the vector env's time goes (share of its CPU time, a separate run):")
    print(
        f"{'scenario':<16}{'people':>7}"
        + "".join(f"{v:>30}" for v in KERNELS.values())
        + f"{'glue':>8}"
    )
    for (family, humans), split in splits.items():
        print(
            f"{family:<16}{humans:>7}"
            + "".join(f"{split[k]:>30.2f}" for k in KERNELS)
            + f"{split['glue']:>8.2f}"
        )


if __name__ == "__main__":
    main()
