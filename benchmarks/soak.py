"""Soak test: many random valid steps in one env, watching memory and non-finite values.

Steps ``CrowdNav-v0`` (default options) with random actions among the allowed ones
(``action_masks()``), resetting when an episode ends, and checks every observation and
reward for NaN / inf (it stops at the first). Every ``--every`` steps it prints the resident
set size (``VmRSS`` of ``/proc/self/status``; the peak from ``resource`` elsewhere), then
whether the RSS levelled off: its growth over the second half of the run, against the first.
With ``--num-envs N`` it soaks the batched vector env instead (``make_vec``, its autoresets:
the open families build and free their chipmunk spaces themselves), counting env-steps.

    python benchmarks/soak.py [--steps 1000000] [--every 100000] [--env CrowdNav-v0]
        [--num-envs 1]
"""

from __future__ import annotations

import argparse
import resource
import sys
import time

import gymnasium as gym
import numpy as np

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.env import unwrapped_crowdnav


def rss_mb() -> float:
    """This process's resident set size, MB (the peak where /proc is missing)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024 if sys.platform == "darwin" else 1024)


def soak(env_id: str, steps: int, every: int, seed: int = 0) -> list[tuple[int, float]]:
    """Run ``steps`` random valid steps; the (steps, RSS MB) checkpoints. Raises
    ``RuntimeError`` at the first non-finite observation or reward."""
    env = gym.make(env_id)
    base = unwrapped_crowdnav(env)
    space = base.action_space
    assert isinstance(space, gym.spaces.Discrete)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    episodes, started = 1, time.perf_counter()
    checkpoints = [(0, rss_mb())]
    print(f"{'steps':>9} {'episodes':>8} {'RSS MB':>8} {'steps/s':>8}")
    print(f"{0:>9} {0:>8} {checkpoints[0][1]:>8.1f} {'':>8}")
    for t in range(1, steps + 1):
        allowed = np.flatnonzero(base.action_masks())
        action = int(rng.choice(allowed)) if len(allowed) else int(space.n) - 1
        obs, reward, terminated, truncated, _ = env.step(action)
        if not (np.all(np.isfinite(obs)) and np.isfinite(float(reward))):
            raise RuntimeError(f"step {t} (episode {episodes}): non-finite observation or reward")
        if terminated or truncated:
            obs, _ = env.reset()
            if not np.all(np.isfinite(obs)):
                raise RuntimeError(f"reset after step {t}: non-finite observation")
            episodes += 1
        if t % every == 0 or t == steps:
            checkpoints.append((t, rss_mb()))
            rate = t / (time.perf_counter() - started)
            print(f"{t:>9} {episodes:>8} {checkpoints[-1][1]:>8.1f} {rate:>8,.0f}", flush=True)
    env.close()
    return checkpoints


def soak_vector(
    env_id: str, num_envs: int, steps: int, every: int, seed: int = 0
) -> list[tuple[int, float]]:
    """:func:`soak` of a ``num_envs`` vector env: ``steps`` env-steps in all, the RSS every
    ``every`` env-steps (rounded to whole vector steps)."""
    from crowdnav_env.vector import make_vec

    env = make_vec(env_id, num_envs=num_envs)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    episodes, done, started = 0, 0, time.perf_counter()
    checkpoints = [(0, rss_mb())]
    print(f"{'steps':>9} {'episodes':>8} {'RSS MB':>8} {'steps/s':>8}")
    print(f"{0:>9} {0:>8} {checkpoints[0][1]:>8.1f} {'':>8}")
    next_report = every
    while done < steps:
        masks = env.action_masks()
        obs, reward, terminated, truncated, _ = env.step(
            (rng.random(masks.shape) * masks).argmax(1)
        )
        done += num_envs
        episodes += int((terminated | truncated).sum())
        if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))):
            raise RuntimeError(f"env-step {done}: non-finite observation or reward")
        if done >= next_report or done >= steps:
            next_report += every
            checkpoints.append((done, rss_mb()))
            rate = done / (time.perf_counter() - started)
            print(f"{done:>9} {episodes:>8} {checkpoints[-1][1]:>8.1f} {rate:>8,.0f}", flush=True)
    env.close()
    return checkpoints


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000, help="env steps in all")
    parser.add_argument("--every", type=int, default=100_000, help="steps between RSS reports")
    parser.add_argument("--env", default="CrowdNav-v0", help="env id")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and the actions")
    parser.add_argument("--num-envs", type=int, default=1, help="> 1: soak the vector env")
    args = parser.parse_args()
    if args.steps < 1 or args.every < 1 or args.num_envs < 1:
        parser.error("--steps, --every and --num-envs must be >= 1")
    if args.num_envs > 1:
        points = soak_vector(args.env, args.num_envs, args.steps, args.every, args.seed)
    else:
        points = soak(args.env, args.steps, args.every, args.seed)
    mid = points[len(points) // 2]
    first, second = mid[1] - points[1][1], points[-1][1] - mid[1]
    print(
        f"no NaN or inf in {args.steps} steps; RSS growth after the first report: "
        f"{first:+.1f} MB up to step {mid[0]}, {second:+.1f} MB from there to step {points[-1][0]}"
    )


if __name__ == "__main__":
    main()
