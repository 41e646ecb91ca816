"""An SB3 ``VecEnv`` over the natively batched :class:`~crowdnav_env.vector.CrowdNavVectorEnv`.

PPO, MaskablePPO (``env_method("action_masks")``), GAIL and ``evaluate_policy`` take it in
place of a ``DummyVecEnv`` of single envs, and see the same episodes: SB3's same-step
autoreset (``info["terminal_observation"]``, ``info["TimeLimit.truncated"]``), per-env info
dicts with the single env's keys, ``seed()`` / ``set_options()`` as ``DummyVecEnv`` has them.
"""

from __future__ import annotations

import functools
import warnings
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
        #: What set_attr set, per env (a DummyVecEnv sets it on the env's outermost wrapper).
        self._set_attrs: list[dict[str, Any]] = [{} for _ in range(vector_env.num_envs)]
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
        """Attributes of the envs, as a ``DummyVecEnv`` of single envs returns them: a value
        :meth:`set_attr` set on an env; per-env state (``robot_position``, ``scenario``,
        ``step_count``, ...: :data:`CrowdNavVectorEnv.ENV_ATTRS`) from the env's row; the
        single env's own attributes (``config``, ``observation_space``, ...), the same for
        every env, from one of them."""
        rows = self._get_indices(indices)
        return [self._attr(e, attr_name) for e in rows]

    def _attr(self, env: int, attr_name: str) -> Any:
        if attr_name in self._set_attrs[env]:
            return self._set_attrs[env][attr_name]
        if attr_name == "render_mode":
            return None
        if attr_name in CrowdNavVectorEnv.ENV_ATTRS:
            return self.vector_env.env_attr(env, attr_name)
        if attr_name in _ENV_METHODS:
            return functools.partial(self._call, env, attr_name)
        return getattr(self.crowdnav_template, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the envs as a ``DummyVecEnv`` does (on each env's outermost
        wrapper): :meth:`get_attr` and :meth:`env_method` return it, the env's own steps do
        not see it."""
        for e in self._get_indices(indices):
            self._set_attrs[e][attr_name] = value

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the envs, as on a ``DummyVecEnv``: per env ``action_masks``
        (MaskablePPO's call), ``candidate_points`` and ``render``; a callable :meth:`set_attr`
        set; any other method of the single env from one of them (the same for every env).
        The envs share one batched state, so the methods that change one (``reset``, ``step``,
        ``set_horizon``, ``close``) raise ``AttributeError``."""
        rows = self._get_indices(indices)
        if method_name == "action_masks" and not any(
            method_name in self._set_attrs[e] for e in rows
        ):
            masks = self.vector_env.action_masks()
            return [masks[e] for e in rows]
        out = []
        for e in rows:
            if method_name in self._set_attrs[e]:
                out.append(self._set_attrs[e][method_name](*method_args, **method_kwargs))
            else:
                out.append(self._call(e, method_name, *method_args, **method_kwargs))
        return out

    def _call(self, env: int, method_name: str, *args: Any, **kwargs: Any) -> Any:
        if method_name == "action_masks":
            return self.vector_env.action_masks()[env]
        if method_name == "candidate_points":
            return self.vector_env.candidate_points(env, *args, **kwargs)
        if method_name == "render":
            return self.crowdnav_template.render(*args, **kwargs)  # render_mode None: None
        if method_name in _STATE_METHODS:
            raise AttributeError(
                f"cannot call {method_name!r} on one env of a CrowdNavVecEnv (they share one "
                "batched state): reset() / step() the VecEnv, or make a new one with the "
                "options wanted"
            )
        method = getattr(self.crowdnav_template, method_name)
        if not callable(method):
            raise TypeError(f"{method_name!r} of the envs is not a method")
        return method(*args, **kwargs)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        warnings.warn(  # as DummyVecEnv's: the envs have no render mode
            "The render mode is None, but this method assumes it is `rgb_array` to obtain images.",
            stacklevel=2,
        )
        return [None for _ in range(self.num_envs)]


#: Single-env methods answered per env (their values depend on the env's state).
_ENV_METHODS = ("action_masks", "candidate_points", "render")
#: Single-env methods that change an env's state: refused (the state is batched).
_STATE_METHODS = ("reset", "step", "set_horizon", "close")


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
