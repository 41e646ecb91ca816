"""Wrappers of CrowdNav envs. ``gym.make`` applies none of its own: the env reads its
``TimeLimit``'s length itself (:mod:`crowdnav_env.time_limit`)."""

from __future__ import annotations

import gymnasium as gym

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.time_limit import time_limit_steps

__all__ = ["SyncHorizon", "time_limit_steps"]


class SyncHorizon(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Tell a :class:`~crowdnav_env.env.CrowdNavEnv` the episode length of the ``TimeLimit``
    below it, so that its time-left observation and end-of-episode metrics follow
    ``gym.make(id, max_episode_steps=N)``, from the wrapper's construction on.

    No longer needed (nor registered): the env reads the length of the ``TimeLimit`` that
    resets it (:mod:`crowdnav_env.time_limit`). Kept for code that applies it.
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        super().__init__(env)
        steps = time_limit_steps(env)
        if steps is not None:
            unwrapped_crowdnav(env).set_horizon(steps)
