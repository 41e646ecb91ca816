"""Is this a CrowdNav env, and where is its action mask? One answer for every learner.

The functions take a Gymnasium env (wrapped or not), a Gymnasium sync vector env or a
Stable-Baselines3 ``VecEnv`` (recognised by duck typing, so nothing here imports SB3). They
never ask a sub-env for an attribute it may not have: that would kill an SB3 subprocess worker.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.env import CrowdNavEnv, sync_horizon


def first_env(env: Any) -> gym.Env | None:
    """The (first) Gymnasium env behind ``env``: itself, a sync vector env's or an SB3
    ``VecEnv``'s first sub-env (fetched from its process for a ``SubprocVecEnv``), the
    single-env template of a batched CrowdNav vector env, else None."""
    if env is None or isinstance(env, gym.Env):
        return env
    base = getattr(env, "unwrapped", env)  # an SB3 VecEnvWrapper's innermost VecEnv
    template = getattr(base, "crowdnav_template", None)  # CrowdNav's batched vector envs
    if isinstance(template, gym.Env):
        return template
    envs = getattr(base, "envs", None)  # SB3 DummyVecEnv, gymnasium SyncVectorEnv
    if envs:
        return envs[0]
    if hasattr(base, "env_method") and hasattr(base, "get_attr"):  # SB3 SubprocVecEnv
        return base.get_attr("unwrapped", indices=[0])[0]
    return None


def crowdnav_of(env: Any) -> CrowdNavEnv | None:
    """The unwrapped :class:`~crowdnav_env.env.CrowdNavEnv` behind ``env``, or None; its
    horizon is its ``TimeLimit``'s (read from the wrappers, or for a ``SubprocVecEnv`` from
    the first sub-env's spec), as after its first reset."""
    base = first_env(env)
    if base is None or not isinstance(base.unwrapped, CrowdNavEnv):
        return None
    crowdnav = base.unwrapped
    sync_horizon(base, crowdnav)
    if base is crowdnav and hasattr(env, "env_method") and not hasattr(env, "envs"):
        spec = env.get_attr("spec", indices=[0])[0]  # a SubprocVecEnv's: the sub-env's copy
        steps = None if spec is None else spec.max_episode_steps
        if steps is not None and steps != crowdnav._horizon:
            crowdnav.set_horizon(int(steps))
    return crowdnav


def is_crowdnav(env: Any) -> bool:
    """Whether ``env`` (an env, a vector env or an SB3 ``VecEnv``) is CrowdNav."""
    return crowdnav_of(env) is not None


def mask_slice(env: Any) -> slice | None:
    """Where the action mask sits in the flat observation (:attr:`CrowdNavEnv.mask_slice`);
    None for other envs (every action allowed unless masks are passed)."""
    base = crowdnav_of(env)
    return base.mask_slice if base is not None else None


def masks_in_observations(observation: Any, mask: slice | None) -> np.ndarray | None:
    """(..., n) bool allowed actions read from observations (None without a slice)."""
    if mask is None:
        return None
    return np.asarray(observation)[..., mask] > 0.5
