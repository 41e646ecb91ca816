"""The highway-env experts against simple drivers, on held-out seeds: crash rate, mean speed,
lane changes per episode, return (mean ± SE) and CPU time per step (env and expert).

Rows: ``idm`` (highway-env's IDM + MOBIL as meta-actions), ``lookahead-H`` (each available
action tried on env copies for H steps, then IDM), ``idle`` (keeps its lane and speed) and
``random`` (uniform over the available meta-actions). Needs the ``highway`` extra.

    python benchmarks/highway_experts.py [--env highway-fast-v0] [--episodes 50]
        [--seed-start 1000000] [--horizons 2 3] [--rows idm lookahead idle random]

Tune on validation seeds (the default 1,000,000..); report on test seeds (2,000,000..).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from crowdnav_highway import IDMExpert, LookaheadExpert, play_episode, summarize
from crowdnav_highway.expert import meta_actions


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="highway-fast-v0")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed-start", type=int, default=1_000_000)
    p.add_argument("--horizons", type=int, nargs="+", default=[2, 3])
    p.add_argument("--rows", nargs="+", default=["idm", "lookahead", "idle", "random"])
    args = p.parse_args()
    env = gym.make(args.env)
    seeds = range(args.seed_start, args.seed_start + args.episodes)
    rng = np.random.default_rng(0)

    def random_act(e: gym.Env, obs: object) -> int:
        return int(rng.choice(meta_actions(e).get_available_actions()))

    rows: list[tuple[str, IDMExpert | LookaheadExpert | None]] = []
    for row in args.rows:
        if row == "idm":
            rows.append(("idm", IDMExpert()))
        elif row == "lookahead":
            rows += [(f"lookahead-{h}", LookaheadExpert(horizon=h)) for h in args.horizons]
        elif row in ("idle", "random"):
            rows.append((row, None))
        else:
            raise SystemExit(f"unknown row {row!r}: idm, lookahead, idle, random")
    print(f"{args.env}, seeds {seeds.start}..{seeds.stop - 1}")
    header = "row", "crash", "speed m/s", "lane changes", "return", "ms CPU / step (env + expert)"
    print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
    for name, expert in rows:
        start = time.process_time()
        if expert is None:
            act = random_act if name == "random" else (lambda e, o: 1)
            stats = [play_episode(env, act, s) for s in seeds]
        else:
            stats = [play_episode(env, expert.act, s, on_reset=expert.reset) for s in seeds]
        cpu = time.process_time() - start
        f = summarize(stats)
        per = 1e3 * cpu / max(1.0, f["steps"] * f["episodes"])
        print(
            f"| {name} | {f['crash_rate']:.2f} | {f['mean_speed']:.1f} | "
            f"{f['lane_changes']:.1f} | {f['return']:.2f} ± {f['return_se']:.2f} | {per:.1f} |"
        )


if __name__ == "__main__":
    main()
