"""What the safety layer does to a learner: success, collisions, distance metric and the share
of steps it changes, with and without it, for a grid of margins and look-aheads.

Trains one learner (``--method bc`` or ``bc-lstm``; the benchmark's trainers and budgets) on a
set's shipped demonstrations, plays the RRT* expert and the learner on ``--episodes`` scenario
seeds of ``--split`` (tune on ``validation``; report on ``test`` only with the chosen
setting), and prints one row per (margin, look-ahead).

    python benchmarks/shield_effect.py --set room --split validation --episodes 100 \\
        --margins 0.05 0.1 0.15 --lookaheads 1 2 3 [--method bc] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import torch

from crowdnav_env.evaluation import compare, play, summarize_comparison
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo.benchmark.budget import PRESETS
from seqgail_algo.benchmark.methods import TRAINERS, TrainContext, training_world
from seqgail_algo.benchmark.sets import get_set
from seqgail_algo.common.shield import shielded


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", default="room", help="test set whose env and demos to use")
    p.add_argument("--split", default="validation", choices=["validation", "test"])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--method", default="bc", choices=sorted(TRAINERS))
    p.add_argument("--seed", type=int, default=0, help="training seed")
    p.add_argument("--margins", type=float, nargs="+", default=[0.05, 0.1, 0.15])
    p.add_argument("--lookaheads", type=int, nargs="+", default=[1, 2, 3])
    args = p.parse_args()
    torch.set_num_threads(1)

    tset = get_set(args.set)
    env_id, env_kwargs = training_world(tset.demos, tset.env_id)
    trainer = TRAINERS[args.method]
    ctx = TrainContext(env_id, env_kwargs, tset.demos, args.seed, PRESETS["full"]["budget"])
    t0 = time.perf_counter()
    model = trainer.fit(ctx)
    print(f"{args.method} on {tset.demos}: trained in {time.perf_counter() - t0:.0f} s")

    env = tset.make_env()
    seeds = list(SPLITS[args.split][: args.episodes])
    expert = play(env, RRTStarExpert(env), seeds)
    policy = trainer.policy(model, env)
    header = f"{'policy':<28} {'success':>7} {'human':>6} {'obst.':>6} {'mu (m)':>7} {'changed':>8}"
    print(f"\n{tset.title}, {len(seeds)} {args.split} seeds from {seeds[0]}")
    print(header)

    def row(name: str, runs: list, changed: float | None) -> None:
        s = summarize_comparison(compare(runs, expert))
        ch = "-" if changed is None else f"{changed:.1%}"
        print(
            f"{name:<28} {s['success_rate']:>7.2f} {s['human_collision_rate']:>6.2f} "
            f"{s['obstacle_collision_rate']:>6.2f} {s['mean_distance_metric']:>7.3f} {ch:>8}",
            flush=True,
        )

    row("expert", expert, None)
    row(args.method, play(env, policy, seeds), None)
    for lookahead in args.lookaheads:
        for margin in args.margins:
            sp = shielded(policy, env, margin=margin, lookahead=lookahead, model=model)
            runs = play(env, sp, seeds)
            row(f"+shield m={margin:g} k={lookahead}", runs, sp.stats.changed_share)


if __name__ == "__main__":
    main()
