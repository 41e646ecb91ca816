"""Throughput measurements shared by the benchmark script and the quick-start command."""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from crowdnav_env.env import unwrapped_crowdnav


def random_valid_steps(env: gym.Env, n_steps: int, seed: int = 0) -> dict[str, float]:
    """Run ``n_steps`` uniformly random valid (masked) actions, resetting as episodes end.

    :return: ``steps_per_s`` (resets included), ``step_us`` (mean time of a step alone),
        ``reset_us`` (mean time of a reset) and ``episodes``.
    """
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    masks = getattr(env.unwrapped, "action_masks", None)
    assert isinstance(env.action_space, spaces.Discrete), "random actions need a Discrete space"
    n_actions = int(env.action_space.n)
    episodes, reset_time = 0, 0.0
    clock = time.perf_counter
    start = clock()
    for _ in range(n_steps):
        # The same cheap draw for every env: a uniform index into the valid actions.
        valid = np.flatnonzero(masks()) if masks is not None else np.arange(n_actions)
        _, _, terminated, truncated, _ = env.step(valid[rng.integers(len(valid))])
        if terminated or truncated:
            episodes += 1
            t0 = clock()
            env.reset()
            reset_time += clock() - t0
    total = clock() - start
    return {
        "steps_per_s": n_steps / total,
        "step_us": 1e6 * (total - reset_time) / n_steps,
        "reset_us": 1e6 * reset_time / max(episodes, 1),
        "episodes": episodes,
    }


def batched_observation_rate(
    env_id: str, batch: int = 10_000, reps: int = 3, **options: Any
) -> float:
    """Robot positions per second of ``CrowdWorld.observe`` on batches of ``batch``."""
    env = gym.make(env_id, **options)
    env.reset(seed=0)
    base = unwrapped_crowdnav(env)
    world = base.world
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = base.scenario.bounds
    pos = rng.uniform([x0, y0], [x1, y1], size=(batch, 2))
    disp = rng.normal(0, 0.1, size=(batch, 2))
    steps = rng.integers(0, 100, size=batch)
    world.observe(pos[:10], disp[:10], steps[:10])  # warm-up (and tape to frame 99)
    world.observe(pos, disp, steps)
    start = time.perf_counter()
    for _ in range(reps):
        world.observe(pos, disp, steps)
    return reps * batch / (time.perf_counter() - start)
