"""Navigation metrics of a robot path (vectorised over the path's points)."""

from __future__ import annotations

import numpy as np


def path_length(path: np.ndarray) -> float:
    """Total length of a polyline (T, 2), m."""
    if len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def heading_change(path: np.ndarray, min_step: float = 1e-6) -> float:
    """Total absolute change of direction along a path (T, 2), rad.

    Zero-length steps (the robot staying) are skipped: they have no heading.
    """
    d = np.diff(path, axis=0)
    d = d[np.linalg.norm(d, axis=1) > min_step]
    if len(d) < 2:
        return 0.0
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.angle(np.exp(1j * np.diff(ang)))
    return float(np.abs(turn).sum())


def mean_jerk(path: np.ndarray, dt: float) -> float:
    """Mean magnitude of the third finite difference of positions / dt^3, m/s^3."""
    if len(path) < 4:
        return 0.0
    j = np.diff(path, n=3, axis=0) / dt**3
    return float(np.linalg.norm(j, axis=1).mean())
