"""Scenario generation: microseconds per ``make_scenario`` call, per family and crowd size.

The best of several passes over the same seeds (the machines are shared: the best pass is
the least disturbed). Each family's scenarios are generated once before timing (compiled
kernels load from their caches).

    python benchmarks/scenario_generation.py [--seeds 200] [--passes 7]
        [--families circle_crossing square_crossing corridor room] [--humans 5 20 50]
"""

from __future__ import annotations

import argparse
import platform
import time

from crowdnav_env.scenarios import HumanParams, make_scenario


def per_scenario_us(family: str, n_humans: int, seeds: int, passes: int) -> float:
    """Best pass's mean time of one scenario, us."""
    params = HumanParams(n_humans=n_humans)
    for s in range(min(seeds, 50)):
        make_scenario(family, s, params)
    best = float("inf")
    for _ in range(passes):
        start = time.perf_counter()
        for s in range(seeds):
            make_scenario(family, s, params)
        best = min(best, (time.perf_counter() - start) / seeds)
    return best * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=200, help="scenario seeds per pass")
    p.add_argument("--passes", type=int, default=7, help="passes (the best is kept)")
    p.add_argument(
        "--families",
        nargs="+",
        default=["circle_crossing", "square_crossing", "corridor", "room"],
    )
    p.add_argument("--humans", type=int, nargs="+", default=[5, 20, 50])
    args = p.parse_args()
    print(f"{'family':<18}" + "".join(f"{n:>10} people" for n in args.humans) + "  (us/scenario)")
    for family in args.families:
        row = [per_scenario_us(family, n, args.seeds, args.passes) for n in args.humans]
        print(f"{family:<18}" + "".join(f"{v:>17.1f}" for v in row), flush=True)
    print(f"machine: {platform.machine()}, Python {platform.python_version()}")


if __name__ == "__main__":
    main()
