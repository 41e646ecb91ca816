"""Vector env throughput: the batched CrowdNavVectorEnv against vectors of single envs.

One run, one process, random valid actions, resets included (timed after one horizon of
warm-up, so that resets come at their steady-state rate): env-steps/s of the batched
vector env at each N, of gymnasium's ``SyncVectorEnv`` and SB3's ``DummyVecEnv`` of
``gym.make`` envs, and of one env, for each scenario family and number of people; the cost
of a reset; then PPO and MaskablePPO wall time (``learn``) on a ``DummyVecEnv`` against the
batched SB3 ``CrowdNavVecEnv``.

    python benchmarks/vector_env_throughput.py [--seconds 1.0] [--sizes 1 16 64 256]
        [--humans 5 20 50] [--scenarios circle_crossing room] [--ppo-steps 4096]
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.vector import CrowdNavVectorEnv

VECTOR_OF_SINGLES = 16  # envs in the SyncVectorEnv / DummyVecEnv of single envs


def _valid(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random allowed action per row (action 0 where none is allowed)."""
    return (rng.random(masks.shape) * masks).argmax(1)


WARM_UP_STEPS = 100  # calls of ``step`` before timing: one horizon, so that the envs'
# episodes no longer start together and resets come at their steady-state rate


def _rate(step: Callable[[], int], seconds: float) -> float:
    """env-steps/s of ``step`` (which returns the env-steps it made), run for ``seconds``
    after WARM_UP_STEPS calls."""
    for _ in range(WARM_UP_STEPS):
        step()
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        n += step()
    return n / elapsed


def batched_rate(options: dict, n: int, seconds: float) -> float:
    env = CrowdNavVectorEnv(n, max_episode_steps=100, **options)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(_valid(env.action_masks(), rng))
        return n

    return _rate(step, seconds)


def sync_rate(options: dict, n: int, seconds: float) -> float:
    env = gym.vector.SyncVectorEnv([lambda: gym.make("CrowdNav-v0", **options)] * n)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(_valid(np.stack(env.call("action_masks")), rng))
        return n

    return _rate(step, seconds)


def dummy_rate(options: dict, n: int, seconds: float) -> float:
    env = DummyVecEnv([lambda: gym.make("CrowdNav-v0", **options)] * n)
    env.seed(0)
    env.reset()
    rng = np.random.default_rng(0)

    def step() -> int:
        env.step(_valid(np.stack(env.env_method("action_masks")), rng))
        return n

    return _rate(step, seconds)


def single_rate(options: dict, seconds: float) -> float:
    env = gym.make("CrowdNav-v0", **options)
    env.reset(seed=0)
    base = env.unwrapped
    rng = np.random.default_rng(0)

    def step() -> int:
        a = int(_valid(base.action_masks()[None], rng)[0])  # type: ignore[attr-defined]
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
        return 1

    return _rate(step, seconds)


def reset_ms(options: dict, resets: int = 30) -> tuple[float, float]:
    """ms per reset of one env and per env of a batched reset of 64 envs."""
    env = gym.make("CrowdNav-v0", **options)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(resets):
        env.reset()
    single = (time.perf_counter() - start) / resets * 1e3
    vec = CrowdNavVectorEnv(64, max_episode_steps=100, **options)
    vec.reset(seed=0)
    start = time.perf_counter()
    for _ in range(max(resets // 10, 1)):
        vec.reset()
    batched = (time.perf_counter() - start) / max(resets // 10, 1) / 64 * 1e3
    return single, batched


def ppo_seconds(algo: str, batched: bool, steps: int, n_envs: int = 8) -> float:
    """Wall time of ``learn(steps)`` (model construction excluded) on the crossing."""
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    from seqgail_algo.common.vec_env import CrowdNavVecEnv

    env_id = "CrowdNav-CircleCrossing-v0"
    venv = (
        CrowdNavVecEnv(env_id, n_envs=n_envs)
        if batched
        else DummyVecEnv([lambda: gym.make(env_id)] * n_envs)
    )
    cls = MaskablePPO if algo == "MaskablePPO" else PPO
    model = cls("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per measurement, s")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256])
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 20, 50])
    parser.add_argument("--scenarios", nargs="+", default=["circle_crossing", "room"])
    parser.add_argument(
        "--ppo-steps", type=int, default=4096, help="PPO / MaskablePPO timesteps (0: skip)"
    )
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {platform.system()}, python {platform.python_version()}")
    print("env-steps/s, random valid actions, resets included, one process")
    sizes = " ".join(f"{'N=' + str(n):>9}" for n in args.sizes)
    print(
        f"{'scenario':<16}{'people':>6}{'one env':>9}{'Sync16':>9}{'Dummy16':>9} {sizes}"
        f"{'x one':>7}{'x Sync':>7}{'reset ms':>9}{'batched':>8}"
    )
    for scenario in args.scenarios:
        for humans in args.humans:
            options = {"scenario": scenario, "n_humans": humans}
            one = single_rate(options, args.seconds)
            sync = sync_rate(options, VECTOR_OF_SINGLES, args.seconds)
            dummy = dummy_rate(options, VECTOR_OF_SINGLES, args.seconds)
            rates = [batched_rate(options, n, args.seconds) for n in args.sizes]
            best = rates[args.sizes.index(64)] if 64 in args.sizes else max(rates)
            r_single, r_batched = reset_ms(options)
            cells = " ".join(f"{r:9.0f}" for r in rates)
            print(
                f"{scenario:<16}{humans:>6}{one:9.0f}{sync:9.0f}{dummy:9.0f} {cells}"
                f"{best / one:7.1f}{best / sync:7.1f}{r_single:9.2f}{r_batched:8.2f}"
            )
    print("('x one', 'x Sync': the batched env at N=64 over one env / SyncVectorEnv of 16;")
    print(" 'reset ms': one env's reset; 'batched': per env of a 64-env vector reset)")
    if args.ppo_steps:
        print(f"\nlearn({args.ppo_steps}) wall time, circle crossing, 8 envs, n_steps=256")
        ppo_seconds("PPO", False, 256)  # warm-up: torch's first passes
        for algo in ("PPO", "MaskablePPO"):
            before = ppo_seconds(algo, False, args.ppo_steps)
            after = ppo_seconds(algo, True, args.ppo_steps)
            print(
                f"{algo:<12} DummyVecEnv {before:6.2f} s  CrowdNavVecEnv {after:6.2f} s"
                f"  ({before / after:.2f}x)"
            )


if __name__ == "__main__":
    main()
