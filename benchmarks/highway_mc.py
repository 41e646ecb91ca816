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

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.datasets import generate_demonstrations
from seqgail_algo import SeqGAIL
from seqgail_algo.seqgail.policies import sample_actions
from seqgail_algo.seqgail.rollouts import CopyRollouts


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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=4, help="generated paths")
    p.add_argument("--n", type=int, default=2, help="completions per prefix (N)")
    p.add_argument("--demos", type=int, default=8, help="IDM expert demonstrations")
    p.add_argument("--repeats", type=int, default=60, help="calls per unit cost")
    p.add_argument("--workers", type=int, default=2, help="processes of the parallel run")
    args = p.parse_args()
    th.set_num_threads(1)
    with tempfile.TemporaryDirectory() as root:
        path = generate_demonstrations(
            env_id="highway-fast-v0",
            policy="highway-idm",
            episodes=args.demos,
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
    engine = data.engine
    assert isinstance(engine, CopyRollouts)  # the generic engine
    engine.env = _Timed(engine.env)  # copied into every snapshot
    index = np.arange(args.batch) % len(data.train)
    t0 = time.perf_counter()
    paths = engine.generate(model.policy, model.discriminator, index, generator=_gen())
    gen_s = time.perf_counter() - t0
    gen_steps = int(paths.lengths.sum())
    t0 = time.perf_counter()
    engine.generate(model.policy, model.discriminator, index, generator=_gen(), trace=False)
    bare_s = time.perf_counter() - t0
    _Timed.seconds = 0.0
    t0 = time.perf_counter()
    scored = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, args.n, generator=_gen()
    )
    mc_s = time.perf_counter() - t0
    step_total = _Timed.seconds
    mc_steps = int(scored.mc_steps)
    engine.workers = args.workers
    t0 = time.perf_counter()
    parallel = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, args.n, generator=_gen()
    )
    par_s = time.perf_counter() - t0
    engine.workers = 1
    same = bool(th.equal(parallel.rewards, scored.rewards))
    completions = int(paths.lengths.sum()) * args.n  # one set of N per prefix (incl. the last)

    # Unit costs on a snapshot of the first generated path, half-way.
    snap = paths.trace.snapshots[0][len(paths.trace.snapshots[0]) // 2]
    copy_s = _per_call(lambda: copy.deepcopy(snap), args.repeats)
    obs = paths.observations[0, :1]
    g_state = model.rollout_policy.core.initial_state(1)
    d_state = model.discriminator.core.initial_state(1)

    def nets() -> None:
        with th.no_grad():
            logits, _ = model.rollout_policy.step_logits(obs, g_state, None)
            model.discriminator.step(obs, sample_actions(logits, False, None), d_state)

    nets_s = _per_call(nets, args.repeats)
    print(f"machine: {platform.machine()}, {platform.python_version()}, torch 1 thread")
    print(
        f"generation: {args.batch} paths, {gen_steps} steps, {gen_s:.1f} s "
        f"({1000 * gen_s / gen_steps:.1f} ms a step, a snapshot copied before each); "
        f"without snapshots {bare_s:.1f} s ({1000 * bare_s / gen_steps:.1f} ms a step)"
    )
    print(
        f"completions: N = {args.n}, {completions} completions, {mc_steps} steps, {mc_s:.1f} s "
        f"({1000 * mc_s / mc_steps:.1f} ms a completion step; "
        f"{mc_s / args.batch:.1f} s a path, {mc_steps / args.batch:.0f} steps a path)"
    )
    print(
        f"env.step inside the completions: {1000 * step_total / mc_steps:.2f} ms a step; "
        f"apart: deepcopy {1000 * copy_s:.2f} ms, generator + discriminator step "
        f"{1000 * nets_s:.2f} ms"
    )
    parts = {
        "env.step (timed inside)": step_total,
        "deepcopy (one per completion)": completions * copy_s,
        "LSTM steps": mc_steps * nets_s,
    }
    for name, s in parts.items():
        print(f"  {name:<30} ~{s:6.1f} s  {100 * s / mc_s:5.1f}% of the completions")
    rest = mc_s - sum(parts.values())
    print(f"  {'the rest (Python, bookkeeping)':<30} ~{rest:6.1f} s  {100 * rest / mc_s:5.1f}%")
    print(
        f"completions in {args.workers} processes: {par_s:.1f} s, {mc_s / par_s:.2f}x the "
        f"one-process time (process start and pickling included); same rewards: {same}"
    )


if __name__ == "__main__":
    main()
