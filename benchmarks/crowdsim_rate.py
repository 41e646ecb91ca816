"""CrowdSim's env-steps/s (vita-epfl CrowdNav's ``crowd_sim`` with Python-RVO2), for scale.

Not run in the project's venv: CrowdNav needs the old ``gym`` and ``rvo2``, built from their
sources. One env of CrowdNav's default ``env.config`` (circle crossing, ORCA people, an
invisible holonomic robot) takes random ``ActionXY`` moves at the robot's preferred speed,
reset ("test" phase) when an episode ends; CPU time, ``--repeats`` measurements of
``--seconds`` each, the median printed. Set-up (2026-12-24; the repositories as ``fetch``
stores them)::

    python3.11 -m venv venv && venv/bin/pip install cython numpy "gym==0.26.2" matplotlib
    git clone https://github.com/sybrenstuvel/Python-RVO2 rvo2 && cd rvo2
    # -O3: in setup.py, '-DCMAKE_CXX_FLAGS=-fPIC' -> '-DCMAKE_CXX_FLAGS=-fPIC -O3'
    ../venv/bin/python setup.py build_ext --inplace && cd ..
    git clone https://github.com/vita-epfl/CrowdNav crowdnav
    PYTHONPATH=rvo2:crowdnav venv/bin/python benchmarks/crowdsim_rate.py --humans 5

Compare with ``benchmarks/vector_env_floor.py`` (the project's envs, same machine, run
alternately).
"""

from __future__ import annotations

import argparse
import configparser
import os
import statistics
import time

import numpy as np


def rate(humans: int, seconds: float, config_path: str) -> float:
    """env-steps/s of one CrowdSim env with random holonomic moves."""
    from crowd_sim.envs.crowd_sim import CrowdSim
    from crowd_sim.envs.policy.linear import Linear
    from crowd_sim.envs.utils.action import ActionXY
    from crowd_sim.envs.utils.robot import Robot

    config = configparser.RawConfigParser()
    config.read(config_path)
    config.set("sim", "human_num", str(humans))
    env = CrowdSim()
    env.configure(config)
    robot = Robot(config, "robot")
    robot.set_policy(Linear())
    env.set_robot(robot)
    rng = np.random.default_rng(0)
    env.reset("test")
    n, start = 0, time.process_time()
    while (elapsed := time.process_time() - start) < seconds:
        angle = rng.uniform(0, 2 * np.pi)
        _, _, done, _ = env.step(ActionXY(np.cos(angle), np.sin(angle)))
        n += 1
        if done:
            env.reset("test")
    return n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 20])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    default_config = os.path.join("crowdnav", "crowd_nav", "configs", "env.config")
    parser.add_argument("--config", default=default_config)
    args = parser.parse_args()
    for humans in args.humans:
        rates = [rate(humans, args.seconds, args.config) for _ in range(args.repeats)]
        median = statistics.median(rates)
        print(f"CrowdSim circle_crossing {humans:>3} people {median:>9,.0f} env-steps/s")


if __name__ == "__main__":
    main()
