"""``crowdnav quickstart``: a rendered episode, reference policies evaluated, env throughput."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import crowdnav_env
from crowdnav_env.episodes import run_episode
from seqgail_algo.cli.render import _make_policy, render_episode


def quickstart(args: argparse.Namespace) -> None:
    """``crowdnav quickstart``: a rendered episode, a small evaluation and env throughput."""
    from seqgail_algo.cli.throughput import batched_observation_rate, random_valid_steps

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    ns = argparse.Namespace(
        policy="goal-seeking",
        scenario=args.scenario,
        n_humans=args.n_humans,
        seed=args.seed,
        out=str(out / "episode.gif"),
        figure=str(out / "episode.png"),
        robot_visible=False,
        shield=False,
    )
    render_episode(ns)

    print(
        f"\nThe RRT* expert ({args.expert_episodes} test scenarios per id) and two reference "
        f"policies ({args.episodes}):"
    )
    test = crowdnav_env.SPLITS["test"]
    rows = []
    for env_id in ("CrowdNav-CircleCrossing-v0", "CrowdNav-v0", "CrowdNav-Corridor-v0"):
        env = gym.make(env_id)
        for name in ("expert", "goal-seeking", "straight"):
            policy = _make_policy(name, env, 0)
            n = args.expert_episodes if name == "expert" else args.episodes
            recs = [run_episode(env, policy, scenario_seed=test.start + i) for i in range(n)]
            row: dict[str, str | float] = {"env": env_id, "policy": name}
            for key in ("success", "collision", "timeout"):
                row[key] = float(np.mean([bool(r.metrics[key]) for r in recs]))
            rows.append(row)
            print(
                f"  {env_id:<28} {name:<13} success {rows[-1]['success']:.0%}  "
                f"collision {rows[-1]['collision']:.0%}  timeout {rows[-1]['timeout']:.0%}"
            )

    print(f"\nThroughput ({args.steps} random valid steps per row, one process):")
    cart = random_valid_steps(gym.make("CartPole-v1"), args.steps)["steps_per_s"]
    perf = {"CartPole-v1": cart}
    for n in (5, 20):
        r = random_valid_steps(gym.make("CrowdNav-CircleCrossing-v0", n_humans=n), args.steps)
        perf[f"circle_crossing_{n}"] = r["steps_per_s"]
        print(
            f"  circle_crossing, {n:>2} people: {r['steps_per_s']:>8,.0f} steps/s "
            f"({r['steps_per_s'] / cart:.2f}x CartPole-v1 at {cart:,.0f})"
        )
    rate = batched_observation_rate("CrowdNav-v0", batch=10_000)
    perf["batched_observe_room_5"] = rate
    print(f"  batched observe (room, 5 people, batch 10,000): {rate:,.0f} positions/s")
    (out / "summary.json").write_text(json.dumps({"reference": rows, "throughput": perf}, indent=2))
    print(
        f"\nwrote {out}/episode.gif, episode.png, summary.json "
        f"in {time.perf_counter() - started:.0f} s"
    )


def _add_world(p: argparse.ArgumentParser) -> None:
    """--scenario, --n-humans and --seed."""
    p.add_argument(
        "--scenario",
        default="room",
        choices=sorted(crowdnav_env.SCENARIOS),
        help="scenario family (default: room)",
    )
    p.add_argument("--n-humans", type=int, default=5, help="number of people (0..50)")
    p.add_argument(
        "--seed",
        type=int,
        default=crowdnav_env.SPLITS["test"].start,
        help="scenario seed (default: the first test seed)",
    )


def add_quickstart_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav quickstart`` command."""
    q = sub.add_parser(
        "quickstart", help="render an episode, evaluate reference policies, measure throughput"
    )
    _add_world(q)
    q.add_argument("--out", default="results/quickstart", help="output folder")
    q.add_argument(
        "--episodes", type=int, default=50, help="test scenarios per env id, reference policies"
    )
    q.add_argument(
        "--expert-episodes", type=int, default=10, help="test scenarios per env id, the expert"
    )
    q.add_argument("--steps", type=int, default=10_000, help="env steps per throughput row")
    q.set_defaults(func=quickstart)
