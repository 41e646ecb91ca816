"""The reference scores of a generated dataset: Minari's ``ref_min_score`` (a random policy)
and ``ref_max_score`` (the demonstrator), so that ``minari.get_normalized_score(dataset,
returns)`` maps a return to 0 (random) .. 1 (the demonstrator).

The demonstrator's score is the mean return of the dataset's own episodes; the random policy
plays the first :data:`RANDOM_EPISODES` of the dataset's scenarios (a uniformly random valid
action each step in CrowdNav, ``action_space.sample()`` in another env; seeded by the
scenario's seed), so its score is reproducible and the dataset's episodes are untouched.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

#: The scenarios the random policy plays to measure ``ref_min_score``.
RANDOM_EPISODES = 10


def demonstrator_score(records: list[dict]) -> float:
    """The mean undiscounted return of the recorded episodes."""
    return float(np.mean([np.sum(r["rewards"], dtype=np.float64) for r in records]))


def random_score(env: gym.Env, records: list[dict], episodes: int = RANDOM_EPISODES) -> float:
    """The mean undiscounted return of a random policy on the first ``episodes`` recorded
    scenarios (each reset with the record's seed and options)."""
    returns = []
    for r in records[:episodes]:
        options = r.get("options", {"scenario_seed": r["seed"]})
        env.reset(seed=int(r["seed"]), options=options)
        returns.append(_random_return(env, np.random.default_rng(int(r["seed"]))))
    return float(np.mean(returns))


def _random_return(env: gym.Env, rng: np.random.Generator) -> float:
    """One episode of random actions (valid ones where the env masks them), to its end."""
    masks: Any = getattr(env.unwrapped, "action_masks", None)
    env.action_space.seed(int(rng.integers(2**31)))
    total, done = 0.0, False
    while not done:
        if masks is not None:
            action: Any = int(rng.choice(np.flatnonzero(masks())))
        else:
            action = env.action_space.sample()
        _, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        done = terminated or truncated
    return total


def reference_scores(env: gym.Env, records: list[dict]) -> dict[str, Any]:
    """Minari's ``ref_min_score`` and ``ref_max_score`` for a dataset of ``records``, and
    ``num_episodes_average_score``: the random policy's episodes."""
    return {
        "ref_min_score": random_score(env, records),
        "ref_max_score": demonstrator_score(records),
        "num_episodes_average_score": min(len(records), RANDOM_EPISODES),
    }
