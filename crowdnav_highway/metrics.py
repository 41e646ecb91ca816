"""Per-episode figures of a highway-env drive: crash, speed, lane changes, return.

:func:`drive` plays one seeded episode with any policy (SB3's ``predict``) through the one
episode loop, :func:`crowdnav_env.episodes.play_policy`, and reads the ego vehicle after every
step; :func:`play_episode` does so with any ``act(env, observation) -> action``, so experts
(which read the simulator) and learned policies (which read only the observation) are
measured the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.episodes import Policy, play_policy
from crowdnav_highway.expert import ego_vehicle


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


class _Acting:
    """``act(env, obs)`` as a policy with SB3's ``predict`` (state passed through)."""

    def __init__(self, env: gym.Env, act: Callable[[gym.Env, Any], int]) -> None:
        self.env, self.act = env, act

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[int, Any]:
        return int(self.act(self.env, observation)), state


class _EgoTrack:
    """The ego vehicle's speed and lane after every step (the same vehicle object from one
    reset to the next)."""

    def __init__(self, on_reset: Callable[[gym.Env], None] | None) -> None:
        self.on_reset = on_reset
        self.speeds: list[float] = []
        self.actions: list[int] = []
        self.changes = 0

    def reset(self, env: gym.Env) -> None:
        if self.on_reset is not None:
            self.on_reset(env)
        self.ego = ego_vehicle(env)
        self.lane = self.ego.lane_index[2]

    def step(self, env: gym.Env, action: Any) -> None:
        self.actions.append(int(action))
        self.speeds.append(float(self.ego.speed))
        self.changes += int(self.ego.lane_index[2] != self.lane)
        self.lane = self.ego.lane_index[2]


def drive(
    env: gym.Env,
    policy: Policy,
    seed: int,
    on_reset: Callable[[gym.Env], None] | None = None,
) -> EpisodeStats:
    """Play one episode of ``env`` reset with ``seed`` with ``policy`` (deterministic
    ``predict``, recurrent state carried: :func:`~crowdnav_env.episodes.play_policy`);
    ``on_reset(env)`` (e.g. an expert's ``reset``) runs right after the reset."""
    track = _EgoTrack(on_reset)
    played = play_policy(env, policy, seed=int(seed), on_reset=track.reset, on_step=track.step)
    return EpisodeStats(
        seed=int(seed),
        steps=len(track.actions),
        crashed=bool(track.ego.crashed),
        mean_speed=float(np.mean(track.speeds)) if track.speeds else 0.0,
        lane_changes=track.changes,
        episode_return=played.episode_return,
        actions=tuple(track.actions),
    )


def play_episode(
    env: gym.Env,
    act: Callable[[gym.Env, Any], int],
    seed: int,
    on_reset: Callable[[gym.Env], None] | None = None,
) -> EpisodeStats:
    """Play one episode of ``env`` reset with ``seed``; ``act(env, obs)`` picks each action
    and ``on_reset(env)`` (e.g. an expert's ``reset``) runs right after the reset
    (:func:`drive`)."""
    return drive(env, _Acting(env, act), seed, on_reset)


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
