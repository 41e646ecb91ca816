"""Speed of SeqGAIL's Monte-Carlo rewards: batched tape rollouts vs per-completion loops.

For a batch of generated paths (T <= 40 steps, room scenarios of the shipped dataset) every
prefix is completed N times. Three ways, measured in the same run:

- batched: :class:`TapeRollouts.step_rewards`, all completions of all prefixes of all paths
  advance together;
- naive loop: the same world functions, one completion at a time (batch of one), looping
  over paths, prefixes and completions, as the thesis's implementation did;
- env copies: :class:`CopyRollouts` (deep copies of the env per completion, the generic
  fallback).

The loops are timed on the first ``--loop-paths`` paths and scaled to the batch by their
share of completion steps (reported). Also prints the wall time of one adversarial round
(``SeqGAIL.train_round``: a g-step and a d-step) with the default hyperparameters, split
into generation, completions, the generator update and the discriminator phase.

    python benchmarks/mc_rollouts.py [--batch 32] [--n 16] [--horizon 40] [--loop-paths 2]
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np
import torch as th

import crowdnav_env  # noqa: F401
from crowdnav_env.env import unwrapped_crowdnav
from seqgail_algo import SeqGAIL
from seqgail_algo.seqgail.data import TrainingData
from seqgail_algo.seqgail.rollouts import CopyRollouts, GeneratedPaths, TapeRollouts


def parse_args() -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=32, help="paths per batch")
    p.add_argument("--n", type=int, default=16, help="completions per prefix (N)")
    p.add_argument("--horizon", type=int, default=40, help="longest path, steps (T)")
    p.add_argument("--loop-paths", type=int, default=2, help="paths timed by the loops")
    p.add_argument("--threads", type=int, default=2, help="torch threads")
    return p.parse_args()


def pretrained(env: gym.Env) -> tuple[SeqGAIL, TrainingData]:
    """SeqGAIL briefly pre-trained on the room's shipped demonstrations, and its data."""
    model = SeqGAIL(
        "MlpLstmPolicy",
        env,
        "crowdnav/room/rrtstar-v0",
        seed=0,
        pretrain_epochs=10,
        d_pretrain_epochs=1,
    )
    model.learn(0)
    return model, model.prepare()


def time_batched(
    engine: TapeRollouts, paths: GeneratedPaths, model: SeqGAIL, n: int, gen: th.Generator
) -> tuple[int, float]:
    """Completion steps and seconds of the batched rewards of ``paths``; prints them."""
    t0 = time.perf_counter()
    batched = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, n, generator=gen
    )
    t_batched = time.perf_counter() - t0
    print(
        f"batched: {t_batched:.2f} s for {batched.mc_steps} completion steps "
        f"({batched.mc_steps / t_batched:,.0f} steps/s)"
    )
    return batched.mc_steps, t_batched


def time_naive_loop(
    engine: TapeRollouts, part: GeneratedPaths, model: SeqGAIL, n: int, gen: th.Generator, k: int
) -> tuple[int, float]:
    """Completion steps and seconds of the rewards of the ``k`` paths ``part``, one
    completion at a time; prints them."""
    engine.row_chunk = 1  # one completion at a time
    t0 = time.perf_counter()
    loop_steps = engine.step_rewards(
        part, model.rollout_policy, model.discriminator, n, generator=gen
    ).mc_steps
    t_loop = time.perf_counter() - t0
    engine.row_chunk = None
    print(
        f"naive loop over {k} paths: {t_loop:.2f} s for {loop_steps} steps "
        f"({loop_steps / t_loop:,.0f} steps/s)"
    )
    return loop_steps, t_loop


def time_env_copies(
    copies: CopyRollouts, idx: np.ndarray, model: SeqGAIL, n: int, gen: th.Generator
) -> tuple[int, float]:
    """Completion steps and seconds of the env-copy rewards of one path (generated here from
    the first of ``idx``); prints them."""
    cp = copies.generate(model.policy, model.discriminator, idx[:1], generator=gen)
    t0 = time.perf_counter()
    copy_steps = copies.step_rewards(
        cp, model.rollout_policy, model.discriminator, n, generator=gen
    ).mc_steps
    t_copy = time.perf_counter() - t0
    print(
        f"env copies over 1 path: {t_copy:.2f} s for {copy_steps} steps "
        f"({copy_steps / t_copy:,.0f} steps/s)"
    )
    return copy_steps, t_copy


def print_speedups(
    batched: tuple[int, float], loop: tuple[int, float], copied: tuple[int, float]
) -> None:
    """The batched rate over the loops' (each a (completion steps, seconds) pair)."""
    (batched_steps, t_batched), (loop_steps, t_loop), (copy_steps, t_copy) = batched, loop, copied
    rate_b = batched_steps / t_batched
    print(
        f"speed-up of batched over the naive loop: {rate_b / (loop_steps / t_loop):.0f}x; "
        f"over env copies: {rate_b / (copy_steps / t_copy):.0f}x (per completion step)"
    )
    est = batched_steps / (loop_steps / t_loop)
    print(f"the naive loop would take {est:.0f} s for the whole batch (scaled by steps)")


def time_round(model: SeqGAIL, data: TrainingData) -> None:
    """Prints the wall time of one adversarial round and its parts."""
    t0 = time.perf_counter()
    stats = model.train_round(data)
    t_round = time.perf_counter() - t0
    g, d = stats.generator[0], stats.discriminator[0]
    t_g = g["time/generate_s"] + g["time/mc_s"] + g["time/g_update_s"]
    print(
        f"one adversarial round (defaults: batch {model.batch_size}, N = {model.n_rollouts}, "
        f"horizon 100): g-step {t_g:.1f} s (generation {g['time/generate_s']:.1f} s, "
        f"completions {g['time/mc_s']:.1f} s, update {g['time/g_update_s']:.1f} s), "
        f"d-step {d['time/discriminator_s']:.1f} s, total {t_round:.1f} s"
    )


def main() -> None:
    args = parse_args()
    th.set_num_threads(args.threads)
    env = gym.make("CrowdNav-v0")
    model, data = pretrained(env)
    train = data.train
    engine = TapeRollouts(unwrapped_crowdnav(env).config, args.horizon, train, model.reward_config)
    copies = CopyRollouts(
        gym.make("CrowdNav-v0", max_episode_steps=args.horizon), train, model.reward_config
    )
    idx = np.arange(args.batch) % len(train)
    gen = th.Generator().manual_seed(0)
    paths = engine.generate(model.policy, model.discriminator, idx, generator=gen)
    print(
        f"{platform.machine()}, {th.get_num_threads()} torch threads; batch {args.batch}, "
        f"N = {args.n}, T <= {args.horizon}; mean path length "
        f"{paths.lengths.float().mean():.1f} steps, "
        f"{int((paths.lengths - 1).clamp(min=0).sum())} prefixes"
    )
    batched = time_batched(engine, paths, model, args.n, gen)
    k = args.loop_paths
    loop = time_naive_loop(engine, paths.head(k), model, args.n, gen, k)
    copied = time_env_copies(copies, idx, model, args.n, gen)
    print_speedups(batched, loop, copied)
    time_round(model, data)


if __name__ == "__main__":
    main()
