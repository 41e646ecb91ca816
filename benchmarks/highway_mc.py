"""Wall time of SeqGAIL's Monte-Carlo completions on env copies in highway-env, and where it
goes.

SeqGAIL (``lambda_=1``, the generic engine :class:`CopyRollouts`) is pre-trained on a few IDM
expert demonstrations of ``highway-fast-v0``; then, in one run:

- generation: ``--batch`` paths from the demonstrations' reset seeds (a deep copy of the env
  is kept before every action: the completions start from them), and the same paths without
  the copies (``trace=False``: the discriminator's paths);
- completions: ``step_rewards`` with ``--n`` completions of every prefix, in this process and
  in ``--workers`` processes (``rollout_workers``; the same rewards);
- where the one-process completions' time goes: the env's own ``step`` timed inside them (a
  wrapper whose clock every copy shares), and one ``copy.deepcopy`` of the env and one
  generator + discriminator LSTM step (batch of one) timed apart, times their counts.

    python benchmarks/highway_mc.py [--batch 4] [--n 2] [--demos 8]
"""

from __future__ import annotations

import argparse
import copy
import platform
import tempfile
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.datasets import generate_demonstrations
from seqgail_algo import SeqGAIL
from seqgail_algo.seqgail.data import TrainingData
from seqgail_algo.seqgail.policies import sample_actions
from seqgail_algo.seqgail.rollouts import CopyRollouts, GeneratedPaths


class _Timed(gym.Wrapper):
    """Adds the wall time of every ``step`` of every copy of the env to one class clock."""

    seconds = 0.0

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        _Timed.seconds += time.perf_counter() - t0
        return out


def _gen() -> th.Generator:
    return th.Generator().manual_seed(0)


def _per_call(fn, repeats: int) -> float:
    """Median seconds of one call of ``fn`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def parse_args() -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=4, help="generated paths")
    p.add_argument("--n", type=int, default=2, help="completions per prefix (N)")
    p.add_argument("--demos", type=int, default=8, help="IDM expert demonstrations")
    p.add_argument("--repeats", type=int, default=60, help="calls per unit cost")
    p.add_argument("--workers", type=int, default=2, help="processes of the parallel run")
    return p.parse_args()


def pretrained(demos: int) -> tuple[SeqGAIL, TrainingData]:
    """SeqGAIL (``lambda_=1``) pre-trained on ``demos`` fresh IDM expert demonstrations of
    ``highway-fast-v0``, and its data."""
    with tempfile.TemporaryDirectory() as root:
        path = generate_demonstrations(
            env_id="highway-fast-v0",
            policy="highway-idm",
            episodes=demos,
            out=root,
            progress=False,
        )
        env = gym.make("highway-fast-v0")
        model = SeqGAIL(
            "MlpLstmPolicy",
            env,
            str(path),
            lambda_=1.0,
            pretrain_epochs=5,
            d_pretrain_epochs=1,
            seed=0,
            device="cpu",
        )
        model.learn(0)
        data = model.prepare()
    return model, data


@dataclass(frozen=True)
class Timings:
    """The measurements of one run (seconds; steps and completions counted)."""

    gen_s: float  # generation, a snapshot copied before each action
    bare_s: float  # generation without snapshots
    gen_steps: int
    mc_s: float  # the completions in this process
    step_total: float  # env.step inside them
    mc_steps: int
    completions: int
    par_s: float  # the completions in the worker processes
    same: bool  # the same rewards in both
    copy_s: float  # one deepcopy of a snapshot
    nets_s: float  # one generator + discriminator LSTM step


def time_generation(
    engine: CopyRollouts, model: SeqGAIL, index: np.ndarray
) -> tuple[GeneratedPaths, float, float]:
    """The paths of ``index`` (with snapshots), and the seconds of generating them with and
    without the snapshots."""
    t0 = time.perf_counter()
    paths = engine.generate(model.policy, model.discriminator, index, generator=_gen())
    gen_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    engine.generate(model.policy, model.discriminator, index, generator=_gen(), trace=False)
    bare_s = time.perf_counter() - t0
    return paths, gen_s, bare_s


def time_completions(
    engine: CopyRollouts, paths: GeneratedPaths, model: SeqGAIL, n: int, workers: int
) -> tuple[float, float, int, float, bool]:
    """Seconds of the completions in this process, of env.step inside them, their steps;
    seconds of the same in ``workers`` processes, and whether the rewards are the same."""
    _Timed.seconds = 0.0
    t0 = time.perf_counter()
    scored = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, n, generator=_gen()
    )
    mc_s = time.perf_counter() - t0
    step_total = _Timed.seconds
    mc_steps = int(scored.mc_steps)
    engine.workers = workers
    t0 = time.perf_counter()
    parallel = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, n, generator=_gen()
    )
    par_s = time.perf_counter() - t0
    engine.workers = 1
    same = bool(th.equal(parallel.rewards, scored.rewards))
    return mc_s, step_total, mc_steps, par_s, same


def unit_costs(model: SeqGAIL, paths: GeneratedPaths, repeats: int) -> tuple[float, float]:
    """Seconds of one deepcopy of a snapshot of the first path (half-way) and of one
    generator + discriminator step (batch of one)."""
    snap = paths.trace.snapshots[0][len(paths.trace.snapshots[0]) // 2]
    copy_s = _per_call(lambda: copy.deepcopy(snap), repeats)
    obs = paths.observations[0, :1]
    g_state = model.rollout_policy.core.initial_state(1)
    d_state = model.discriminator.core.initial_state(1)

    def nets() -> None:
        with th.no_grad():
            logits, _ = model.rollout_policy.step_logits(obs, g_state, None)
            model.discriminator.step(obs, sample_actions(logits, False, None), d_state)

    return copy_s, _per_call(nets, repeats)


def report(args: argparse.Namespace, t: Timings) -> None:
    """Prints the measurements and where the one-process completions' time goes."""
    print(f"machine: {platform.machine()}, {platform.python_version()}, torch 1 thread")
    print(
        f"generation: {args.batch} paths, {t.gen_steps} steps, {t.gen_s:.1f} s "
        f"({1000 * t.gen_s / t.gen_steps:.1f} ms a step, a snapshot copied before each); "
        f"without snapshots {t.bare_s:.1f} s ({1000 * t.bare_s / t.gen_steps:.1f} ms a step)"
    )
    print(
        f"completions: N = {args.n}, {t.completions} completions, {t.mc_steps} steps, "
        f"{t.mc_s:.1f} s ({1000 * t.mc_s / t.mc_steps:.1f} ms a completion step; "
        f"{t.mc_s / args.batch:.1f} s a path, {t.mc_steps / args.batch:.0f} steps a path)"
    )
    print(
        f"env.step inside the completions: {1000 * t.step_total / t.mc_steps:.2f} ms a step; "
        f"apart: deepcopy {1000 * t.copy_s:.2f} ms, generator + discriminator step "
        f"{1000 * t.nets_s:.2f} ms"
    )
    parts = {
        "env.step (timed inside)": t.step_total,
        "deepcopy (one per completion)": t.completions * t.copy_s,
        "LSTM steps": t.mc_steps * t.nets_s,
    }
    for name, s in parts.items():
        print(f"  {name:<30} ~{s:6.1f} s  {100 * s / t.mc_s:5.1f}% of the completions")
    rest = t.mc_s - sum(parts.values())
    print(f"  {'the rest (Python, bookkeeping)':<30} ~{rest:6.1f} s  {100 * rest / t.mc_s:5.1f}%")
    print(
        f"completions in {args.workers} processes: {t.par_s:.1f} s, {t.mc_s / t.par_s:.2f}x "
        f"the one-process time (process start and pickling included); same rewards: {t.same}"
    )


def main() -> None:
    args = parse_args()
    th.set_num_threads(1)
    model, data = pretrained(args.demos)
    engine = data.engine
    assert isinstance(engine, CopyRollouts)  # the generic engine
    engine.env = _Timed(engine.env)  # copied into every snapshot
    index = np.arange(args.batch) % len(data.train)
    paths, gen_s, bare_s = time_generation(engine, model, index)
    gen_steps = int(paths.lengths.sum())
    mc = time_completions(engine, paths, model, args.n, args.workers)
    mc_s, step_total, mc_steps, par_s, same = mc
    copy_s, nets_s = unit_costs(model, paths, args.repeats)
    timings = Timings(
        gen_s=gen_s,
        bare_s=bare_s,
        gen_steps=gen_steps,
        mc_s=mc_s,
        step_total=step_total,
        mc_steps=mc_steps,
        completions=gen_steps * args.n,  # one set of N per prefix (incl. the last)
        par_s=par_s,
        same=same,
        copy_s=copy_s,
        nets_s=nets_s,
    )
    report(args, timings)


if __name__ == "__main__":
    main()
