"""Why the hot paths are compiled: numba kernels vs the pure-numpy reference, in one run.

Times ``CrowdWorld.observe``, ``CrowdWorld.transition`` and ``CrowdWorld.costmap`` (the
``observation="dict"`` image, 40 x 40 cells) against
``tests/reference.py`` (the same computations as numpy array expressions) for a batch
of one (what ``env.step()`` needs) and a batch of 10,000 (Monte-Carlo rollouts), in the
room (furniture: 40 static segments) and the open crossing (4 segments), and prints ratios.

    python benchmarks/kernels_vs_numpy.py
"""

from __future__ import annotations

import platform
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np
from timing import per_call

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.env import unwrapped_crowdnav

# the numpy reference lives with the tests that check the kernels against it
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import reference


def main() -> None:
    print(f"machine: {platform.machine()}, python {platform.python_version()}")
    print(
        f"{'scenario':<16} {'batch':>6} {'function':<11} {'kernel us':>10} {'numpy us':>10}"
        f" {'ratio':>7}"
    )
    for scenario in ("room", "circle_crossing"):
        env = gym.make("CrowdNav-v0", scenario=scenario, n_humans=5, observation="dict")
        env.reset(seed=0)
        base = unwrapped_crowdnav(env)
        world = base.world
        world.tape.ensure(101)
        rng = np.random.default_rng(0)
        space = env.action_space
        assert isinstance(space, gym.spaces.Discrete)
        x0, y0, x1, y1 = base.scenario.bounds
        for batch in (1, 10_000):
            pos = rng.uniform([x0, y0], [x1, y1], size=(batch, 2))
            disp = rng.normal(0, 0.1, size=(batch, 2))
            steps = rng.integers(0, 100, size=batch)
            actions = rng.integers(0, int(space.n), size=batch)
            pairs: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {
                "observe": (
                    partial(world.observe, pos, disp, steps, validate=False),
                    partial(reference.observe, world, pos, disp, steps),
                ),
                "transition": (
                    partial(world.transition, pos, actions, steps, validate=False),
                    partial(reference.transition, world, pos, actions, steps),
                ),
                # At most 1,000 rows: numpy's (B, S, S, H, 2) temporary is 1.3 GB at 10,000.
                "costmap": (
                    partial(world.costmap, pos[:1_000], steps[:1_000]),
                    partial(reference.costmap, world, pos[:1_000], steps[:1_000]),
                ),
            }
            for name, (kern, ref) in pairs.items():
                k, r = per_call(kern), per_call(ref)
                rows = min(batch, 1_000) if name == "costmap" else batch
                print(
                    f"{scenario:<16} {rows:>6} {name:<11} {1e6 * k:>10.1f} {1e6 * r:>10.1f}"
                    f" {r / k:>6.1f}x"
                )


if __name__ == "__main__":
    main()
