"""Crowd frames: the cost of simulating one frame of a scenario's crowd (a tape's chunks).

For each (family, people): ``--scenarios`` seeded scenarios, each crowd's tape extended to
``--frames`` frames (whole chunks, as the env does), the simulator's construction excluded.
Run it with another checkout on ``PYTHONPATH`` to compare two versions of the code.

    python benchmarks/crowd_frames.py [--frames 400] [--scenarios 40]
"""

from __future__ import annotations

import argparse
import platform
import time

from crowdnav_env.scenarios import HumanParams, make_scenario
from crowdnav_env.sim.crowd import CrowdSimulator
from crowdnav_env.sim.tape import CrowdTape

CASES = (("circle_crossing", 5), ("circle_crossing", 20), ("circle_crossing", 50), ("room", 5))


def us_per_frame(family: str, people: int, frames: int, scenarios: int) -> float:
    """Mean wall time of one crowd frame, us."""
    made = [make_scenario(family, i, HumanParams(n_humans=people)) for i in range(scenarios)]
    CrowdTape(CrowdSimulator(made[0], 0.25)).ensure(frames)  # warm-up (compiled code)
    total = 0.0
    for scenario in made:
        tape = CrowdTape(CrowdSimulator(scenario, 0.25))
        start = time.perf_counter()
        tape.ensure(frames)
        total += time.perf_counter() - start
    return total / (scenarios * frames) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--scenarios", type=int, default=40)
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {platform.system()}, python {platform.python_version()}")
    for family, people in CASES:
        us = us_per_frame(family, people, args.frames, args.scenarios)
        print(f"{family:<16}{people:>4} people  {us:7.2f} us per frame")


if __name__ == "__main__":
    main()
