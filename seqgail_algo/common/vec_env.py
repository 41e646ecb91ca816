"""An SB3 ``VecEnv`` over the natively batched :class:`~crowdnav_env.vector.CrowdNavVectorEnv`.

PPO, MaskablePPO (``env_method("action_masks")``), GAIL and ``evaluate_policy`` take it in
place of a ``DummyVecEnv`` of single envs, and see the same episodes: SB3's same-step
autoreset (``info["terminal_observation"]``, ``info["TimeLimit.truncated"]``), per-env info
dicts with the single env's keys, ``seed()`` / ``set_options()`` as ``DummyVecEnv`` has them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from crowdnav_env.sim.world import REWARD_TERMS
from crowdnav_env.vector import CrowdNavVectorEnv, make_vec


class CrowdNavVecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``num_envs`` CrowdNav envs stepped in one batched call.

    :param env_id: a registered CrowdNav id.
    :param n_envs: number of envs.
    :param options: env options (as for ``gym.make``; ``max_episode_steps`` too).
    :param vector_env: an existing :class:`CrowdNavVectorEnv` instead of ``env_id``.
    """

    def __init__(
        self,
        env_id: str = "CrowdNav-v0",
        n_envs: int = 1,
        vector_env: CrowdNavVectorEnv | None = None,
        **options: Any,
    ) -> None:
        if vector_env is None:
            vector_env = make_vec(env_id, num_envs=n_envs, **options)
        elif options:
            raise ValueError("pass either env_id and options or vector_env, not both")
        self.vector_env = vector_env
        #: What :func:`crowdnav_env.detection.crowdnav_of` reads (spaces, config, mask slice).
        self.crowdnav_template = vector_env.crowdnav_template
        self._actions = np.zeros(vector_env.num_envs, dtype=np.int64)
        self._rows = np.arange(vector_env.num_envs)
        super().__init__(
            vector_env.num_envs,
            vector_env.single_observation_space,
            vector_env.single_action_space,
        )

    # ----------------------------------------------------------------------------- API
    def reset(self) -> VecEnvObs:
        v = self.vector_env
        scenario_seeds = [o.get("scenario_seed") for o in self._options]
        unknown = sorted({k for o in self._options for k in o} - {"scenario_seed"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: ['scenario_seed']")
        infos = v.reset_rows(self._rows, list(self._seeds), scenario_seeds)
        self.reset_infos = [_reset_info(infos, e) for e in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return v.observe_rows(self._rows)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = self.vector_env.check_actions(np.asarray(actions).reshape(self.num_envs))

    def step_wait(self) -> VecEnvStepReturn:
        v = self.vector_env
        res = v.step_rows(self._rows, self._actions)
        obs = v.observe_rows(self._rows)
        dones = res.terminated | res.truncated
        terms = res.reward_terms.tolist()
        infos: list[dict[str, Any]] = [
            {
                "is_success": bool(res.success[e]),
                "collision": res.collision[e],
                "min_human_distance": float(res.min_gap[e]),
                "reward_terms": dict(zip(REWARD_TERMS, terms[e], strict=True)),
                "TimeLimit.truncated": bool(res.truncated[e] and not res.terminated[e]),
            }
            for e in range(self.num_envs)
        ]
        done_rows = np.flatnonzero(dones)
        if len(done_rows):
            for e, m in res.episode_metrics.items():
                infos[e]["episode_metrics"] = m
            for e in done_rows.tolist():
                infos[e]["terminal_observation"] = _row(obs, e)
            reset = v.reset_rows(done_rows, [None] * len(done_rows), None)
            for e in done_rows.tolist():
                self.reset_infos[e] = _reset_info(reset, e)
            _set_rows(obs, done_rows, v.observe_rows(done_rows))
        return obs, res.reward.astype(np.float32), dones, infos  # float32 as DummyVecEnv

    def close(self) -> None:
        self.vector_env.close()

    def action_masks(self) -> np.ndarray:
        """(n_envs, n) bool allowed actions (what ``env_method("action_masks")`` stacks)."""
        return self.vector_env.action_masks()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes of the envs; ``action_masks`` and the single env's own attributes
        (``config``, ``observation_space``, ...) are the same for every env."""
        rows = self._get_indices(indices)
        if attr_name == "render_mode":
            return [None for _ in rows]
        if attr_name == "action_masks":
            masks = self.vector_env.action_masks
            return [lambda e=e: masks()[e] for e in rows]
        value = getattr(self.crowdnav_template, attr_name)
        return [value for _ in rows]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r} on the envs of a CrowdNavVecEnv (they share one "
            "batched state); make a new one with the options wanted"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """``action_masks`` per env (MaskablePPO's call); other methods are not per-env."""
        rows = self._get_indices(indices)
        if method_name == "action_masks":
            masks = self.vector_env.action_masks()
            return [masks[e] for e in rows]
        raise AttributeError(
            f"CrowdNavVecEnv envs have no per-env method {method_name!r} (only action_masks)"
        )

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def _reset_info(infos: dict[str, Any], env: int) -> dict[str, Any]:
    return {"scenario_seed": int(infos["scenario_seed"][env]), "scenario": infos["scenario"][env]}


def _row(obs: Any, env: int) -> Any:
    if isinstance(obs, dict):
        return {k: v[env].copy() for k, v in obs.items()}
    return obs[env].copy()


def _set_rows(obs: Any, rows: np.ndarray, values: Any) -> None:
    if isinstance(obs, dict):
        for k in obs:
            obs[k][rows] = values[k]
    else:
        obs[rows] = values
