"""Compiled (numba) predicted gaps of the safety layer (:mod:`crowdnav_env.safety`).

One call scores every candidate move of a batch of observations (a ``step()``, or the
thousands of rows of SeqGAIL's shielded Monte-Carlo completions) without building the
(batch x moves x people x 2) temporaries of the numpy form (``tests/reference.py``).
"""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import jit


@jit
def predicted_gaps(people, lattice, dt, horizon):  # pragma: no cover - compiled
    """(B, n) smallest surface gap over [0, horizon] s between the robot moving along each
    lattice move at constant velocity and every present observed person moving at their
    observed velocity; +inf when nobody is present.

    ``people`` (B, K, 6): relative position (2), velocity (2), surface gap, presence flag,
    as in CrowdNav's observation; ``lattice`` (n, 2): move end points over ``dt``.
    """
    b, k = people.shape[0], people.shape[1]
    n = lattice.shape[0]
    out = np.full((b, n), np.inf)
    for r in range(b):
        for j in range(k):
            if people[r, j, 5] <= 0.5:
                continue
            px, py = people[r, j, 0], people[r, j, 1]
            radii = math.sqrt(px * px + py * py) - people[r, j, 4]
            vx, vy = people[r, j, 2], people[r, j, 3]
            for a in range(n):
                wx = vx - lattice[a, 0] / dt
                wy = vy - lattice[a, 1] / dt
                ww = wx * wx + wy * wy
                t = -(px * wx + py * wy) / max(ww, 1e-12)
                t = min(max(t, 0.0), horizon)
                cx, cy = px + wx * t, py + wy * t
                gap = math.sqrt(cx * cx + cy * cy) - radii
                if gap < out[r, a]:
                    out[r, a] = gap
    return out
