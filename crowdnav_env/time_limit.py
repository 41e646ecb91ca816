"""The episode length a ``TimeLimit`` gives a CrowdNav env, with no additional wrapper.

``gym.make(id, max_episode_steps=N)`` builds the env, then wraps it in ``TimeLimit(N)``: the
env cannot see that wrapper when it is built. But the ``TimeLimit``'s ``reset`` calls the env's
``reset``, so the env reads the length there (:func:`calling_time_limit`, a look at the few
frames between them), and the helpers that reach the env through its wrappers
(:func:`~crowdnav_env.env.unwrapped_crowdnav`, :func:`~crowdnav_env.detection.crowdnav_of`)
read it from the chain (:func:`time_limit_steps`) for use before the first reset. So the
registered specs need no additional wrapper, and ``gym.make_vec(id,
vectorization_mode="vector_entry_point")`` accepts them.
"""

from __future__ import annotations

import sys
from types import FrameType
from typing import Any

import gymnasium as gym
from gymnasium.wrappers import TimeLimit

#: How many frames above the env's ``reset`` the ``TimeLimit``'s may be (each wrapper between
#: them adds one or two: order enforcing, the env checker, user wrappers).
_MAX_FRAMES = 32
_TIME_LIMIT_RESET = TimeLimit.reset.__code__


def time_limit_steps(env: gym.Env) -> int | None:
    """``max_episode_steps`` of the outermost ``TimeLimit`` of a wrapper chain, if any (the
    first one met walking in from ``env``)."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, TimeLimit):
            return int(env._max_episode_steps)
        env = env.env
    return None


def calling_time_limit(base: Any) -> int | None:
    """``max_episode_steps`` of the ``TimeLimit`` wrapping ``base`` whose ``reset`` is running
    (called from ``base.reset``): the innermost one when several wrap it; None when ``base``
    is reset directly."""
    frame: FrameType | None = sys._getframe(1)
    for _ in range(_MAX_FRAMES):
        if frame is None:
            return None
        if frame.f_code is _TIME_LIMIT_RESET:
            wrapper = frame.f_locals.get("self")
            if isinstance(wrapper, TimeLimit) and wrapper.unwrapped is base:
                return int(wrapper._max_episode_steps)
            return None
        frame = frame.f_back
    return None
