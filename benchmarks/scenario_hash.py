"""A digest of generated scenarios, to check that a change to the generators keeps them bit
for bit: every array of every ``make_scenario`` result (people, waypoints, radii, speeds,
robot start and goal, obstacles) and every generation error's message, for 5 families x
0/5/20/50 people x 2 attribute modes x ``--seeds`` seeds. Run it before and after a change
and compare the lines.

    python benchmarks/scenario_hash.py [--seeds 200]
"""

from __future__ import annotations

import argparse
import hashlib

import numpy as np

from crowdnav_env.scenarios import HumanParams, ScenarioGenerationError, make_scenario

FAMILIES = ("circle_crossing", "square_crossing", "corridor", "room", "mixed")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=200, help="scenario seeds per setting")
    args = p.parse_args()
    total, count, errors = hashlib.sha256(), 0, 0
    for family in FAMILIES:
        digest = hashlib.sha256()
        for n in (0, 5, 20, 50):
            for randomize in (False, True):
                params = HumanParams(n_humans=n, randomize_attributes=randomize)
                for seed in range(args.seeds):
                    try:
                        sc = make_scenario(family, seed, params)
                    except ScenarioGenerationError as e:
                        digest.update(str(e).encode())
                        errors += 1
                        continue
                    arrays = (
                        sc.human_starts,
                        sc.human_waypoints,
                        sc.human_radii,
                        sc.human_speeds,
                        sc.robot_start,
                        sc.robot_goal,
                        *sc.obstacles,
                    )
                    for a in arrays:
                        digest.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
                    count += 1
        print(family, digest.hexdigest()[:16], flush=True)
        total.update(digest.digest())
    print("all", total.hexdigest()[:16], count, "scenarios", errors, "errors")


if __name__ == "__main__":
    main()
