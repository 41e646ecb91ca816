"""Train SeqGAIL on the shipped room demonstrations and evaluate it on held-out test seeds.

Prints success rate, distance metric and feature-count error against the RRT* expert for
the pre-trained generator (behavioural cloning with the LSTM: SeqGAIL's step 2) and after
the adversarial rounds, and saves a figure of generated vs expert paths (thesis Fig. 4.1).

    python examples/train_seqgail.py [--timesteps 20000] [--episodes 50] [--out results/seqgail]
"""

from __future__ import annotations

import argparse
import ast
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.evaluation import compare, play, summarize_comparison
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo import SeqGAIL

KEYS = ("success_rate", "collision_rate", "mean_distance_metric", "mean_feature_count_error")


def _arguments() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demos", default="crowdnav/room/rrtstar-v0", help="demonstration dataset")
    p.add_argument("--env-id", default="CrowdNav-v0", help="env id matching the dataset")
    p.add_argument("--timesteps", type=int, default=20000, help="adversarial env steps")
    p.add_argument("--episodes", type=int, default=50, help="test scenarios to evaluate on")
    p.add_argument("--seed", type=int, default=0, help="training seed")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--out", type=Path, default=Path("results/seqgail"), help="output folder")
    p.add_argument(
        "--policy",
        default="MlpLstmPolicy",
        choices=["MlpLstmPolicy", "MlpPolicy"],
        help="generator: the thesis's LSTM or a memoryless MLP",
    )
    p.add_argument("--lambda", dest="lambda_", type=float, default=0.5, help="lambda_")
    p.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="other SeqGAIL hyperparameters, e.g. mle_coef=1 n_rollouts=8",
    )
    return p.parse_args()


def main() -> None:
    args = _arguments()
    th.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    env = gym.make(args.env_id)
    seeds = [SPLITS["test"].start + i for i in range(args.episodes)]
    t0 = time.perf_counter()
    expert = play(env, RRTStarExpert(env), seeds, "expert", progress_bar=True)
    print(f"expert: {time.perf_counter() - t0:.0f} s")

    model = SeqGAIL(
        args.policy,
        env,
        demonstrations=args.demos,
        seed=args.seed,
        lambda_=args.lambda_,
        **{k: ast.literal_eval(v) for k, v in (kv.split("=", 1) for kv in args.set)},
    )
    t0 = time.perf_counter()
    model.learn(0, progress_bar=True)
    pre_s = time.perf_counter() - t0
    pre_name = "bc-lstm" if args.policy == "MlpLstmPolicy" else "bc-mlp"
    results = {
        f"{pre_name} (pre-trained G)": summarize_comparison(
            compare(play(env, model, seeds), expert)
        )
    }
    t0 = time.perf_counter()
    model.learn(args.timesteps, progress_bar=True, reset_num_timesteps=False)
    adv_s = time.perf_counter() - t0
    runs = play(env, model, seeds)
    results["seqgail"] = summarize_comparison(compare(runs, expert))
    results["rrt* expert"] = summarize_comparison(compare(expert, expert))
    model.save(args.out / "seqgail.zip")
    print(f"pre-training {pre_s:.0f} s; adversarial {adv_s:.0f} s, {model.mc_timesteps} MC steps")
    print("| method | " + " | ".join(KEYS) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for name, s in results.items():
        print(f"| {name} | " + " | ".join(f"{s[k]:.3f}" for k in KEYS) + " |")

    _plot_paths(runs, expert, args.out / "paths.png")


def _plot_paths(runs: Any, expert: Any, path: Path) -> None:
    """The first six test episodes' paths against the expert's."""
    import matplotlib.pyplot as plt

    from crowdnav_env.rendering.plot import plot_episode

    fig, axes = plt.subplots(2, 3, figsize=(12, 8))
    for ax, (rec, _, _), (erec, _, _) in zip(axes.flat, runs, expert, strict=False):
        outcome = "success" if rec.metrics["success"] else rec.metrics["collision"] or "timeout"
        plot_episode(
            rec.scenario,
            rec.robot_path,
            rec.human_positions,
            demo_path=erec.robot_path,
            ax=ax,
            title=f"seed {rec.scenario_seed}: {outcome}",
            path_label="SeqGAIL",
            demo_label="RRT* expert",
        )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
