"""Compiled (numba) path-shape metrics of :mod:`crowdnav_env.metrics`: length, total heading
change and mean jerk of a path in one pass (an episode's end costs one call, not the dozen
numpy calls of the array form, about 40 us)."""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import inline, jit


@inline
def _third_difference(path, t, c):  # pragma: no cover - compiled
    """numpy's ``diff(n=3)`` of coordinate ``c`` at ``t``: differences of differences."""
    d0 = path[t + 1, c] - path[t, c]
    d1 = path[t + 2, c] - path[t + 1, c]
    d2 = path[t + 3, c] - path[t + 2, c]
    return (d2 - d1) - (d1 - d0)


@jit
def path_shape(path, dt, min_step):  # pragma: no cover - compiled
    """(length, heading change, mean jerk) of a path (T, 2) of points ``dt`` s apart.

    - length: the sum of the step lengths, m;
    - heading change: the sum of |turn| (wrapped to [0, pi]) between consecutive headings,
      rad, steps no longer than ``min_step`` having no heading (skipped);
    - mean jerk: the mean magnitude of the third finite difference / dt^3, m/s^3 (0 for
      fewer than 4 points).
    """
    n = path.shape[0]
    length, turning = 0.0, 0.0
    prev = math.nan
    for t in range(n - 1):
        dx, dy = path[t + 1, 0] - path[t, 0], path[t + 1, 1] - path[t, 1]
        length += math.sqrt(dx * dx + dy * dy)
        if math.hypot(dx, dy) > min_step:
            h = math.atan2(dy, dx)
            if not math.isnan(prev):
                d = h - prev
                turning += abs(math.atan2(math.sin(d), math.cos(d)))
            prev = h
    jerk = 0.0
    if n >= 4:
        scale = dt**3
        for t in range(n - 3):
            jx = _third_difference(path, t, 0) / scale
            jy = _third_difference(path, t, 1) / scale
            jerk += math.sqrt(jx * jx + jy * jy)
        jerk /= n - 3
    return length, turning, jerk


@jit
def path_shapes(envs, paths, steps, dt, min_step):  # pragma: no cover - compiled
    """:func:`path_shape` of ``paths[e, : steps[e] + 1]`` for each env ``e`` of ``envs``:
    (lengths, heading changes, mean jerks), one per env (a vector env's ended episodes)."""
    k = envs.shape[0]
    lengths, turning, jerks = np.empty(k), np.empty(k), np.empty(k)
    for j in range(k):
        e = envs[j]
        lengths[j], turning[j], jerks[j] = path_shape(paths[e, : steps[e] + 1], dt, min_step)
    return lengths, turning, jerks


def shape_of(path: np.ndarray, dt: float, min_step: float) -> tuple[float, float, float]:
    """:func:`path_shape` of any (T, 2) array-like."""
    p = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    length, turning, jerk = path_shape(p, float(dt), float(min_step))
    return float(length), float(turning), float(jerk)
