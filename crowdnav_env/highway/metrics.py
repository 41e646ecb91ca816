"""Per-episode figures of a highway-env drive: crash, speed, lane changes, return.

:func:`play_episode` plays one seeded episode with any ``act(env, observation) -> action``
and reads the ego vehicle after every step, so experts (which read the simulator) and
learned policies (which read only the observation) are measured the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.highway.expert import ego_vehicle


@dataclass(frozen=True)
class EpisodeStats:
    """One episode.

    :param seed: the ``env.reset`` seed.
    :param steps: actions taken.
    :param crashed: the ego vehicle crashed.
    :param mean_speed: the ego's speed averaged over the steps, m/s.
    :param lane_changes: steps after which the ego was on another lane than before.
    :param episode_return: the sum of the env's rewards.
    :param actions: the actions taken, in order.
    """

    seed: int
    steps: int
    crashed: bool
    mean_speed: float
    lane_changes: int
    episode_return: float
    actions: tuple[int, ...]


def play_episode(
    env: gym.Env,
    act: Callable[[gym.Env, Any], int],
    seed: int,
    on_reset: Callable[[gym.Env], None] | None = None,
) -> EpisodeStats:
    """Play one episode of ``env`` reset with ``seed``; ``act(env, obs)`` picks each action
    and ``on_reset(env)`` (e.g. an expert's ``reset``) runs right after the reset."""
    obs, _ = env.reset(seed=int(seed))
    if on_reset is not None:
        on_reset(env)
    ego = ego_vehicle(env)  # the same vehicle object until the next reset
    lane = ego.lane_index[2]
    speeds: list[float] = []
    actions: list[int] = []
    changes, total, done = 0, 0.0, False
    while not done:
        action = int(act(env, obs))
        obs, reward, terminated, truncated, _ = env.step(action)
        actions.append(action)
        total += float(reward)
        speeds.append(float(ego.speed))
        changes += int(ego.lane_index[2] != lane)
        lane = ego.lane_index[2]
        done = terminated or truncated
    return EpisodeStats(
        seed=int(seed),
        steps=len(actions),
        crashed=bool(ego.crashed),
        mean_speed=float(np.mean(speeds)) if speeds else 0.0,
        lane_changes=changes,
        episode_return=total,
        actions=tuple(actions),
    )


def summarize(stats: list[EpisodeStats]) -> dict[str, float]:
    """Crash rate, mean speed, lane changes and return over episodes (means), with the
    standard error of the return."""
    if not stats:
        raise ValueError("summarize needs at least one episode")
    returns = np.array([s.episode_return for s in stats])
    return {
        "episodes": float(len(stats)),
        "crash_rate": float(np.mean([s.crashed for s in stats])),
        "mean_speed": float(np.mean([s.mean_speed for s in stats])),
        "lane_changes": float(np.mean([s.lane_changes for s in stats])),
        "return": float(returns.mean()),
        "return_se": float(returns.std(ddof=1) / np.sqrt(len(stats))) if len(stats) > 1 else 0.0,
        "steps": float(np.mean([s.steps for s in stats])),
    }
