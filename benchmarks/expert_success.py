"""RRT* expert success rate per scenario family on test seeds, in parallel processes.

For each env id: ``--episodes`` episodes on the first test scenario seeds, the expert with
its default (pre-trained) weights and planner budget. Prints success / human collision /
obstacle collision / timeout rates, the planning time, and the failing seeds with the
expert's state at the end (whether its last plan reached the goal).

    python benchmarks/expert_success.py [--episodes 200] [--workers 2] [--ids ...]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import platform
import time

import numpy as np

DEFAULT_IDS = [
    "CrowdNav-CircleCrossing-v0",
    "CrowdNav-v0",
    "CrowdNav-SquareCrossing-v0",
    "CrowdNav-Corridor-v0",
    "CrowdNav-DenseCrossing-v0",
]


def run_chunk(args: tuple[str, list[int]]) -> list[dict]:
    """Run the expert on the given scenario seeds of one env id (in a worker process)."""
    import gymnasium as gym

    import crowdnav_env  # noqa: F401  (registers the ids)
    from crowdnav_env.planning import RRTStarExpert

    env_id, seeds = args
    env = gym.make(env_id)
    expert = RRTStarExpert(env)
    out = []
    for seed in seeds:
        obs, _ = env.reset(options={"scenario_seed": seed})
        expert.reset(env)
        plan_times = []
        while True:
            action, _ = expert.predict(obs)
            if expert.last_planning_time:
                plan_times.append(expert.last_planning_time)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        m = info["episode_metrics"]
        out.append(
            {
                "seed": seed,
                "outcome": "success" if m["success"] else (m["collision"] or "timeout"),
                "plan_times": plan_times,
                "last_plan_reached_goal": bool(
                    expert.plan is not None and expert.plan.reached_goal
                ),
                "steps": m["steps"],
            }
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ids", nargs="+", default=DEFAULT_IDS)
    args = parser.parse_args()
    import crowdnav_env

    print(
        f"machine: {platform.machine()}, python {platform.python_version()}, {args.workers} workers"
    )
    first = crowdnav_env.SPLITS["test"].start
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers) as pool:
        for env_id in args.ids:
            seeds = list(range(first, first + args.episodes))
            chunks = [(env_id, seeds[k :: args.workers]) for k in range(args.workers)]
            t0 = time.perf_counter()
            results = [r for part in pool.map(run_chunk, chunks) for r in part]
            wall = time.perf_counter() - t0
            outcomes = [r["outcome"] for r in results]
            rate = {
                k: outcomes.count(k) / len(outcomes)
                for k in ("success", "human", "obstacle", "timeout")
            }
            pt = np.concatenate([r["plan_times"] for r in results])
            print(
                f"{env_id:<28} success {rate['success']:.1%}  human {rate['human']:.1%}  "
                f"obstacle {rate['obstacle']:.1%}  timeout {rate['timeout']:.1%}  "
                f"plan median {1e3 * np.median(pt):.0f} ms  "
                f"{len(results) / wall:.2f} episodes/s"
            )
            for r in results:
                if r["outcome"] != "success":
                    print(
                        f"    seed {r['seed']}: {r['outcome']} after {r['steps']} steps, "
                        f"last plan reached the goal: {r['last_plan_reached_goal']}"
                    )


if __name__ == "__main__":
    main()
