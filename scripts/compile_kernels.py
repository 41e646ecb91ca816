"""Compile the numba kernels a first run needs, once, into numba's on-disk cache.

``make setup`` runs it after installing (about a minute on 2 cores), so that the test
workers and the first episodes load the kernels instead of each compiling them.

    python scripts/compile_kernels.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import crowdnav_env
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.vector import CrowdNavVectorEnv


def main() -> None:
    start = time.perf_counter()
    print("compiling kernels (first run only) ...", flush=True)
    for env_id in crowdnav_env.ENV_IDS:  # every scenario family, reset and a few steps
        env = gym.make(env_id)
        env.reset(seed=0)
        for _ in range(3):
            env.step(int(np.flatnonzero(env.unwrapped.action_masks())[0]))  # type: ignore[attr-defined]
    gym.make("CrowdNav-v0", scenario="upo").reset(seed=0)  # the UPO parser's triangles
    env = gym.make("CrowdNav-v0", observation="dict")  # the costmap
    env.reset(seed=0)
    env.step(0)
    env = gym.make("CrowdNav-v0")
    obs, _ = env.reset(seed=1)
    RRTStarExpert(env).predict(obs)  # the expert's planner and cost features
    for scenario in ("room", "circle_crossing", "corridor", "mixed"):  # batched crowds, resets
        vec = CrowdNavVectorEnv(2, scenario=scenario)
        vec.reset(seed=0)
        vec.step(np.zeros(2, dtype=np.int64))
    print(f"kernels compiled in {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
