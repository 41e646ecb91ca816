"""What dict observations cost SeqGAIL: adversarial rounds with the flat vector vs with the
costmap beside it (a CNN in the generator and the discriminator), in one run.

Both models pre-train briefly on the room's shipped demonstrations with the same seed, then
run ``--rounds`` adversarial rounds with the defaults (batch 32, N = 16, the layer inside);
prints seconds per round and per 1,000 completion steps, and the ratio dict / flat.

    python benchmarks/dict_round_cost.py [--rounds 3] [--costmap-size 16] [--threads 1]
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import torch as th

import crowdnav_env  # noqa: F401
from seqgail_algo import SeqGAIL


def rounds(model: SeqGAIL, n: int) -> tuple[float, int]:
    """(wall seconds, completion steps) of ``n`` adversarial rounds."""
    data = model.prepare()
    mc0, t0 = model.mc_timesteps, time.perf_counter()
    for _ in range(n):
        model.train_round(data)
    return time.perf_counter() - t0, model.mc_timesteps - mc0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3, help="adversarial rounds per model")
    p.add_argument("--costmap-size", type=int, default=16, help="cells")
    p.add_argument("--costmap-resolution", type=float, default=0.4, help="m per cell")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    args = p.parse_args()
    th.set_num_threads(args.threads)
    print(f"{platform.machine()}, {th.get_num_threads()} torch thread(s); room, shipped demos")
    options = dict(costmap_size=args.costmap_size, costmap_resolution=args.costmap_resolution)
    results = {}
    for kind, policy, env in (
        ("flat", "MlpLstmPolicy", gym.make("CrowdNav-v0")),
        ("dict", "MultiInputLstmPolicy", gym.make("CrowdNav-v0", observation="dict", **options)),
    ):
        model = SeqGAIL(policy, env, "crowdnav/room/rrtstar-v0", seed=0, pretrain_epochs=3)
        model.learn(0)
        wall, steps = rounds(model, args.rounds)
        results[kind] = wall / args.rounds
        print(
            f"{kind}: {wall / args.rounds:.1f} s per round, {1e3 * wall / steps:.2f} s per 1,000 "
            f"completion steps ({steps:,} in {args.rounds} rounds)"
        )
    print(f"dict / flat per round: {results['dict'] / results['flat']:.2f}x")


if __name__ == "__main__":
    main()
