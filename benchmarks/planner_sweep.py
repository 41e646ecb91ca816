"""Validation sweep of the planner's settings: the distance metric to the RRT* expert's path
and the success rate for every cell of a grid, on validation scenarios only.

The expert plays the scenarios once; the expert with another seed (the noise floor), and the
model behind the safety layer are the reference rows; then the model plays them as
:class:`~seqgail_algo.planner.PathPlanner` with each setting of the grid, all in one run (so
the planning times compare under the same load). Each cell after the first also prints its
paired difference to the first cell, overall and on the longest quarter.

    python benchmarks/planner_sweep.py [--model MODEL.zip] [--set room] [--episodes 40] \
        [--grid '{"plan_horizon": [12, 20, 40], "n_candidates": [8, 16]}']

Without ``--model`` a BC-LSTM (SeqGAIL's maximum-likelihood pre-training) is trained on the
set's shipped demonstrations, seed 0.
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import time
from typing import Any

import numpy as np
import torch as th

import crowdnav_env  # noqa: F401
from crowdnav_env.evaluation import compare, play
from crowdnav_env.planning import OTHER_SEED, RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo import PathPlanner, SeqGAIL, shielded
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS

DEFAULT_GRID = {
    "plan_horizon": [12, 20, 40],
    "n_candidates": [8, 16],
    "replan_every": [2, 4],
    "refine": [False, True],
}


def _line(name: str, rows: list[dict[str, Any]], extra: str = "") -> str:
    """One cell's figures: the distance metric (mean +- SE), success, and the distance
    metric on the quarter of the scenarios with the longest expert paths over the quarter
    with the shortest (the benchmark report's long-path ratio)."""
    dm = np.array([r["distance_metric"] for r in rows])
    success = np.mean([r["success"] for r in rows])
    se = dm.std(ddof=1) / np.sqrt(len(dm)) if len(dm) > 1 else float("nan")
    length = np.array([r["expert_path_length"] for r in rows])
    lo, hi = np.quantile(length, [0.25, 0.75])
    short, long = dm[length <= lo].mean(), dm[length >= hi].mean()
    return (
        f"{name:<58} dm {dm.mean():.3f} +- {se:.3f}  success {success:.3f}  "
        f"quarters {short:.2f} / {long:.2f} = {long / short:.2f}x  {extra}"
    )


def _paired(rows: list[dict[str, Any]], first: list[dict[str, Any]]) -> str:
    """The paired difference of the distance metric to the first cell's (mean +- SE), over
    all scenarios and over the longest quarter (by the expert's path length)."""
    pairs = zip(rows, first, strict=True)
    d = np.array([r["distance_metric"] - f["distance_metric"] for r, f in pairs])
    length = np.array([r["expert_path_length"] for r in rows])
    long = d[length >= np.quantile(length, 0.75)]

    def ms(x: np.ndarray) -> str:
        return f"{x.mean():+.3f} +- {x.std(ddof=1) / np.sqrt(len(x)):.3f}"

    return f"vs first cell: {ms(d)}, longest quarter {ms(long)}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", help="a saved SeqGAIL / BC-LSTM model (default: pre-train one)")
    p.add_argument("--set", default="room", choices=sorted(DEFAULT_SETS), help="benchmark set")
    p.add_argument("--episodes", type=int, default=40, help="validation scenarios")
    p.add_argument("--grid", default=json.dumps(DEFAULT_GRID), help="JSON: setting -> values")
    args = p.parse_args()
    grid: dict[str, list[Any]] = json.loads(args.grid)
    th.set_num_threads(1)
    tset = TEST_SETS[args.set]
    env = tset.make_env()
    if args.model:
        model = SeqGAIL.load(args.model, env=env, device="cpu")
    else:
        model = SeqGAIL("MlpLstmPolicy", env, tset.demos, seed=0, device="cpu").learn(0)
    seeds = list(SPLITS["validation"][: args.episodes])
    expert = play(env, RRTStarExpert(env), seeds)
    print(f"{args.set}, {len(seeds)} validation scenarios")
    floor = compare(play(env, RRTStarExpert(env, seed=OTHER_SEED), seeds), expert)
    print(_line("the expert with another seed (noise floor)", floor))
    print(_line("behind the safety layer", compare(play(env, shielded(model, env), seeds), expert)))
    first: list[dict[str, Any]] | None = None
    for values in itertools.product(*grid.values()):
        settings = dict(zip(grid, values, strict=True))
        planner = PathPlanner(model, env, **settings)
        t0 = time.perf_counter()
        rows = compare(play(env, planner, seeds), expert)
        s = planner.stats.summary()
        extra = (
            f"plan {s['median_plan_ms']:.0f} ms median, {s['ms_per_decision']:.1f} ms/decision, "
            f"{time.perf_counter() - t0:.0f} s"
        )
        if first is None:
            first = rows
        else:
            extra += "; " + _paired(rows, first)
        print(_line(" ".join(f"{k}={v}" for k, v in settings.items()), rows, extra), flush=True)
    print(f"machine: {platform.machine()}, {platform.python_version()}, torch {th.__version__}")


if __name__ == "__main__":
    main()
