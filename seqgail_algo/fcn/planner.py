"""FCN-RRT* (the paper's planner): RRT* whose samples are drawn partly from an FCN's path map.

:mod:`crowdnav_env.planning.rrtstar` itself is not changed: the map enters through its
``resample`` hook.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot, FeatureParams
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, plan
from seqgail_algo.fcn.fcn import FCN


def fcn_biased_plan(
    snapshot: CrowdSnapshot,
    start: np.ndarray,
    probabilities: np.ndarray,
    frame: tuple[float, float],
    resolution: float,
    fcn_bias: float = 0.5,
    config: RRTStarConfig | None = None,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    seed: int = 0,
    params: FeatureParams | None = None,
) -> Plan:
    """RRT* (:func:`crowdnav_env.planning.rrtstar.plan` itself, through its ``resample`` hook) whose
    samples come with probability ``fcn_bias`` from the FCN's path map (a cell drawn in
    proportion to its probability, a uniform point in it), else as the planner's own
    (uniform in the arena, with its goal bias). The original planner is unchanged.

    :param snapshot: what the robot observes.
    :param start: the robot's position (world, m).
    :param probabilities: (S, S) predicted path map in the goal-aligned frame at ``start``.
    :param frame: (cos, sin) of the robot-to-goal direction.
    :param resolution: costmap cell size, m.
    :param fcn_bias: fraction of the samples drawn from the map, in [0, 1].
    :param config: planner settings (defaults when None).
    :param weights: cost weights (goal, people, obstacles).
    :param seed: sampling seed (deterministic plans).
    :param params: feature constants (defaults when None).
    """
    resample = fcn_resampler(probabilities, start, frame, resolution, fcn_bias, snapshot.bounds)
    return plan(snapshot, start, config, weights, seed, params, resample=resample)


def fcn_resampler(
    probabilities: np.ndarray,
    start: np.ndarray,
    frame: tuple[float, float],
    resolution: float,
    fcn_bias: float,
    bounds: np.ndarray,
) -> Any:
    """The ``resample`` hook of :func:`crowdnav_env.planning.rrtstar.plan` that replaces each
    sample with probability ``fcn_bias`` by a point drawn from the FCN's path map (a cell in
    proportion to its probability, a uniform point in it); arguments as
    :func:`fcn_biased_plan`'s, ``bounds`` the arena (x0, y0, x1, y1)."""
    if not 0 <= fcn_bias <= 1:
        raise ValueError(f"fcn_bias must be in [0, 1], got {fcn_bias}")
    x0, y0, x1, y1 = (float(v) for v in bounds)
    p = np.asarray(probabilities, dtype=np.float64).ravel()

    def from_fcn_map(rng: np.random.Generator, samples: np.ndarray) -> None:
        from_map = rng.random(len(samples)) < fcn_bias
        if from_map.any() and p.sum() > 0:
            s = math.isqrt(len(p))
            cells = rng.choice(len(p), size=int(from_map.sum()), p=p / p.sum())
            rc = np.stack([cells // s, cells % s], -1) + rng.random((len(cells), 2))
            local = (rc - s / 2) * resolution
            cos, sin = frame
            world = np.asarray(start) + np.stack(
                [cos * local[:, 0] - sin * local[:, 1], sin * local[:, 0] + cos * local[:, 1]],
                -1,
            )
            samples[from_map] = np.clip(world, [x0, y0], [x1, y1])

    return from_fcn_map


class FCNRRTStarExpert(RRTStarExpert):
    """The FCN-RRT* of Perez-Higueras et al.: the replanning RRT* expert (same plan
    following and safety rules) whose plans sample from an FCN's path map
    (:func:`fcn_biased_plan`); with ``fcn_bias=0`` it plans like the expert, sample for
    sample.

    :param model: a trained FCN.
    :param env: the CrowdNav env to act in.
    :param fcn_bias: fraction of the planner's samples drawn from the FCN map, in [0, 1].
    :param kwargs: :class:`~crowdnav_env.planning.RRTStarExpert` options (weights, config,
        replan_every, safety_margin, seed, params).
    """

    name = "fcn_rrtstar"

    def __init__(
        self, model: FCN, env: gym.Env | None = None, fcn_bias: float = 0.5, **kwargs: Any
    ) -> None:
        if not 0 <= fcn_bias <= 1:
            raise ValueError(f"fcn_bias must be in [0, 1], got {fcn_bias}")
        super().__init__(env, **kwargs)
        self.model, self.fcn_bias = model, float(fcn_bias)
        self.metadata.update(algorithm="fcn_rrtstar", fcn_bias=self.fcn_bias)

    def _resample(self, u: Any, snapshot: Any, pos: np.ndarray) -> Any:
        steps = np.array([u.step_count])
        cos, sin, dist = u.world.goal_frame(pos[None])
        obs = {
            "vector": dist.astype(np.float32)[:, None],
            "costmap": u.world.costmap(pos[None], steps),
        }
        prob = self.model.path_probabilities(obs)[0]
        frame = (float(cos[0]), float(sin[0]))
        res = self.model.costmap_resolution
        return fcn_resampler(prob, pos, frame, res, self.fcn_bias, snapshot.bounds)
