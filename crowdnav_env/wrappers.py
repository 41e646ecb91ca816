"""Wrappers that ``gym.make`` applies to every CrowdNav id."""

from __future__ import annotations

import gymnasium as gym
from gymnasium.wrappers import TimeLimit

from crowdnav_env.env import unwrapped_crowdnav


def time_limit_steps(env: gym.Env) -> int | None:
    """``max_episode_steps`` of the innermost-first ``TimeLimit`` in a wrapper chain, if any."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, TimeLimit):
            return int(env._max_episode_steps)
        env = env.env
    return None


class SyncHorizon(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Tell a :class:`~crowdnav_env.env.CrowdNavEnv` the episode length of the ``TimeLimit``
    below it, so that its time-left observation and end-of-episode metrics follow
    ``gym.make(id, max_episode_steps=N)``. Registered as an additional wrapper of every id
    (the env itself cannot see the wrappers around it).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        super().__init__(env)
        steps = time_limit_steps(env)
        if steps is not None:
            unwrapped_crowdnav(env).set_horizon(steps)
