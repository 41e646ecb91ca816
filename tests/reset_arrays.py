"""Reset outputs (scenario arrays, the first tape frames, the reset observation and mask) per
scenario seed, as stored arrays: the cross-machine half of the reproducibility contract.

``tests/data/reset_arrays.npz`` holds them as computed by this code; ``tests/env/
test_reset_identity.py`` recomputes them and compares within the contract's tolerances
(bit-identity is the same-machine half, tested in a fresh process there and in
``tests/env/test_envs.py``). Regenerate only for an intended change of scenarios or crowds:
``PYTHONPATH=tests python tests/reset_arrays.py`` (or ``python -m reset_arrays OUT.npz`` to
write elsewhere).
"""

from __future__ import annotations

import pathlib
import sys
from typing import Any

import gymnasium as gym
import numpy as np

import crowdnav_env

PATH = pathlib.Path(__file__).parent / "data" / "reset_arrays.npz"
#: Seeds from every split (training, validation, test).
SEEDS = (0, 2, 9, 999_999, 1_000_017, 2_000_000, 2_099_999)
N_FRAMES = 10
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

#: The contract across machines (docs/reproducibility.md): float64 world state (metres,
#: m/s, rad) within this absolute tolerance over a whole episode; measured between glibc's
#: FMA and SSE2 maths, 6.7e-16 over these 10 frames and 6.1e-11 over 100.
STATE_ATOL = 1e-9
#: Observations are float32 views of that state: equal up to float32 rounding of it.
OBS_ATOL = 1e-5


def reset_arrays(
    env_id: str, options: dict[str, Any], seeds: tuple[int, ...] = SEEDS, frames: int = N_FRAMES
) -> dict[str, np.ndarray]:
    """``{"<seed>/<field>": array}`` of an env made with ``options``: the scenario's arrays
    (``scenario/...``), the tape's first ``frames`` frames (``tape/...``) and the reset
    observation and action mask (``obs/...``)."""
    env = gym.make(env_id, **options)
    out: dict[str, np.ndarray] = {}
    for s in seeds:
        obs, info = env.reset(seed=s, options={"scenario_seed": s})
        base: Any = env.unwrapped
        sc = base.scenario
        fields = {
            "scenario/info": np.frombuffer(info["scenario"].encode(), dtype=np.uint8),
            "scenario/bounds": np.asarray(sc.bounds),
            "scenario/robot": np.array([*sc.robot_start, *sc.robot_goal, sc.robot_radius,
                                        sc.robot_speed]),
            "scenario/obstacles": np.concatenate([np.ravel(o) for o in sc.obstacles] or [[]]),
            "scenario/obstacle_sizes": np.array([np.size(o) for o in sc.obstacles]),
            "scenario/seg_a": sc.static_map.seg_a,
            "scenario/seg_b": sc.static_map.seg_b,
            "scenario/human_starts": np.asarray(sc.human_starts),
            "scenario/human_waypoints": np.asarray(sc.human_waypoints),
            "scenario/human_radii": np.asarray(sc.human_radii),
            "scenario/human_speeds": np.asarray(sc.human_speeds),
            "scenario/on_goal": np.frombuffer(sc.on_goal.encode(), dtype=np.uint8),
        }  # fmt: skip
        pos, vel, head = base.world.tape.frames(np.arange(frames))
        fields.update({"tape/position": pos, "tape/velocity": vel, "tape/heading": head})
        parts = obs if isinstance(obs, dict) else {"flat": obs}
        fields.update({f"obs/{k}": np.asarray(v) for k, v in parts.items()})
        fields["obs/mask"] = base.action_masks()
        out.update({f"{s}/{k}": v for k, v in fields.items()})
    env.close()
    return out


def all_arrays(frames: int = N_FRAMES) -> dict[str, np.ndarray]:
    """:func:`reset_arrays` of every case, keyed ``"<case>/<seed>/<field>"``."""
    return {
        f"{name}/{k}": v
        for name, env_id, opts in CASES
        for k, v in reset_arrays(env_id, opts, frames=frames).items()
    }


def mismatches(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> dict[str, str]:
    """The fields of ``got`` that break the contract against ``want``, with why: integer,
    boolean and text fields (and every shape) exactly; float64 within :data:`STATE_ATOL`;
    float32 (observations) within :data:`OBS_ATOL`."""
    bad = {}
    for k in sorted(set(got) | set(want)):
        if k not in got or k not in want:
            bad[k] = "missing on one side"
            continue
        a, b = np.asarray(got[k]), np.asarray(want[k])
        if a.dtype != b.dtype or a.shape != b.shape:
            bad[k] = f"{a.dtype}{a.shape} != {b.dtype}{b.shape}"
        elif a.dtype.kind == "f":
            atol = OBS_ATOL if a.dtype == np.float32 else STATE_ATOL
            err = float(np.max(np.abs(a.astype(np.float64) - b), initial=0.0))
            if not err <= atol:  # also NaN
                bad[k] = f"max |difference| {err:.3g} > {atol:g}"
        elif not np.array_equal(a, b):
            bad[k] = f"{int(np.sum(a != b))} of {a.size} elements differ"
    return bad


if __name__ == "__main__":
    path = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else PATH
    np.savez_compressed(path, **all_arrays())
    print(f"wrote {path} ({path.stat().st_size} bytes)")
