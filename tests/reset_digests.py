"""Digests of reset outputs (scenario, first tape frames, reset observation) per scenario seed.

``tests/data/reset_digests.json`` holds them as computed by the code before resets were
made cheaper (issue 15); ``tests/env/test_reset_identity.py`` recomputes and compares.
Regenerate only for an intended change of scenarios:
``PYTHONPATH=. python tests/reset_digests.py``.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
from typing import Any

import gymnasium as gym
import numpy as np

import crowdnav_env

PATH = pathlib.Path(__file__).parent / "data" / "reset_digests.json"
#: Seeds from every split (training, validation, test).
SEEDS = (*range(22), 999_999, 1_000_000, 1_000_017, 1_099_999, 2_000_000, 2_000_321, 2_099_999, 7)
N_FRAMES = 20
#: (name, env id, gym.make options): every registered id plus option paths the ids skip.
CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    *((i, i, {}) for i in crowdnav_env.ENV_IDS),
    ("room-groups-random", "CrowdNav-v0", {"randomize_attributes": True,
                                            "scenario_options": {"group_fraction": 0.5}}),
    ("room-big-dict", "CrowdNav-v0", {"n_humans": 12, "observation": "dict",
                                       "scenario_options": {"room_size": 16.0,
                                                            "n_furniture": (6, 12)}}),
    ("corridor-stop", "CrowdNav-Corridor-v0", {"on_goal": "stop", "randomize_attributes": True}),
)  # fmt: skip


def _sha(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def digests(env_id: str, options: dict[str, Any], seeds: tuple[int, ...] = SEEDS) -> dict:
    """``{seed: {"scenario", "tape", "obs"}}`` digests for an env made with ``options``."""
    env = gym.make(env_id, **options)
    out = {}
    for s in seeds:
        obs, info = env.reset(seed=s, options={"scenario_seed": s})
        base = env.unwrapped
        sc = base.scenario  # type: ignore[attr-defined]
        scen = _sha(
            np.frombuffer(info["scenario"].encode(), dtype=np.uint8),
            sc.bounds,
            sc.robot_start,
            sc.robot_goal,
            np.array([sc.robot_radius, sc.robot_speed]),
            *sc.obstacles,
            sc.static_map.seg_a,
            sc.static_map.seg_b,
            sc.human_starts,
            sc.human_waypoints,
            sc.human_radii,
            sc.human_speeds,
            np.frombuffer(sc.on_goal.encode(), dtype=np.uint8),
        )
        tape = base.world.tape  # type: ignore[attr-defined]
        pos, vel, head = tape.frames(np.arange(N_FRAMES))
        parts = obs.values() if isinstance(obs, dict) else (obs,)
        out[str(s)] = {
            "scenario": scen,
            "tape": _sha(pos, vel, head),
            "obs": _sha(*parts, base.action_masks()),  # type: ignore[attr-defined]
        }
    env.close()
    return out


def all_digests() -> dict:
    return {name: digests(env_id, opts) for name, env_id, opts in CASES}


if __name__ == "__main__":
    PATH.write_text(json.dumps(all_digests(), indent=0, sort_keys=True) + "\n")
    print(f"wrote {PATH} ({PATH.stat().st_size} bytes)")
