"""The reproducibility contract of resets (docs/reproducibility.md).

- Across machines: scenarios, the crowd tape and the reset observation match the arrays
  stored in ``tests/data/reset_arrays.npz`` within the contract's tolerances (integers, masks
  and text exactly). Any change to a random draw, a scenario array, a tape frame or an
  observation shows here: they are far above the tolerances.
- Under another C maths library (glibc's SSE2 variants instead of its FMA ones, selected by
  ``GLIBC_TUNABLES``; a real second implementation of exp, atan2, sin and cos on the same
  machine) a whole 100-step horizon stays within the state tolerance.
- On one machine: a fresh interpreter gives the same arrays bit for bit.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from pymunk._chipmunk import ffi, lib
from reset_arrays import CASES, PATH, STATE_ATOL, all_arrays, mismatches, reset_arrays

from crowdnav_env.sim.chipmunk import CONTACT_SOLVER
from crowdnav_env.vector import CrowdNavVectorEnv

STORED = dict(np.load(PATH))
TESTS = Path(__file__).resolve().parents[1]


def _stored(name: str) -> dict[str, np.ndarray]:
    prefix = f"{name}/"
    return {k[len(prefix) :]: v for k, v in STORED.items() if k.startswith(prefix)}


@pytest.mark.parametrize(("name", "env_id", "options"), CASES, ids=[c[0] for c in CASES])
def test_reset_outputs_match_stored_arrays(name, env_id, options):
    bad = mismatches(reset_arrays(env_id, options), _stored(name))
    assert not bad, f"{len(bad)} fields break the contract: {bad}"


def _arrays_in_subprocess(tmp_path: Path, env: dict[str, str], frames: int) -> dict:
    out = tmp_path / "arrays.npz"
    code = (
        "import sys, numpy as np; from reset_arrays import all_arrays; "
        f"np.savez(sys.argv[1], **all_arrays(frames={frames}))"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(out)],
        env={**os.environ, "PYTHONPATH": str(TESTS), **env},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return dict(np.load(out))


def test_fresh_interpreter_is_bit_identical(tmp_path):
    theirs = _arrays_in_subprocess(tmp_path, {}, frames=100)
    ours = all_arrays(frames=100)
    assert theirs.keys() == ours.keys()
    differ = [k for k in ours if not np.array_equal(ours[k], theirs[k])]
    assert not differ, differ


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="GLIBC_TUNABLES selects glibc's x86-64 maths variants",
)
def test_other_maths_library_stays_within_the_state_tolerance(tmp_path):
    # Without FMA / AVX2, glibc's exp, atan2, sin and cos take their SSE2 code paths, whose
    # last bits differ from the FMA ones for about 1 in 1,000 arguments. (On a CPU without
    # FMA both sides take the same path and the arrays are equal.)
    other = _arrays_in_subprocess(
        tmp_path, {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"}, frames=100
    )
    ours = all_arrays(frames=100)
    bad = mismatches(other, ours)
    assert not bad, f"over 100 frames, beyond {STATE_ATOL:g}: {bad}"


@pytest.mark.skipif(CONTACT_SOLVER is None, reason="this pymunk has only the original solver")
def test_crowd_spaces_use_chipmunks_original_contact_solver():
    # pymunk's AVX2 solver orders contacts differently (measured: tapes 4.6e-5 m apart within
    # 60 frames); under SolverMode.AUTO it is chosen by CPU.
    env = gym.make("CrowdNav-DenseCrossing-v0")
    env.reset(seed=0)
    open_vec = CrowdNavVectorEnv(2, scenario="circle_crossing", n_humans=20)  # batched resets
    open_vec.reset(seed=0)
    room_vec = CrowdNavVectorEnv(2, scenario="room")  # one CrowdSpace an env
    room_vec.reset(seed=0)
    spaces = [
        env.unwrapped.world.tape.simulator.space.space,
        *open_vec.worlds.space.tolist(),
        *room_vec.worlds.space.tolist(),
    ]
    got = [lib.cpSpaceGetContactSolver(ffi.cast("cpSpace *", s)) for s in spaces]
    assert got == [lib.CP_CONTACT_SOLVER_BASELINE] * 5
