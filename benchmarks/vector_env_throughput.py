"""Vector env throughput: the batched CrowdNavVectorEnv against vectors of single envs.

One run, one process, random valid actions, resets included (timed after one horizon of
warm-up, so that resets come at their steady-state rate): env-steps/s of the batched
vector env at each N, of gymnasium's ``SyncVectorEnv`` and SB3's ``DummyVecEnv`` of
``gym.make`` envs, and of one env, for each scenario family and number of people; the cost
of a reset. Then the benchmark's PPO and MaskablePPO jobs (its ``PPO_SETTINGS``, ``n_envs``
envs, the room): ``learn`` on a ``DummyVecEnv`` of single envs with torch's distribution
checks (before issue 15) against the batched SB3 ``CrowdNavVecEnv`` without them (now).

Times are CPU seconds of this process (``time.process_time``), and every figure is the
median of ``--repeats`` measurements taken in turn (cell 1, cell 2, ..., cell 1, ...):
these machines are shared, and their speed drifts by a factor of up to 2 within minutes.

    python benchmarks/vector_env_throughput.py [--seconds 1.0] [--sizes 1 16 64 256]
        [--humans 5 20 50] [--scenarios circle_crossing room] [--repeats 3]
        [--ppo-steps 8192] [--n-envs 4]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.vector import CrowdNavVectorEnv

VECTOR_OF_SINGLES = 16  # envs in the SyncVectorEnv / DummyVecEnv of single envs


def valid_actions(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random allowed action per row (action 0 where none is allowed)."""
    return (rng.random(masks.shape) * masks).argmax(1)


WARM_UP_STEPS = 100  # calls of ``step`` before timing: one horizon, so that the envs'
# episodes no longer start together and resets come at their steady-state rate


def _rate(step: Callable[[], int], seconds: float) -> float:
    """env-steps/s of ``step`` (which returns the env-steps it made), run for ``seconds``
    of CPU time after WARM_UP_STEPS calls."""
    for _ in range(WARM_UP_STEPS):
        step()
    n, start = 0, time.process_time()
    while (elapsed := time.process_time() - start) < seconds:
        n += step()
    return n / elapsed


def batched_rate(options: dict, n: int, seconds: float) -> float:
    env = CrowdNavVectorEnv(n, max_episode_steps=100, **options)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(valid_actions(env.action_masks(), rng))
        return n

    return _rate(step, seconds)


def sync_rate(options: dict, n: int, seconds: float) -> float:
    env = gym.vector.SyncVectorEnv([lambda: gym.make("CrowdNav-v0", **options)] * n)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(valid_actions(np.stack(env.call("action_masks")), rng))
        return n

    return _rate(step, seconds)


def dummy_rate(options: dict, n: int, seconds: float) -> float:
    env = DummyVecEnv([lambda: gym.make("CrowdNav-v0", **options)] * n)
    env.seed(0)
    env.reset()
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(valid_actions(np.stack(env.env_method("action_masks")), rng))
        return n

    return _rate(step, seconds)


def single_rate(options: dict, seconds: float) -> float:
    env = gym.make("CrowdNav-v0", **options)
    env.reset(seed=0)
    base = env.unwrapped
    rng = np.random.default_rng(0)

    def step() -> int:
        a = int(valid_actions(base.action_masks()[None], rng)[0])  # type: ignore[attr-defined]
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
        return 1

    return _rate(step, seconds)


def reset_ms(options: dict, resets: int = 30, batched: bool = True) -> float:
    """ms per reset: per env of a batched reset of 64 envs, or of one env."""
    if not batched:
        env = gym.make("CrowdNav-v0", **options)
        env.reset(seed=0)
        start = time.process_time()
        for _ in range(resets):
            env.reset()
        return (time.process_time() - start) / resets * 1e3
    vec = CrowdNavVectorEnv(64, max_episode_steps=100, **options)
    vec.reset(seed=0)
    rounds = max(resets // 10, 1)
    start = time.process_time()
    for _ in range(rounds):
        vec.reset()
    return (time.process_time() - start) / rounds / 64 * 1e3


def ppo_seconds(algo: str, now: bool, steps: int, n_envs: int) -> float:
    """CPU seconds of the benchmark's ``algo`` job's ``learn(steps)`` (model construction
    excluded) in the room: ``now`` on the batched env without distribution checks, else on a
    ``DummyVecEnv`` of single envs with them (as before issue 15)."""
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from seqgail_algo.benchmark.methods import PPO_SETTINGS
    from seqgail_algo.common.distributions import unvalidated_distributions
    from seqgail_algo.common.vec_env import CrowdNavVecEnv

    env_id = "CrowdNav-v0"
    venv: Any = (
        CrowdNavVecEnv(env_id, n_envs=n_envs)
        if now
        else DummyVecEnv([lambda: gym.make(env_id)] * n_envs)
    )
    venv.seed(0)
    cls = MaskablePPO if algo == "MaskablePPO" else PPO
    model = cls("MlpPolicy", VecMonitor(venv), seed=0, device="cpu", **PPO_SETTINGS)
    checks = torch.distributions.Distribution._validate_args
    start = time.process_time()
    if now:
        with unvalidated_distributions():
            model.learn(total_timesteps=steps)
    else:
        torch.distributions.Distribution.set_default_validate_args(True)
        model.learn(total_timesteps=steps)
        torch.distributions.Distribution.set_default_validate_args(checks)
    return time.process_time() - start


def _medians(cells: list[Callable[[], float]], repeats: int) -> list[float]:
    """Each cell's median over ``repeats`` rounds, the cells measured in turn."""
    values: list[list[float]] = [[] for _ in cells]
    for _ in range(repeats):
        for out, cell in zip(values, cells, strict=True):
            out.append(cell())
    return [statistics.median(v) for v in values]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per measurement, s")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256])
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 20, 50])
    parser.add_argument("--scenarios", nargs="+", default=["circle_crossing", "room"])
    parser.add_argument("--repeats", type=int, default=3, help="measurements per figure")
    parser.add_argument(
        "--ppo-steps", type=int, default=8192, help="PPO / MaskablePPO timesteps (0: skip)"
    )
    parser.add_argument("--n-envs", type=int, default=4, help="envs of the PPO jobs")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {platform.system()}, python {platform.python_version()}")
    print(
        "env-steps/s, random valid actions, resets included, one process, CPU time, "
        f"median of {args.repeats}"
    )
    sizes = " ".join(f"{'N=' + str(n):>9}" for n in args.sizes)
    print(
        f"{'scenario':<16}{'people':>6}{'one env':>9}{'Sync16':>9}{'Dummy16':>9} {sizes}"
        f"{'x one':>7}{'x Sync':>7}{'reset ms':>9}{'batched':>8}"
    )
    sec = args.seconds
    for scenario in args.scenarios:
        for humans in args.humans:
            options = {"scenario": scenario, "n_humans": humans}
            cells: list[Callable[[], float]] = [
                partial(single_rate, options, sec),
                partial(sync_rate, options, VECTOR_OF_SINGLES, sec),
                partial(dummy_rate, options, VECTOR_OF_SINGLES, sec),
            ]
            cells += [partial(batched_rate, options, n, sec) for n in args.sizes]
            cells += [partial(reset_ms, options, batched=False), partial(reset_ms, options)]
            one, sync, dummy, *rest = _medians(cells, args.repeats)
            rates, (r_single, r_batched) = rest[: len(args.sizes)], rest[len(args.sizes) :]
            best = rates[args.sizes.index(64)] if 64 in args.sizes else max(rates)
            row = " ".join(f"{r:9.0f}" for r in rates)
            print(
                f"{scenario:<16}{humans:>6}{one:9.0f}{sync:9.0f}{dummy:9.0f} {row}"
                f"{best / one:7.1f}{best / sync:7.1f}{r_single:9.2f}{r_batched:8.2f}"
            )
    print("('x one', 'x Sync': the batched env at N=64 over one env / SyncVectorEnv of 16;")
    print(" 'reset ms': one env's reset; 'batched': per env of a 64-env vector reset)")
    if args.ppo_steps:
        print(
            f"\nbenchmark PPO jobs: learn({args.ppo_steps}) CPU s, room, {args.n_envs} envs, "
            f"median of {args.repeats}"
        )
        for now in (False, True):  # warm-up: torch's first passes, numba's cache loads
            ppo_seconds("MaskablePPO", now, 512, args.n_envs)
        for algo in ("PPO", "MaskablePPO"):
            before, after = _medians(
                [
                    partial(ppo_seconds, algo, False, args.ppo_steps, args.n_envs),
                    partial(ppo_seconds, algo, True, args.ppo_steps, args.n_envs),
                ],
                args.repeats,
            )
            print(
                f"{algo:<12} DummyVecEnv, checked {before:6.2f} s  CrowdNavVecEnv, "
                f"unchecked {after:6.2f} s  ({before / after:.2f}x)"
            )


if __name__ == "__main__":
    main()
