"""The RRT* expert as a policy: observe, predict, plan, follow, replan.

It never reads the crowd's future: each plan starts from a
:class:`~crowdnav_env.features.CrowdSnapshot` (people's positions and velocities now, within
the sensor range) and predicts them at constant velocity. It replans every ``replan_every``
steps, when it has no plan, and whenever its next move would come within ``safety_margin``
of a person predicted one step ahead. Its continuous path becomes the env's path-point
actions: the allowed candidate closest to the path point one step (robot_speed * dt) ahead
of the robot's projection on the path, so its demonstrations are exact
(observation, action) pairs of the env.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot, FeatureParams, check_weights
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, plan

#: The planner seed of the reference expert (the one whose demonstrations and test-set paths
#: the learners are compared with) and the one every other RRT*-based method plays with. A
#: method with an RRT* inside that drew from the reference's random stream would share its
#: samples, and so its paths, by construction: ``expert-other-seed`` (the noise floor) and
#: FCN-RRT* use :data:`OTHER_SEED`.
REFERENCE_SEED = 0
OTHER_SEED = 1


def point_along(path: np.ndarray, origin: np.ndarray, ahead: float) -> np.ndarray:
    """The point ``ahead`` metres further along ``path`` (T, 2) than the projection of
    ``origin`` on it (the path's end if that is closer)."""
    if len(path) == 1:
        return path[0].copy()
    a, b = path[:-1], path[1:]
    ab = b - a
    seg_len = np.linalg.norm(ab, axis=1)
    t = np.clip(np.einsum("sd,sd->s", origin - a, ab) / np.maximum(seg_len**2, 1e-12), 0, 1)
    closest = a + t[:, None] * ab
    k = int(np.argmin(np.linalg.norm(closest - origin, axis=1)))
    arc = np.concatenate([[0.0], np.cumsum(seg_len)])
    target = arc[k] + t[k] * seg_len[k] + ahead
    if target >= arc[-1]:
        return path[-1].copy()
    j = int(np.searchsorted(arc, target, side="right") - 1)
    f = (target - arc[j]) / max(seg_len[j], 1e-12)
    return path[j] + f * ab[j]


def path_action(u: Any, path: np.ndarray, pos: np.ndarray) -> int:
    """The allowed action of the unwrapped env ``u`` whose point is closest to the point of
    ``path`` one step (robot_speed * dt) ahead of ``pos``'s projection on it (the last
    action, stay, when every action is masked)."""
    target = point_along(path, pos, u.config.robot_speed * u.config.dt)
    cand = u.candidate_points()
    mask = u.action_masks()
    d = np.where(mask, np.linalg.norm(cand - target, axis=1), np.inf)
    return int(np.argmin(d)) if mask.any() else len(cand) - 1


class RRTStarExpert:
    """Replanning RRT* expert with SB3-style ``predict`` and the dataset ``Demonstrator``
    interface (``reset(env)``, ``act(env, obs)``, ``last_path``, ``last_planning_time``).

    :param env: the (wrapped) CrowdNav env it acts in (needed by :meth:`predict`).
    :param weights: cost weights (goal, people, obstacles); default the pre-trained ones.
    :param config: planner settings.
    :param replan_every: steps between scheduled replans.
    :param safety_margin: a next move closer than this (surface gap, m) to a person predicted
        one step ahead triggers a replan, then the safest allowed move.
    :param seed: base seed of the planner (combined with the scenario seed and the step).
    :param params: feature constants.
    """

    name = "rrtstar"

    def __init__(
        self,
        env: gym.Env | None = None,
        weights: np.ndarray = DEFAULT_WEIGHTS,
        config: RRTStarConfig | None = None,
        replan_every: int = 4,
        safety_margin: float = 0.05,
        seed: int = 0,
        params: FeatureParams | None = None,
    ) -> None:
        if replan_every < 1:
            raise ValueError(f"replan_every must be >= 1, got {replan_every}")
        if safety_margin < 0:
            raise ValueError(f"safety_margin must be >= 0, got {safety_margin}")
        self.env = env
        self.weights = check_weights(weights)
        self.config = config or RRTStarConfig()
        self.replan_every = int(replan_every)
        self.safety_margin = float(safety_margin)
        self.seed = int(seed)
        self.params = params or FeatureParams()
        self.metadata: dict[str, Any] = {
            "algorithm": "rrtstar",
            "weights": dict(
                zip(("goal", "people", "obstacles"), self.weights.tolist(), strict=True)
            ),
            "planner": asdict(self.config),
            "replan_every": self.replan_every,
            "safety_margin": self.safety_margin,
            "seed": self.seed,
            "feature_params": asdict(self.params),
        }
        self.plan: Plan | None = None
        self.last_path = np.zeros((0, 2))
        self.last_planning_time = 0.0
        self.n_plans = 0
        self._since = 0

    # --------------------------------------------------------------------- interface
    def reset(self, env: gym.Env | None = None) -> None:
        """Forget the plan (call after ``env.reset``)."""
        if env is not None:
            self.env = env
        self.plan = None
        self.last_path = np.zeros((0, 2))
        self.last_planning_time = 0.0
        self.n_plans = 0
        self._since = 0

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[int, None]:
        """SB3-style: the action for the env's current state (``observation`` is not needed:
        the expert reads what the robot observes from ``env.unwrapped``)."""
        if self.env is None:
            raise ValueError(
                "RRTStarExpert.predict needs the env: RRTStarExpert(env) or reset(env)"
            )
        if episode_start is not None and np.any(episode_start):
            self.reset()
        return self.act(self.env, observation), None

    def act(self, env: gym.Env, observation: Any = None) -> int:
        """Plan if needed and return the path-point action."""
        u = unwrapped_crowdnav(env)
        pos = u.robot_position
        snapshot = CrowdSnapshot.from_env(env)
        self.last_planning_time = 0.0
        if self.plan is None or self._since >= self.replan_every:
            self._replan(u, snapshot, pos)
        action, gap = self._choose(u, snapshot, pos)
        if gap < self.safety_margin and self._since > 0:
            self._replan(u, snapshot, pos)
            action, gap = self._choose(u, snapshot, pos)
        if gap < self.safety_margin:
            action = self._safest(u, snapshot, pos)
        self._since += 1
        return int(action)

    # ---------------------------------------------------------------------- internals
    def _resample(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> Any:
        """The planner's ``resample`` hook for a plan from ``pos`` (None: its own samples);
        subclasses change how the tree samples here (the FCN-RRT* baseline does)."""
        return None

    def _replan(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> None:
        seed = np.random.SeedSequence([self.seed, int(u.scenario.seed), int(u.step_count)])
        self.plan = plan(
            snapshot,
            pos,
            self.config,
            self.weights,
            seed=int(seed.generate_state(1)[0]),
            params=self.params,
            resample=self._resample(u, snapshot, pos),
        )
        self.last_planning_time += self.plan.planning_time
        self.last_path = self.plan.path
        self.n_plans += 1
        self._since = 0

    def _predicted_gaps(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> np.ndarray:
        """(n,) smallest gap of each candidate move to the people predicted over one step."""
        cand = u.candidate_points()
        if not len(snapshot.people_pos):
            return np.full(len(cand), np.inf)
        dt = u.config.dt
        p0 = snapshot.people_pos - pos  # relative at the start of the step (H, 2)
        p1 = snapshot.people_pos + dt * snapshot.people_vel  # (H, 2)
        rel0 = np.broadcast_to(p0, (len(cand), *p0.shape))
        rel1 = p1[None] - cand[:, None, :]
        dv = rel1 - rel0
        vv = np.einsum("nhd,nhd->nh", dv, dv)
        s = np.clip(-np.einsum("nhd,nhd->nh", rel0, dv) / np.maximum(vv, 1e-12), 0, 1)
        closest = np.linalg.norm(rel0 + s[..., None] * dv, axis=-1)
        gap = closest - snapshot.people_radius - snapshot.robot_radius
        return gap.min(axis=1)

    def _choose(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> tuple[int, float]:
        assert self.plan is not None
        a = path_action(u, self.plan.path, pos)
        return a, float(self._predicted_gaps(u, snapshot, pos)[a])

    def _safest(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> int:
        gaps = np.where(u.action_masks(), self._predicted_gaps(u, snapshot, pos), -np.inf)
        return int(np.argmax(gaps))
