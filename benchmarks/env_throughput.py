"""Env throughput: steps/s with random valid actions, one process, no rendering.

Prints, for each scenario family and number of people, the env's steps/s (resets included),
its ratio to gymnasium's CartPole-v1 measured in the same run, the time of a step alone and
of a reset, then the batched observation function's throughput (robot positions per second
for a batch of 10,000).

    python benchmarks/env_throughput.py [--steps 20000] [--humans 5 10 20 50] [--slots]

``--slots`` measures every case a second time with the candidate slots on
(``cost_to_go=True, predicted_gaps=True``), rows marked ``+slots``.
"""

from __future__ import annotations

import argparse
import platform

import gymnasium as gym

import crowdnav_env  # noqa: F401  (registers the ids)
from seqgail_algo.cli.throughput import batched_observation_rate, random_valid_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per measurement")
    parser.add_argument(
        "--humans",
        type=int,
        nargs="+",
        default=[5, 10, 20, 50],
        help="numbers of people to measure",
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=["circle_crossing", "room"],
        help="scenario families to measure",
    )
    parser.add_argument(
        "--slots", action="store_true", help="also measure with cost_to_go and predicted_gaps"
    )
    args = parser.parse_args()

    print(f"machine: {platform.machine()}, {platform.system()}, python {platform.python_version()}")
    cart = random_valid_steps(gym.make("CartPole-v1"), args.steps)["steps_per_s"]
    print(f"CartPole-v1: {cart:,.0f} steps/s")
    print(
        f"{'scenario':<16} {'people':>6} {'steps/s':>9} {'xCartPole':>9} {'step us':>8}"
        f" {'reset us':>9} {'episodes':>8}"
    )
    step_us = {}
    slot_options = ({}, {"cost_to_go": True, "predicted_gaps": True}) if args.slots else ({},)
    for scenario in args.scenarios:
        for n in args.humans:
            for options in slot_options:
                env = gym.make("CrowdNav-v0", scenario=scenario, n_humans=n, **options)
                r = random_valid_steps(env, args.steps)
                if not options:
                    step_us[(scenario, n)] = r["step_us"]
                name = scenario + ("+slots" if options else "")
                print(
                    f"{name:<16} {n:>6} {r['steps_per_s']:>9,.0f} "
                    f"{r['steps_per_s'] / cart:>9.3f} {r['step_us']:>8.1f} {r['reset_us']:>9.0f}"
                    f" {r['episodes']:>8}"
                )
    lo = args.humans[0]
    for scenario in args.scenarios:
        base = step_us[(scenario, lo)]
        ratios = ", ".join(
            f"{n}: {step_us[(scenario, n)] / base:.2f}x ({n / lo:.0f}x people)"
            for n in args.humans[1:]
        )
        if ratios:
            print(f"{scenario}: step time (resets excluded) relative to {lo} people: {ratios}")
    for scenario in args.scenarios:
        for n in sorted({args.humans[0], args.humans[-1]}):
            rate = batched_observation_rate("CrowdNav-v0", scenario=scenario, n_humans=n)
            print(f"batched observe, {scenario}, {n} people, batch 10,000: {rate:,.0f} positions/s")


if __name__ == "__main__":
    main()
