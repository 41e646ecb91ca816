"""SeqGAIL's reward of a completed path (METHOD.md eq. 3.5-3.7) and its refinement checks.

R = lambda * (D - b) + (1 - lambda) * Q + c_path * T, or ``invalid_penalty`` for a path that
breaks a requirement (collision, too-sharp steering, ending far from the goal). Q is the
feature-count objective: Q = exp(-sum_j w_j |F_j(P) - F_j(P_demo)| / q_scale), 1 for
identical feature counts (``q_mode="cost"``: only a weighted cost above the demonstration's
counts, sum_j w_j (F_j(P) - F_j(P_demo)) when positive). T, the optional path term
(c_path = 0 in the thesis), is the closeness of the path's points to the demonstrated path
of the same scenario: T = exp(-D(P, P_demo) / path_scale), D the mean distance of P's points
to the polyline P_demo (:func:`crowdnav_env.metrics.directed_distance`, one half of the
distance metric).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crowdnav_env.features import DEFAULT_WEIGHTS
from crowdnav_env.metrics import headings, turn_angles

#: How Q compares a path's feature counts with the demonstration's (``RewardConfig.q_mode``).
Q_MODES = ("match", "cost")


@dataclass(frozen=True)
class RewardConfig:
    """How completed paths are scored (see the module docstring).

    :param lambda_: weight of the discriminator term (1 - lambda_ weighs Q).
    :param baseline: the constant baseline b subtracted from D.
    :param invalid_penalty: the reward of a path that fails refinement.
    :param refinement: apply the refinement checks at all.
    :param q_scale: feature-count error (weighted, m) at which Q = 1/e.
    :param max_turn: steering angle between consecutive moves above which a path is "too
        sharp", radians (pi disables the check).
    :param goal_tolerance: a path that ends (times out) farther than this from the goal, m,
        is invalid.
    :param weights: feature weights of the error (the expert's).
    :param path_coef: weight c_path of the path term T (0: no path term, the thesis).
    :param path_scale: mean distance to the demonstrated path, m, at which T = 1/e.
    :param q_mode: ``"match"``: Q rewards feature counts equal to the demonstration's (the
        thesis); ``"cost"``: Q penalises only a weighted cost above the demonstration's (a path
        cheaper for the expert's cost scores 1). Measured in ``benchmarks/seqgail_signal.py``.
    """

    lambda_: float = 0.5
    baseline: float = 0.5
    invalid_penalty: float = -0.5
    refinement: bool = True
    q_scale: float = 1.0
    max_turn: float = math.radians(150.0)
    goal_tolerance: float = 1.0
    weights: tuple[float, float, float] = tuple(DEFAULT_WEIGHTS.tolist())
    path_coef: float = 0.0
    path_scale: float = 0.5
    q_mode: str = "match"

    def __post_init__(self) -> None:
        if self.q_mode not in Q_MODES:
            raise ValueError(f"q_mode must be one of {Q_MODES}, got {self.q_mode!r}")

    def q_value(self, counts: np.ndarray, demo_counts: np.ndarray) -> np.ndarray:
        """Q (B,) of feature counts (B, 3) against the demonstrations' (B, 3)."""
        diff = np.asarray(counts) - np.asarray(demo_counts)
        if self.q_mode == "cost":
            err = np.maximum(diff @ np.asarray(self.weights), 0.0)
        else:
            err = np.abs(diff) @ np.asarray(self.weights)
        return np.exp(-err / self.q_scale)

    def path_value(self, mean_distance: np.ndarray | float) -> np.ndarray:
        """T (B,) of paths whose points lie ``mean_distance`` (B,) m from the demonstrated
        paths on average."""
        return np.exp(-np.asarray(mean_distance, dtype=np.float64) / self.path_scale)

    def reward(
        self,
        d_prob: np.ndarray,
        q: np.ndarray,
        invalid: np.ndarray,
        path_value: np.ndarray | None = None,
    ) -> np.ndarray:
        """R (B,) from D's probabilities, Q values (NaN allowed when lambda_ = 1), the
        refinement flags and the path term T (:meth:`path_value`; needed when
        ``path_coef`` is not 0, ignored otherwise)."""
        q = np.nan_to_num(np.asarray(q, dtype=np.float64)) if self.lambda_ == 1 else q
        r = self.lambda_ * (np.asarray(d_prob) - self.baseline) + (1 - self.lambda_) * q
        if self.path_coef:
            if path_value is None:
                raise ValueError("path_coef is not 0: the reward needs the path term T")
            r = r + self.path_coef * np.asarray(path_value, dtype=np.float64)
        if self.refinement:
            r = np.where(invalid, self.invalid_penalty, r)
        return r

    @property
    def bounds(self) -> tuple[float, float]:
        """The range every reward lies in."""
        lo = -self.lambda_ * self.baseline
        hi = self.lambda_ * (1 - self.baseline) + (1 - self.lambda_) + self.path_coef
        if self.refinement:
            lo, hi = min(lo, self.invalid_penalty), max(hi, self.invalid_penalty)
        return lo, hi


def path_invalid(
    path: np.ndarray,
    collided: bool,
    success: bool,
    goal_distance: float,
    config: RewardConfig,
) -> bool:
    """The refinement check of one completed path (T + 1, 2) (its start included)."""
    if collided or (not success and goal_distance > config.goal_tolerance):
        return True
    h = headings(np.diff(np.asarray(path, dtype=np.float64), axis=0))
    h = h[~np.isnan(h)]
    return bool(len(h) > 1 and turn_angles(h[:-1], h[1:]).max() > config.max_turn)
