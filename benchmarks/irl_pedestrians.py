"""Fit the cost weights to the simulator's own pedestrians (feature-count matching).

Each pedestrian's next 6 s in a room scenario (training seeds) is a demonstration, walked in
the snapshot of the others; the fit starts from the shipped weights and prints every
iteration's weights and the planned vs demonstrated mean feature counts.

    python benchmarks/irl_pedestrians.py [--scenarios 6] [--iterations 6]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from crowdnav_env.features import DEFAULT_WEIGHTS
from crowdnav_env.planning import RRTStarConfig, fit_weights, pedestrian_demonstrations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=6)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--samples", type=int, default=600, help="planner samples per plan")
    args = parser.parse_args()
    demos = pedestrian_demonstrations("room", range(args.scenarios))
    t0 = time.perf_counter()
    res = fit_weights(
        demos, DEFAULT_WEIGHTS, args.iterations, config=RRTStarConfig(n_samples=args.samples)
    )
    print(
        f"{len(demos)} pedestrian demonstrations from {args.scenarios} room scenarios, "
        f"{time.perf_counter() - t0:.0f} s"
    )
    print("iteration  weights (goal, people, obstacles)  planned F  demonstrated F  mismatch")
    for h in res.history:
        print(
            f"{h['iteration']:>9}  {np.round(h['weights'], 3)}  {np.round(h['plan_counts'], 3)}"
            f"  {np.round(h['demo_counts'], 3)}  {h['mismatch']:.3f}"
        )
    print(f"best weights: {np.round(res.weights, 3)}")


if __name__ == "__main__":
    main()
