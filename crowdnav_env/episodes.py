"""Run one episode with a policy and keep what reports need (paths, crowd, frames).

:func:`play_policy` is the one episode loop of every evaluation: any policy with SB3's
``predict`` (its recurrent state and episode starts carried), on CrowdNav
(:func:`run_episode`, and so :func:`crowdnav_env.evaluation.play`, the benchmark,
``crowdnav evaluate`` / ``render`` / ``quickstart``) and on highway-env
(:func:`crowdnav_highway.metrics.drive`). What each report keeps is read in its hooks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

import gymnasium as gym
import numpy as np

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.scenarios import Scenario


class Policy(Protocol):
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]: ...


@dataclass(frozen=True)
class Played:
    """What :func:`play_policy` saw of one episode.

    :param reset_info: the ``info`` of the episode's ``reset``.
    :param last_info: the ``info`` of its last ``step``.
    :param steps: actions taken.
    :param episode_return: the sum of the env's rewards.
    """

    reset_info: dict[str, Any]
    last_info: dict[str, Any]
    steps: int
    episode_return: float


def play_policy(
    env: gym.Env,
    policy: Policy,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_reset: Callable[[gym.Env], None] | None = None,
    on_step: Callable[[gym.Env, Any], None] | None = None,
) -> Played:
    """Play one episode of ``env`` with ``policy`` (deterministic ``predict``, its recurrent
    state carried from step to step, ``episode_start`` True at the first step only).

    :param seed: the ``env.reset`` seed.
    :param options: the ``env.reset`` options (e.g. CrowdNav's ``{"scenario_seed": s}``).
    :param on_reset: ``on_reset(env)`` right after the reset (an expert's ``reset``, the first
        frame, the ego vehicle to follow).
    :param on_step: ``on_step(env, action)`` right after each ``env.step(action)``.
    """
    obs, reset_info = env.reset(seed=seed, options=options)
    if on_reset is not None:
        on_reset(env)
    state, start, total, steps = None, np.ones(1, dtype=bool), 0.0, 0
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, step_info = env.step(action)
        total += float(reward)
        steps += 1
        if on_step is not None:
            on_step(env, action)
        if terminated or truncated:
            return Played(reset_info, step_info, steps, total)


@dataclass
class EpisodeRecord:
    """One finished episode."""

    scenario: Scenario
    scenario_seed: int
    robot_path: np.ndarray  # (T + 1, 2)
    human_positions: np.ndarray  # (T + 1, H, 2)
    metrics: dict[str, Any]
    total_reward: float
    frames: list[np.ndarray] = field(default_factory=list)


def run_episode(
    env: gym.Env,
    policy: Policy,
    scenario_seed: int | None = None,
    seed: int | None = None,
    record_frames: bool = False,
) -> EpisodeRecord:
    """Roll ``policy`` out in ``env`` (a ``gym.make`` of a CrowdNav id) until the episode ends
    (:func:`play_policy`).

    :param scenario_seed: the scenario to play (``reset(options={"scenario_seed": ...})``).
    :param seed: the env's reset seed (used when ``scenario_seed`` is None).
    :param record_frames: call ``env.render()`` each step (needs ``render_mode="rgb_array"``).
    """
    options = {"scenario_seed": scenario_seed} if scenario_seed is not None else None
    # rgb_array mode (which record_frames needs): each render() is one (H, W, 3) uint8 frame
    frames: list[np.ndarray] = []

    def render(env: gym.Env, *_: Any) -> None:
        frames.append(cast(np.ndarray, env.render()))

    hook = render if record_frames else None
    played = play_policy(env, policy, seed=seed, options=options, on_reset=hook, on_step=hook)
    u = unwrapped_crowdnav(env)
    steps = u.step_count
    return EpisodeRecord(
        scenario=u.scenario,
        scenario_seed=played.reset_info["scenario_seed"],
        robot_path=u.robot_path,
        human_positions=np.array(u.world.tape.positions[: steps + 1]),
        metrics=played.last_info["episode_metrics"],
        total_reward=played.episode_return,
        frames=frames,
    )


def save_gif(frames: list[np.ndarray], path: str, fps: int = 4) -> None:
    """Write RGB frames (H, W, 3) uint8 as an animated GIF (Pillow)."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
