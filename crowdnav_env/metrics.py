"""Navigation and evaluation metrics of robot paths (vectorised over the paths' points).

- Path shape: :func:`path_length`, :func:`heading_change`, :func:`mean_jerk` (one compiled
  pass, :mod:`crowdnav_env.metrics_kernels`).
- Path similarity (thesis ch. 4): :func:`directed_distance` D(P1, P2) and
  :func:`distance_metric` mu = (D(P1, P2) + D(P2, P1)) / 2.
- Feature count errors |F(P_gen) - F(P_demo)|: :func:`feature_count_error`,
  :func:`f1_count_error` (the thesis's f1-only error), :func:`weighted_count_error`.
- Safety and efficiency of executed episodes: :func:`min_human_distance`,
  :func:`discomfort_frequency`, :func:`time_to_goal`; :func:`summarize` aggregates the env's
  ``info["episode_metrics"]`` dicts over episodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from crowdnav_env import libm
from crowdnav_env.cost_weights import DEFAULT_WEIGHTS, check_weights
from crowdnav_env.metrics_kernels import shape_of

#: Keys of the env's ``info["episode_metrics"]`` that :func:`summarize` reads.
EPISODE_METRIC_KEYS = (
    "success",
    "collision",
    "timeout",
    "time_to_goal",
    "path_length",
    "min_human_distance",
    "discomfort_frequency",
    "heading_change",
    "jerk",
    "steps",
)
COLLISION_KINDS = (None, "human", "obstacle")

# Bound on the (points x segments) temporaries of the polyline distance, elements.
_CHUNK_ELEMENTS = 1 << 20


# ---------------------------------------------------------------------- one episode
def episode_metrics(
    path: np.ndarray,
    dt: float,
    success: bool,
    collision: str | None,
    min_gap: float,
    discomfort_steps: int,
) -> dict[str, Any]:
    """The env's ``info["episode_metrics"]`` of an episode whose robot went along ``path``
    (t + 1, 2) in steps of ``dt`` s, with smallest gap ``min_gap`` (m) and
    ``discomfort_steps`` steps closer than the discomfort distance."""
    length, turning, jerk = shape_of(path, dt, MIN_HEADING_STEP)  # one compiled pass
    shape = (length, turning, jerk)
    return metrics_of_episode(
        len(path) - 1, dt, success, collision, min_gap, discomfort_steps, shape
    )


def metrics_of_episode(
    steps: int,
    dt: float,
    success: bool,
    collision: str | None,
    min_gap: float,
    discomfort_steps: int,
    shape: tuple[float, float, float],
) -> dict[str, Any]:
    """:func:`episode_metrics` of an episode of ``steps`` steps whose path's
    (length, heading change, jerk) is ``shape`` (``metrics_kernels.path_shape``'s)."""
    length, turning, jerk = shape
    return {
        "success": success,
        "collision": collision,
        "timeout": not success and collision is None,
        "time_to_goal": steps * dt if success else float("nan"),
        "path_length": length,
        "min_human_distance": min_gap,
        "discomfort_frequency": discomfort_steps / max(steps, 1),
        "heading_change": turning,
        "jerk": jerk,
        "steps": steps,
    }


# ------------------------------------------------------------------------------ shape
def path_length(path: np.ndarray) -> float:
    """Total length of a polyline (T, 2), m."""
    return shape_of(path, 1.0, MIN_HEADING_STEP)[0]


#: Moves shorter than this (m) have no heading: the robot stays.
MIN_HEADING_STEP = 1e-6


def headings(displacements: np.ndarray, min_step: float = MIN_HEADING_STEP) -> np.ndarray:
    """Heading (rad) of each displacement (..., 2); NaN for moves shorter than ``min_step``."""
    d = np.asarray(displacements, dtype=np.float64)
    h = libm.arctan2(d[..., 1], d[..., 0])
    return np.where(np.hypot(d[..., 0], d[..., 1]) > min_step, h, np.nan)


def turn_angles(prev_heading: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """|heading change| (rad) wrapped to [0, pi]; 0 where either heading is NaN."""
    turn = np.abs(np.angle(np.exp(1j * (heading - prev_heading))))  # in [0, pi] or NaN
    # np.nan_to_num costs more than the rest when there is nothing to replace
    return np.nan_to_num(turn, nan=0.0) if np.isnan(turn).any() else turn


def heading_change(path: np.ndarray, min_step: float = MIN_HEADING_STEP) -> float:
    """Total absolute change of direction along a path (T, 2), rad.

    Zero-length steps (the robot staying) are skipped: they have no heading.
    """
    return shape_of(path, 1.0, min_step)[1]


def within_one_heading(a: np.ndarray, b: np.ndarray, n_headings: int, n_actions: int) -> np.ndarray:
    """Whether lattice actions ``a`` and ``b`` point within one heading of each other
    (headings ``k`` and ``k +- 1`` modulo ``n_headings``, any step length); "stay" (the last
    action) matches only "stay"."""
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    stay = n_actions - 1
    d = np.abs(a % n_headings - b % n_headings)
    near = np.minimum(d, n_headings - d) <= 1
    return np.where((a == stay) | (b == stay), a == b, near)


def mean_jerk(path: np.ndarray, dt: float) -> float:
    """Mean magnitude of the third finite difference of positions / dt^3, m/s^3."""
    return shape_of(path, dt, MIN_HEADING_STEP)[2]


# ------------------------------------------------------------------------- similarity
def _path_array(path: np.ndarray, name: str) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must be an (N, 2) array of points, got shape {p.shape}")
    if len(p) == 0:
        raise ValueError(f"{name} is empty: a distance to or from an empty path is undefined")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} has non-finite coordinates")
    return p


def distances_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Euclidean distance (N,) of each point (N, 2) to the closest point of a polyline (M, 2).

    The polyline is its M - 1 segments, not only its vertices; a one-point polyline is a
    point and zero-length segments (repeated vertices) are points too. Either array empty
    raises ValueError. Vectorised over points x segments (in chunks of points).
    """
    pts = _path_array(points, "points")
    line = _path_array(polyline, "polyline")
    if len(line) == 1:
        return np.linalg.norm(pts - line[0], axis=1)
    a, e = line[:-1], np.diff(line, axis=0)  # segment starts and edges (S, 2)
    den = np.einsum("sk,sk->s", e, e)
    den = np.where(den > 0.0, den, 1.0)  # a zero-length segment has rel . e = 0: u = 0
    out = np.empty(len(pts))
    chunk = max(1, _CHUNK_ELEMENTS // len(a))
    for lo in range(0, len(pts), chunk):
        rel = pts[lo : lo + chunk, None, :] - a[None]  # (n, S, 2)
        u = np.clip(np.einsum("nsk,sk->ns", rel, e) / den, 0.0, 1.0)
        d = rel - u[..., None] * e
        out[lo : lo + chunk] = np.sqrt(np.einsum("nsk,nsk->ns", d, d).min(axis=1))
    return out


def directed_distance(p1: np.ndarray, p2: np.ndarray) -> float:
    """D(P1, P2): mean over the points of P1 (N, 2) of the distance to the polyline P2 (M, 2), m.

    Not symmetric (P1 may follow part of P2 closely while P2 goes far beyond P1). A
    one-point P2 is a point; an empty P1 or P2 raises ValueError (the mean is undefined).
    """
    return float(distances_to_polyline(p1, p2).mean())


def distance_metric(p1: np.ndarray, p2: np.ndarray) -> float:
    """The thesis's mu(P1, P2) = (D(P1, P2) + D(P2, P1)) / 2, m (symmetric, 0 for P1 = P2).

    Degenerate paths as in :func:`directed_distance`.
    """
    return 0.5 * (directed_distance(p1, p2) + directed_distance(p2, p1))


# ----------------------------------------------------------------------- feature counts
def _feature_counts(f_gen: np.ndarray, f_demo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(f_gen, dtype=np.float64)
    d = np.asarray(f_demo, dtype=np.float64)
    for name, f in (("f_gen", g), ("f_demo", d)):
        if f.ndim not in (1, 2) or f.shape[-1] != 3:
            raise ValueError(
                f"{name} must be feature counts of shape (3,) or (N, 3) (goal, people, "
                f"obstacles), got shape {f.shape}"
            )
        if not np.all(np.isfinite(f)):
            raise ValueError(f"{name} has non-finite feature counts")
    if g.shape != d.shape:
        raise ValueError(f"f_gen and f_demo must have the same shape, got {g.shape} and {d.shape}")
    return g, d


def feature_count_error(
    f_gen: np.ndarray, f_demo: np.ndarray, weights: np.ndarray | None = None
) -> np.ndarray | float:
    """Feature count error between generated and demonstrated paths' F (3,) or (N, 3).

    With ``weights`` None: the per-feature L1 error |F_gen - F_demo|, same shape as the
    inputs. With weights (3 non-negative numbers summing to 1): the cost difference
    |w . F_gen - w . F_demo|, a float for (3,) inputs and (N,) for (N, 3). N = 0 gives
    empty results.
    """
    g, d = _feature_counts(f_gen, f_demo)
    if weights is None:
        return np.abs(g - d)
    err = np.abs((g - d) @ check_weights(weights))
    return float(err) if err.ndim == 0 else err


def f1_count_error(f_gen: np.ndarray, f_demo: np.ndarray) -> np.ndarray | float:
    """|F1_gen - F1_demo| (the goal feature only, as the thesis evaluated): float or (N,)."""
    g, d = _feature_counts(f_gen, f_demo)
    err = np.abs(g[..., 0] - d[..., 0])
    return float(err) if err.ndim == 0 else err


def weighted_count_error(
    f_gen: np.ndarray, f_demo: np.ndarray, weights: np.ndarray = DEFAULT_WEIGHTS
) -> np.ndarray | float:
    """|w . F_gen - w . F_demo|: the difference of the paths' full costs, float or (N,)."""
    return feature_count_error(f_gen, f_demo, weights)


# ---------------------------------------------------------------------- safety, speed
def human_gaps(
    robot_path: np.ndarray,
    human_positions: np.ndarray,
    robot_radius: float,
    human_radii: np.ndarray | float,
    continuous: bool = False,
) -> np.ndarray:
    """Smallest surface gap to any person (centre distance - radii, m; < 0 when overlapping).

    Discrete (default): one gap per frame (T,) for robot positions (T, 2) and people
    positions (T, H, 2). ``continuous``: one gap per step (T - 1,), the closest approach
    while robot and people move linearly between frames (the env's rule). Without people
    every gap is inf; an empty path (or a one-point path, continuous) gives an empty array.
    """
    p = np.asarray(robot_path, dtype=np.float64)
    h = np.asarray(human_positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"robot_path must have shape (T, 2), got {p.shape}")
    if h.ndim != 3 or h.shape[2] != 2 or h.shape[0] != len(p):
        raise ValueError(
            f"human_positions must have shape (T, H, 2) with T = {len(p)} (the robot path's "
            f"length), got {h.shape}"
        )
    n_h = h.shape[1]
    radii = np.asarray(human_radii, dtype=np.float64)
    if radii.ndim > 1 or (radii.ndim == 1 and radii.shape != (n_h,)):
        raise ValueError(f"human_radii must be a scalar or of shape ({n_h},), got {radii.shape}")
    rel = h - p[:, None, :]  # (T, H, 2) people relative to the robot
    if continuous:
        r0, dv = rel[:-1], np.diff(rel, axis=0)
        vv = np.einsum("thk,thk->th", dv, dv)
        u = -np.einsum("thk,thk->th", r0, dv) / np.where(vv > 0.0, vv, 1.0)
        rel = r0 + np.clip(u, 0.0, 1.0)[..., None] * dv
    gaps = np.linalg.norm(rel, axis=2) - radii - float(robot_radius)
    return gaps.min(axis=1, initial=np.inf)


def min_human_distance(
    robot_path: np.ndarray,
    human_positions: np.ndarray,
    robot_radius: float,
    human_radii: np.ndarray | float,
    continuous: bool = False,
) -> float:
    """Smallest surface gap robot-person over the episode, m (negative: overlap).

    Discrete (default): over the frames only, so it is >= the env's continuous
    ``episode_metrics["min_human_distance"]``, which ``continuous=True`` reproduces. inf
    without people or without frames (steps, continuous). Shapes as in :func:`human_gaps`.
    """
    gaps = human_gaps(robot_path, human_positions, robot_radius, human_radii, continuous)
    return float(gaps.min(initial=np.inf))


def discomfort_frequency(
    robot_path: np.ndarray,
    human_positions: np.ndarray,
    robot_radius: float,
    human_radii: np.ndarray | float,
    threshold: float = 0.2,
    continuous: bool = False,
) -> float:
    """Fraction of frames (or of steps, ``continuous``: the env's rule) whose gap is below
    ``threshold`` m. 0.0 when there are no frames (steps) or no people."""
    gaps = human_gaps(robot_path, human_positions, robot_radius, human_radii, continuous)
    return float(np.mean(gaps < threshold)) if len(gaps) else 0.0


def time_to_goal(success: bool, steps: int, dt: float) -> float:
    """``steps * dt`` s for a successful episode, nan otherwise (0.0 for a success at step 0)."""
    if steps < 0 or not dt > 0:
        raise ValueError(f"need steps >= 0 and dt > 0, got steps={steps!r}, dt={dt!r}")
    return steps * dt if success else math.nan


# -------------------------------------------------------------------------- aggregates
def _mean(values: Sequence[float] | np.ndarray) -> float:
    v = np.asarray(values, dtype=np.float64)
    return float(v.mean()) if v.size else math.nan


def summarize(records: Sequence[Mapping[str, Any]]) -> dict[str, float | int]:
    """Aggregates of per-episode metric dicts (the env's ``info["episode_metrics"]``).

    Rates (success, collision, human / obstacle collision, timeout) are over all episodes;
    ``mean_time_to_goal`` is over successes (nan if none); ``mean_min_human_distance`` over
    the finite values (nan if none: no episode had people); the other means (path length,
    discomfort frequency, heading change, jerk, steps) over all episodes. An empty list, a
    missing key or an unknown collision kind raises ValueError.
    """
    if len(records) == 0:
        raise ValueError("summarize needs at least one episode")
    for i, r in enumerate(records):
        if not isinstance(r, Mapping):
            raise ValueError(
                f"episode {i} is a {type(r).__name__}, not a metrics dict (pass record.metrics)"
            )
        missing = [k for k in EPISODE_METRIC_KEYS if k not in r]
        if missing:
            raise ValueError(f"episode {i} lacks metric(s) {missing}")
        if r["collision"] not in COLLISION_KINDS:
            raise ValueError(
                f"episode {i}: collision must be one of {COLLISION_KINDS}, got {r['collision']!r}"
            )

    def col(key: str) -> np.ndarray:
        return np.array([r[key] for r in records], dtype=np.float64)

    success = col("success").astype(bool)
    collision = [r["collision"] for r in records]
    min_gap = col("min_human_distance")
    return {
        "success_rate": float(success.mean()),
        "collision_rate": _mean([c is not None for c in collision]),
        "human_collision_rate": _mean([c == "human" for c in collision]),
        "obstacle_collision_rate": _mean([c == "obstacle" for c in collision]),
        "timeout_rate": float(col("timeout").mean()),
        "mean_time_to_goal": _mean(col("time_to_goal")[success]),
        "mean_path_length": float(col("path_length").mean()),
        "mean_min_human_distance": _mean(min_gap[np.isfinite(min_gap)]),
        "mean_discomfort_frequency": float(col("discomfort_frequency").mean()),
        "mean_heading_change": float(col("heading_change").mean()),
        "mean_jerk": float(col("jerk").mean()),
        "mean_steps": float(col("steps").mean()),
        "n_episodes": len(records),
    }
