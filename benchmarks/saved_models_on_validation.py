"""Saved SeqGAIL models (e.g. a benchmark run's ``jobs/<set>/<method>/seed<k>/model.zip``) on
validation scenarios (never the test seeds), behind the safety layer, against the RRT*
expert's paths there: to check on validation data what a benchmark run found on its test sets.

    python benchmarks/saved_models_on_validation.py --set dense \\
        --models bc-lstm=RUN/jobs/dense/bc-lstm seqgail=RUN/jobs/dense/seqgail [--seeds 0 1 2]

Each ``NAME=DIR`` is played for every ``DIR/seed<k>/model.zip``; one JSON line per model.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import torch as th
from seqgail_variants import evaluate, validation_runs

import crowdnav_env  # noqa: F401
from seqgail_algo import SeqGAIL
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--set", default="room", choices=sorted(DEFAULT_SETS), help="benchmark set (CrowdNav)"
    )
    p.add_argument("--models", nargs="+", required=True, help="NAME=DIR of seed<k>/model.zip")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    p.add_argument("--episodes", type=int, default=100, help="validation scenarios")
    args = p.parse_args()
    models = {}
    for item in args.models:
        name, sep, folder = item.partition("=")
        if not sep or not name:
            p.error(f"--models takes NAME=DIR, got {item!r}")
        models[name] = Path(folder)
    th.set_num_threads(1)
    env = gym.make(TEST_SETS[args.set].env_id)
    seeds, expert = validation_runs(env, args.episodes)
    for name, folder in models.items():
        for seed in args.seeds:
            path = folder / f"seed{seed}" / "model.zip"
            if not path.exists():
                p.error(f"no model at {path}")
            model = SeqGAIL.load(path, env=env, device="cpu")
            row = {"set": args.set, "model": name, "seed": seed}
            print(json.dumps(row | evaluate(model, env, seeds, expert)), flush=True)


if __name__ == "__main__":
    main()
