"""SeqGAIL ablations: what each part of the thesis's method buys.

Each variant continues from the same saved BC-LSTM pre-training (a model written by
``crowdnav benchmark --preset full``, ``jobs/room/bc-lstm/seed<k>/model.zip``) for the same
adversarial budget, then plays the room's first test scenarios against the RRT* expert.

    python benchmarks/seqgail_ablations.py --bench results/full --seed 0 [--timesteps 20000]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import torch as th

import crowdnav_env  # noqa: F401
from crowdnav_env.evaluation import compare, play, summarize_comparison
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo import SeqGAIL

ABLATIONS: dict[str, dict] = {
    "seqgail": {},
    "no-mc": {"monte_carlo": False},
    "lambda=1": {"lambda_": 1.0},
    "no-refinement": {"refinement": False},
    "no-clamp": {"clip_value": None},
}
KEYS = ("success_rate", "collision_rate", "mean_distance_metric", "mean_feature_count_error")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bench", type=Path, default=Path("results/full"), help="benchmark folder")
    p.add_argument("--seed", type=int, default=0, help="training seed of the BC-LSTM model")
    p.add_argument("--timesteps", type=int, default=20_000, help="adversarial env steps")
    p.add_argument("--episodes", type=int, default=100, help="room test scenarios")
    p.add_argument("--only", nargs="*", default=list(ABLATIONS), help="variants to run")
    args = p.parse_args()
    th.set_num_threads(1)
    init = args.bench / "jobs" / "room" / "bc-lstm" / f"seed{args.seed}" / "model.zip"
    if not init.exists():
        raise SystemExit(f"no BC-LSTM model at {init}: run `crowdnav benchmark` first")
    env = gym.make("CrowdNav-v0")
    seeds = [SPLITS["test"].start + i for i in range(args.episodes)]
    expert = play(env, RRTStarExpert(env), seeds)
    results = {}
    for name in args.only:
        model = SeqGAIL.load(init, env=env, demonstrations="crowdnav/room/rrtstar-v0")
        for key, value in ABLATIONS[name].items():
            setattr(model, key, value)
        t0 = time.perf_counter()
        model.learn(args.timesteps)
        s = summarize_comparison(compare(play(env, model, seeds), expert))
        results[name] = {k: s[k] for k in KEYS}
        results[name].update(train_s=time.perf_counter() - t0, mc_steps=model.mc_timesteps)
        print(name, json.dumps(results[name]), flush=True)
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
