"""Evaluate path planners on fixed test scenarios against the expert's paths (thesis ch. 4).

Every method plays the same scenario seeds; for each episode the report has the env's
navigation metrics plus the thesis's distance metric and feature-count errors to the RRT*
expert's executed path in the same scenario, and the wall time per path.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from crowdnav_env import metrics
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import EpisodeRecord, Policy, run_episode
from crowdnav_env.features import DEFAULT_WEIGHTS, path_feature_counts_on_tape


def play(
    env: gym.Env,
    policy: Policy,
    seeds: Sequence[int],
    desc: str = "episodes",
    progress_bar: bool = False,
) -> list[tuple[EpisodeRecord, np.ndarray, float]]:
    """Play ``policy`` (deterministic) on each scenario seed: (record, feature counts F (3,)
    of the executed path on the crowd tape, wall seconds)."""
    out = []
    for s in tqdm(seeds, desc=desc, disable=not progress_bar, leave=False):
        t0 = time.perf_counter()
        rec = run_episode(env, policy, scenario_seed=int(s))
        wall = time.perf_counter() - t0
        u = unwrapped_crowdnav(env)
        counts = path_feature_counts_on_tape(u.scenario, u.world.tape, rec.robot_path)
        out.append((rec, counts, wall))
    return out


def compare(
    runs: Sequence[tuple[EpisodeRecord, np.ndarray, float]],
    expert_runs: Sequence[tuple[EpisodeRecord, np.ndarray, float]],
    weights: np.ndarray = DEFAULT_WEIGHTS,
) -> list[dict[str, Any]]:
    """Per-episode metrics of ``runs`` against the expert's runs on the same seeds."""
    rows = []
    for (rec, counts, wall), (erec, ecounts, _) in zip(runs, expert_runs, strict=True):
        if rec.scenario_seed != erec.scenario_seed:
            raise ValueError(
                f"runs and expert runs differ in scenarios ({rec.scenario_seed} vs "
                f"{erec.scenario_seed}): play both on the same seeds"
            )
        row = dict(rec.metrics)
        row.update(
            seed=rec.scenario_seed,
            distance_metric=metrics.distance_metric(rec.robot_path, erec.robot_path),
            f1_error=metrics.f1_count_error(counts, ecounts),
            feature_count_error=metrics.weighted_count_error(counts, ecounts, weights),
            expert_path_length=erec.metrics["path_length"],
            wall_time_s=wall,
        )
        rows.append(row)
    return rows


def summarize_comparison(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Navigation aggregates (:func:`crowdnav_env.metrics.summarize`) plus the means of the
    distance metric, feature-count errors and wall time."""
    out: dict[str, float] = dict(metrics.summarize(rows))
    for key in ("distance_metric", "f1_error", "feature_count_error", "wall_time_s"):
        out[f"mean_{key}"] = float(np.mean([r[key] for r in rows]))
    return out
