"""Run one episode with a policy and keep what reports need (paths, crowd, frames)."""

from __future__ import annotations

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
    """Roll ``policy`` out in ``env`` (a ``gym.make`` of a CrowdNav id) until the episode ends.

    :param scenario_seed: the scenario to play (``reset(options={"scenario_seed": ...})``).
    :param seed: the env's reset seed (used when ``scenario_seed`` is None).
    :param record_frames: call ``env.render()`` each step (needs ``render_mode="rgb_array"``).
    """
    options = {"scenario_seed": scenario_seed} if scenario_seed is not None else None
    obs, info = env.reset(seed=seed, options=options)
    # rgb_array mode (which record_frames needs): each render() is one (H, W, 3) uint8 frame
    frames = [cast(np.ndarray, env.render())] if record_frames else []
    state, start, total = None, np.ones(1, dtype=bool), 0.0
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, step_info = env.step(action)
        total += float(reward)
        if record_frames:
            frames.append(cast(np.ndarray, env.render()))
        if terminated or truncated:
            break
    u = unwrapped_crowdnav(env)
    steps = u.step_count
    return EpisodeRecord(
        scenario=u.scenario,
        scenario_seed=info["scenario_seed"],
        robot_path=u.robot_path,
        human_positions=np.array(u.world.tape.positions[: steps + 1]),
        metrics=step_info["episode_metrics"],
        total_reward=total,
        frames=frames,
    )


def save_gif(frames: list[np.ndarray], path: str, fps: int = 4) -> None:
    """Write RGB frames (H, W, 3) uint8 as an animated GIF (Pillow)."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
