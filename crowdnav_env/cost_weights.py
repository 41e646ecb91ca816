"""The cost weights w of the expert's three features (goal, people, obstacles).

The point cost is c(p) = w . f(p) (:mod:`crowdnav_env.features`); the metrics weigh feature
count errors with the same w (:mod:`crowdnav_env.metrics`). Both import them from here, so the
metrics, which the env imports, need nothing of the features module, which reads the env.
"""

from __future__ import annotations

import math

import numpy as np

#: The "pre-trained" weights: the authors' RRT*-IRL weights (goal 0.26, obstacle 0.29,
#: person front 0.28 / back 0.07 / right 0.10) folded into the three features.
DEFAULT_WEIGHTS = np.array([0.26, 0.45, 0.29])


def check_weights(weights: np.ndarray) -> np.ndarray:
    """Validate cost weights: three non-negative numbers summing to 1."""
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(
            f"weights must be 3 non-negative numbers (goal, people, obstacles), got {weights!r}"
        )
    if not math.isclose(float(w.sum()), 1.0, abs_tol=1e-6):
        raise ValueError(f"weights must sum to 1, got {w.tolist()} (sum {w.sum():.6g})")
    return w
