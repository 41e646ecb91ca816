"""Cost features of the RRT* expert (METHOD.md), shared by the expert, evaluation and SeqGAIL.

For a point p (and a time t, at which people are placed):

- f1(p) = ||p - goal|| / ``goal_scale``: distance to the goal, scaled by 10 m (the room's
  side) so that all three features live on comparable [0, ~1] scales; the thesis uses the
  raw distance, which would let the goal term dwarf the others under the shipped weights.
- f2(p) = min(prod_h (g_h(p) + 1) - 1, 1): the thesis's combination of an asymmetric
  Gaussian around each person h, as in the original authors' navigation-features code: in
  the person's frame (x' along its heading, y' to its left)
  g = exp(-(x'^2 / (2 sx^2) + y'^2 / (2 sy^2))), sx = 1.2 m in front (x' >= 0) and 0.8 m
  behind, sy = 0.8 m; the product is clipped to 1 as in their first version.
- f3(p) = a1 / (gamma * (d + a2)), a1 = 2, a2 = 0.2, gamma = 10, with d the distance from
  the robot's edge to the nearest static segment (obstacle edge or arena side), floored at 0:
  1 at contact, 0.09 at 2 m.

The point cost is c(p) = w . f(p) (w >= 0, sum 1: :mod:`crowdnav_env.cost_weights`) and a
path's feature counts F(P) = sum_i (f(p_i) + f(p_{i+1})) / 2 * ||p_{i+1} - p_i||
(trapezoidal, each segment sub-sampled every ``resolution`` m), so that its cost is
C(P) = w . F(P).

People are placed either by constant-velocity prediction from a :class:`CrowdSnapshot`
(what a robot observes now: the planner's view) or at their actual positions from a crowd
tape (:func:`path_feature_counts_on_tape`: evaluation of executed paths).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numba
import numpy as np

from crowdnav_env import libm
from crowdnav_env.cost_weights import DEFAULT_WEIGHTS, check_weights
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.scenarios import Scenario
from crowdnav_env.sim.tape import TapeFrames
from crowdnav_env.static_map import StaticMap

FEATURE_NAMES = ("goal", "people", "obstacles")


@dataclass(frozen=True)
class FeatureParams:
    """Constants of the features (see the module docstring).

    :param goal_scale: distance that f1 divides by, m.
    :param front_sigma: sx in front of a person, m. :param back_sigma: sx behind, m.
    :param side_sigma: sy, m. :param people_clip: upper bound of f2.
    :param a1: :param a2: (m) :param gamma: f3's constants.
    """

    goal_scale: float = 10.0
    front_sigma: float = 1.2
    back_sigma: float = 0.8
    side_sigma: float = 0.8
    people_clip: float = 1.0
    a1: float = 2.0
    a2: float = 0.2
    gamma: float = 10.0

    def as_array(self) -> np.ndarray:
        return np.array(
            [
                self.goal_scale,
                self.front_sigma,
                self.back_sigma,
                self.side_sigma,
                self.people_clip,
                self.a1,
                self.a2,
                self.gamma,
            ]
        )


@dataclass(frozen=True, eq=False)
class CrowdSnapshot:
    """What the robot observes at one instant: the static map, its goal, and the visible
    people's positions, velocities and headings. Planning predicts people from it at
    constant velocity; it never reads the crowd's future.
    """

    goal: np.ndarray  # (2,)
    robot_radius: float
    robot_speed: float
    seg_a: np.ndarray  # (S, 2) static segments (obstacle edges and arena sides)
    seg_b: np.ndarray
    bounds: np.ndarray  # (4,)
    people_pos: np.ndarray  # (H, 2)
    people_vel: np.ndarray  # (H, 2)
    people_heading: np.ndarray  # (H,) rad
    people_radius: np.ndarray  # (H,)
    #: The scenario's static map, when known (planners cache clearance grids on it).
    static_map: StaticMap | None = None

    @classmethod
    def observe(
        cls,
        scenario: Scenario,
        tape: TapeFrames,
        step: int,
        robot_position: np.ndarray,
        sensor_range: float = math.inf,
    ) -> CrowdSnapshot:
        """The snapshot a robot at ``robot_position`` sees at frame ``step``: only the
        current frame of the tape (people within ``sensor_range``) is read."""
        pos, vel, head = tape.frames(np.array([step]))
        pos, vel, head = pos[0], vel[0], head[0]
        seen = np.linalg.norm(pos - robot_position, axis=1) <= sensor_range
        smap = scenario.static_map
        return cls(
            goal=np.asarray(scenario.robot_goal, dtype=np.float64),
            robot_radius=float(scenario.robot_radius),
            robot_speed=float(scenario.robot_speed),
            seg_a=smap.seg_a,
            seg_b=smap.seg_b,
            bounds=smap.bounds,
            people_pos=np.ascontiguousarray(pos[seen]),
            people_vel=np.ascontiguousarray(vel[seen]),
            people_heading=np.ascontiguousarray(head[seen]),
            people_radius=np.ascontiguousarray(np.asarray(scenario.human_radii)[seen]),
            static_map=smap,
        )

    @classmethod
    def from_env(cls, env: gym.Env) -> CrowdSnapshot:
        """The snapshot of a (wrapped) CrowdNav env's robot now."""
        u = unwrapped_crowdnav(env)
        return cls.observe(
            u.scenario, u.world.tape, u.step_count, u.robot_position, u.config.sensor_range
        )

    def predicted_people(self, t: float) -> np.ndarray:
        """People positions (H, 2) predicted at constant velocity ``t`` seconds ahead."""
        return self.people_pos + t * self.people_vel


# ---------------------------------------------------------------------------- kernels
_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")


@_inline
def _people_cost(px, py, hx, hy, hc, hs, params):
    # f2 at (px, py) with people at (hx, hy) (arrays) heading (hc, hs) = (cos, sin).
    front, back, side, clip = params[1], params[2], params[3], params[4]
    prod = 1.0
    for h in range(hx.shape[0]):
        dx, dy = px - hx[h], py - hy[h]
        xl = dx * hc[h] + dy * hs[h]
        yl = -dx * hs[h] + dy * hc[h]
        sx = front if xl >= 0.0 else back
        prod *= 1.0 + math.exp(-(xl * xl / (2.0 * sx * sx) + yl * yl / (2.0 * side * side)))
    return min(prod - 1.0, clip)


@_inline
def _obstacle_cost(px, py, seg_a, seg_b, robot_r, params):
    best = np.inf
    for s in range(seg_a.shape[0]):
        ax, ay = seg_a[s, 0], seg_a[s, 1]
        ex, ey = seg_b[s, 0] - ax, seg_b[s, 1] - ay
        den = ex * ex + ey * ey
        u = ((px - ax) * ex + (py - ay) * ey) / den if den > 0.0 else 0.0
        u = min(max(u, 0.0), 1.0)
        dx, dy = px - (ax + u * ex), py - (ay + u * ey)
        best = min(best, math.sqrt(dx * dx + dy * dy))
    d = max(best - robot_r, 0.0)
    return params[5] / (params[7] * (d + params[6]))


@_inline
def _obstacle_cost_grid(px, py, grid, origin, res, robot_r, params):
    # f3 from a clearance grid (bilinear interpolation; outside the grid: clamped).
    ny, nx = grid.shape
    fx = min(max((px - origin[0]) / res, 0.0), nx - 1.000001)
    fy = min(max((py - origin[1]) / res, 0.0), ny - 1.000001)
    j, i = int(fx), int(fy)
    ax, ay = fx - j, fy - i
    clear = (
        (1 - ax) * (1 - ay) * grid[i, j]
        + ax * (1 - ay) * grid[i, j + 1]
        + (1 - ax) * ay * grid[i + 1, j]
        + ax * ay * grid[i + 1, j + 1]
    )
    d = max(clear - robot_r, 0.0)
    return params[5] / (params[7] * (d + params[6]))


@_jit
def features_predicted(points, times, goal, ppos, pvel, pcos, psin, seg_a, seg_b, robot_r, params):
    """(N, 3) features at points (N, 2), people at constant velocity ``times`` (N,) ahead."""
    n, h = points.shape[0], ppos.shape[0]
    out = np.empty((n, 3))
    hx, hy = np.empty(h), np.empty(h)
    for i in range(n):
        px, py, t = points[i, 0], points[i, 1], times[i]
        for k in range(h):
            hx[k] = ppos[k, 0] + t * pvel[k, 0]
            hy[k] = ppos[k, 1] + t * pvel[k, 1]
        out[i, 0] = math.hypot(px - goal[0], py - goal[1]) / params[0]
        out[i, 1] = _people_cost(px, py, hx, hy, pcos, psin, params)
        out[i, 2] = _obstacle_cost(px, py, seg_a, seg_b, robot_r, params)
    return out


@_jit
def features_placed(points, hpos, hcos, hsin, goal, seg_a, seg_b, robot_r, params):
    """(N, 3) features at points (N, 2) with people placed at ``hpos`` (N, H, 2)."""
    n = points.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        px, py = points[i, 0], points[i, 1]
        out[i, 0] = math.hypot(px - goal[0], py - goal[1]) / params[0]
        out[i, 1] = _people_cost(px, py, hpos[i, :, 0], hpos[i, :, 1], hcos[i], hsin[i], params)
        out[i, 2] = _obstacle_cost(px, py, seg_a, seg_b, robot_r, params)
    return out


# ----------------------------------------------------------------------------- public
def point_features(
    snapshot: CrowdSnapshot,
    points: np.ndarray,
    times: np.ndarray | float = 0.0,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """Features (N, 3) of points (N, 2), people predicted ``times`` (N,) s ahead."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(times, dtype=np.float64), len(pts)))
    heading = snapshot.people_heading
    return features_predicted(
        pts,
        t,
        snapshot.goal,
        snapshot.people_pos,
        snapshot.people_vel,
        *libm.cos_sin(heading),
        snapshot.seg_a,
        snapshot.seg_b,
        snapshot.robot_radius,
        (params or FeatureParams()).as_array(),
    )


def point_costs(
    snapshot: CrowdSnapshot,
    points: np.ndarray,
    times: np.ndarray | float = 0.0,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """c(p) = w . f(p) for points (N, 2): (N,)."""
    return point_features(snapshot, points, times, params) @ check_weights(weights)


def subsample_path(
    path: np.ndarray, times: np.ndarray, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """Insert points so that no segment is longer than ``resolution``: (points, times)."""
    path = np.asarray(path, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    if len(path) < 2:
        return path.reshape(-1, 2), times.reshape(-1)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    pieces = np.maximum(np.ceil(seg / resolution).astype(np.int64), 1)
    idx = np.repeat(np.arange(len(seg)), pieces)
    start = np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = (np.arange(pieces.sum()) - start) / pieces[idx]
    pts = path[idx] + frac[:, None] * (path[idx + 1] - path[idx])
    tt = times[idx] + frac * (times[idx + 1] - times[idx])
    return np.concatenate([pts, path[-1:]]), np.concatenate([tt, times[-1:]])


def trapezoid_counts(points: np.ndarray, features: np.ndarray) -> np.ndarray:
    """sum_i (f_i + f_{i+1}) / 2 * ||p_{i+1} - p_i|| for points (T, 2), features (T, 3)."""
    if len(points) < 2:
        return np.zeros(features.shape[1])
    ds = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return ((features[1:] + features[:-1]) / 2 * ds[:, None]).sum(axis=0)


def path_feature_counts(
    snapshot: CrowdSnapshot,
    path: np.ndarray,
    times: np.ndarray | None = None,
    resolution: float = 0.1,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """Feature counts F(P) (3,) of a path (T, 2) with people predicted from ``snapshot``.

    :param times: arrival time (s after the snapshot) of each path point; default: arc
        length / the robot's preferred speed (the planner's assumption).
    """
    path = np.asarray(path, dtype=np.float64)
    if times is None:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        times = arc / snapshot.robot_speed
    pts, tt = subsample_path(path, times, resolution)
    return trapezoid_counts(pts, point_features(snapshot, pts, tt, params))


def path_feature_counts_on_tape(
    scenario: Scenario,
    tape: TapeFrames,
    path: np.ndarray,
    start_step: int = 0,
    resolution: float = 0.1,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """Feature counts F(P) (3,) of an executed path (T, 2), point k at frame
    ``start_step + k``, with people at their actual (tape) positions, linearly interpolated
    between frames."""
    path = np.asarray(path, dtype=np.float64)
    frames = start_step + np.arange(len(path), dtype=np.float64)
    pts, ff = subsample_path(path, frames, resolution)
    tape.ensure(int(np.ceil(ff.max(initial=0))))
    lo = np.floor(ff).astype(np.int64)
    hi = np.minimum(lo + 1, tape.length - 1)
    a = (ff - lo)[:, None, None]
    hpos = np.ascontiguousarray((1 - a) * tape.positions[lo] + a * tape.positions[hi])
    head = tape.headings[lo]
    smap = scenario.static_map
    feats = features_placed(
        pts,
        hpos,
        *libm.cos_sin(head),
        np.asarray(scenario.robot_goal, dtype=np.float64),
        smap.seg_a,
        smap.seg_b,
        float(scenario.robot_radius),
        (params or FeatureParams()).as_array(),
    )
    return trapezoid_counts(pts, feats)


@_jit
def _segment_counts(
    a, b, steps, tpos, thead, last, goal, seg_a, seg_b, robot_r, params, resolution
):
    """(R, 3) feature counts of segments a[r] -> b[r] walked from frame steps[r] to +1;
    ``last`` is the tape's last simulated frame."""
    r_count, h = a.shape[0], tpos.shape[1]
    out = np.zeros((r_count, 3))
    hx, hy = np.empty(h), np.empty(h)
    hc, hs = np.empty(h), np.empty(h)
    for r in range(r_count):
        dx, dy = b[r, 0] - a[r, 0], b[r, 1] - a[r, 1]
        length = math.hypot(dx, dy)
        if length == 0.0:
            continue
        pieces = max(math.ceil(length / resolution), 1)
        ds = length / pieces
        s = steps[r]
        prev = np.empty(3)
        for j in range(pieces + 1):
            f = j / pieces
            px, py = a[r, 0] + f * dx, a[r, 1] + f * dy
            lo, w = (s + 1, 0.0) if j == pieces else (s, f)
            hi = min(lo + 1, last)
            for k in range(h):
                hx[k] = (1 - w) * tpos[lo, k, 0] + w * tpos[hi, k, 0]
                hy[k] = (1 - w) * tpos[lo, k, 1] + w * tpos[hi, k, 1]
                hc[k] = math.cos(thead[lo, k])
                hs[k] = math.sin(thead[lo, k])
            f1 = math.hypot(px - goal[0], py - goal[1]) / params[0]
            f2 = _people_cost(px, py, hx, hy, hc, hs, params)
            f3 = _obstacle_cost(px, py, seg_a, seg_b, robot_r, params)
            if j > 0:
                out[r, 0] += (prev[0] + f1) / 2 * ds
                out[r, 1] += (prev[1] + f2) / 2 * ds
                out[r, 2] += (prev[2] + f3) / 2 * ds
            prev[0], prev[1], prev[2] = f1, f2, f3
    return out


def segment_feature_counts_on_tape(
    scenario: Scenario,
    tape: TapeFrames,
    starts: np.ndarray,
    ends: np.ndarray,
    steps: np.ndarray,
    resolution: float = 0.1,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """Feature counts (R, 3) of R one-step segments ``starts[r] -> ends[r]`` walked from
    frame ``steps[r]`` to ``steps[r] + 1``, people at their tape positions.

    Summed over a path's consecutive steps this equals :func:`path_feature_counts_on_tape`
    (same sub-sampling, same interpolation), so Monte-Carlo rollouts can accumulate a
    path's feature counts one batched step at a time.
    """
    a = np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(ends, dtype=np.float64).reshape(-1, 2)
    s = np.ascontiguousarray(steps, dtype=np.int64).reshape(-1)
    if not len(a) == len(b) == len(s):
        raise ValueError(f"starts, ends and steps differ in length: {len(a)}, {len(b)}, {len(s)}")
    if not len(s):
        return np.zeros((0, 3))
    if s.min() < 0:
        raise ValueError("steps must be >= 0")
    tape.ensure(int(s.max()) + 1)
    smap = scenario.static_map
    return _segment_counts(
        a,
        b,
        s,
        tape.positions,
        tape.headings,
        tape.length - 1,
        np.asarray(scenario.robot_goal, dtype=np.float64),
        smap.seg_a,
        smap.seg_b,
        float(scenario.robot_radius),
        (params or FeatureParams()).as_array(),
        float(resolution),
    )
