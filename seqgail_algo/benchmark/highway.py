"""The ``highway`` set's episodes and their summary: each method drives highway-env's test seeds
and is measured as drivers are (crash rate, mean speed, lane changes, return), with its
agreement with the IDM expert on the states it visits itself.

Agreement is the share of a method's steps where its action equals the one the expert
(:class:`~crowdnav_highway.expert.IDMExpert`, the demonstrator) would take in the same
state: DAgger's label, asked of every step, not only of the demonstrated states.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.episodes import Policy

#: The highway table's columns: (key of the per-seed summary, header, scale, decimals).
HIGHWAY_COLUMNS: tuple[tuple[str, str, float, int], ...] = (
    ("crash_rate", "crash", 1.0, 2),
    ("mean_speed", "speed (m/s)", 1.0, 1),
    ("lane_changes", "lane changes", 1.0, 1),
    ("mean_return", "return", 1.0, 2),
    ("agreement", "agreement with the expert", 1.0, 2),
    ("steps", "steps", 1.0, 1),
    ("wall_ms_per_step", "wall / decision (ms)", 1.0, 1),
)


def play_highway(env: gym.Env, policy: Policy, seeds: Sequence[int]) -> list[dict[str, Any]]:
    """One row per test seed: ``policy`` (SB3-style ``predict``, recurrent state carried)
    drives ``env`` reset with the seed (:func:`~crowdnav_highway.metrics.drive`, the one
    episode loop); the expert's action is asked at every state."""
    return [_drive(env, policy, int(seed)) for seed in seeds]


class _Agreeing:
    """``policy`` with, at every state it acts in, the expert's action asked first (counted
    when they agree) and its ``predict`` timed."""

    def __init__(self, env: gym.Env, policy: Policy) -> None:
        from crowdnav_highway.expert import IDMParams

        self.env, self.policy, self.params = env, policy, IDMParams()
        self.agree, self.wall = 0, 0.0

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[int, Any]:
        from crowdnav_highway.expert import idm_decision

        expert_action = idm_decision(self.env, self.params)
        t0 = time.perf_counter()
        action, state = self.policy.predict(
            observation, state=state, episode_start=episode_start, deterministic=True
        )
        self.wall += time.perf_counter() - t0
        a = int(np.asarray(action).reshape(-1)[0])
        self.agree += int(a == expert_action)
        return a, state


def _drive(env: gym.Env, policy: Policy, seed: int) -> dict[str, Any]:
    from crowdnav_env.agents.demonstrators import Demonstrator
    from crowdnav_highway.metrics import drive

    agreeing = _Agreeing(env, policy)
    # the expert replans from the simulator: it needs the episode's start
    on_reset = policy.reset if isinstance(policy, Demonstrator) else None
    stats = drive(env, agreeing, seed, on_reset=on_reset)
    return {
        "seed": stats.seed,
        "crashed": stats.crashed,
        "mean_speed": stats.mean_speed,
        "lane_changes": stats.lane_changes,
        "return": stats.episode_return,
        "steps": stats.steps,
        "agreement": agreeing.agree / stats.steps,
        "wall_time_s": agreeing.wall,
    }


def summarize_highway(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Means over a job's episodes (the keys of :data:`HIGHWAY_COLUMNS`)."""
    if not rows:
        raise ValueError("summarize_highway needs at least one episode")
    steps = float(np.sum([r["steps"] for r in rows]))
    return {
        "episodes": float(len(rows)),
        "crash_rate": float(np.mean([r["crashed"] for r in rows])),
        "mean_speed": float(np.mean([r["mean_speed"] for r in rows])),
        "lane_changes": float(np.mean([r["lane_changes"] for r in rows])),
        "mean_return": float(np.mean([r["return"] for r in rows])),
        # Pooled over the steps: each decision counts once.
        "agreement": float(np.sum([r["agreement"] * r["steps"] for r in rows]) / steps),
        "steps": float(np.mean([r["steps"] for r in rows])),
        "wall_ms_per_step": 1000.0 * float(np.sum([r["wall_time_s"] for r in rows])) / steps,
    }
