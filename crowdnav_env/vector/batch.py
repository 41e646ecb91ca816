"""The worlds of a vector env packed into padded arrays for the many-world kernels.

Each env keeps its own :class:`~crowdnav_env.sim.crowd.CrowdSimulator` and
:class:`~crowdnav_env.sim.tape.CrowdTape` (the same objects a single env builds, so the
crowd is the same bit for bit); :class:`WorldBatch` copies each tape's frames, as they are
simulated, into one (envs, frames, people, 2) array, and each scenario's goal, radii and
static segments into per-env slots, so one kernel call reads every env's world.
"""

from __future__ import annotations

import numpy as np

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.env import new_crowd
from crowdnav_env.scenarios import Scenario
from crowdnav_env.sim.crowd import CrowdSimulator
from crowdnav_env.sim.tape import CrowdTape
from crowdnav_env.sim.world import CrowdWorld


class WorldBatch:
    """Padded per-env world arrays (see the module doc).

    :param num_envs: number of envs.
    :param config: the envs' options (all envs share them).
    :param horizon: episode length in steps (frames 0..horizon are packed).
    """

    def __init__(self, num_envs: int, config: CrowdNavConfig, horizon: int) -> None:
        n = int(num_envs)
        self.config = config
        self.horizon = int(horizon)
        self.frames = self.horizon + 1
        self.scenarios: list[Scenario | None] = [None] * n
        self.simulators: list[CrowdSimulator | None] = [None] * n
        self.tapes: list[CrowdTape | None] = [None] * n
        self._worlds: list[CrowdWorld | None] = [None] * n
        #: (N, 2) robot goals; (N,) robot radii.
        self.goals = np.zeros((n, 2))
        self.robot_r = np.zeros(n)
        #: (N,) people per env and (N, H_max) their radii.
        self.n_humans = np.zeros(n, dtype=np.int64)
        self.human_r = np.zeros((n, 0))
        #: (N, frames, H_max, 2) tape positions and velocities; (N,) frames copied so far.
        self.tape_pos = np.zeros((n, self.frames, 0, 2))
        self.tape_vel = np.zeros((n, self.frames, 0, 2))
        self.filled = np.zeros(n, dtype=np.int64)
        #: (N,) static segments per env and (N, S_max, 2) their end points.
        self.n_segments = np.zeros(n, dtype=np.int64)
        self.seg_a = np.zeros((n, 0, 2))
        self.seg_b = np.zeros((n, 0, 2))

    def load(self, env: int, scenario: Scenario) -> None:
        """Start env ``env``'s episode in ``scenario``: a new crowd simulator and tape."""
        sim, tape = new_crowd(scenario, self.config)
        self.scenarios[env], self.simulators[env], self.tapes[env] = scenario, sim, tape
        self._worlds[env] = None
        self.goals[env] = scenario.robot_goal
        self.robot_r[env] = scenario.robot_radius
        h = scenario.n_humans
        self._fit_people(h)
        self.n_humans[env] = h
        self.human_r[env, :h] = scenario.human_radii
        smap = scenario.static_map
        s = len(smap.seg_a)
        self._fit_segments(s)
        self.n_segments[env] = s
        self.seg_a[env, :s] = smap.seg_a
        self.seg_b[env, :s] = smap.seg_b
        self.filled[env] = 0
        self._copy_frames(env)

    def world(self, env: int) -> CrowdWorld:
        """Env ``env``'s :class:`CrowdWorld` (built on first use: the vector env's own steps
        do not need it)."""
        world = self._worlds[env]
        if world is None:
            scenario, tape = self.scenarios[env], self.tapes[env]
            if scenario is None or tape is None:
                raise RuntimeError(f"env {env} has not been reset")
            world = CrowdWorld(scenario, tape, self.config, self.horizon)
            self._worlds[env] = world
        return world

    def ensure(self, rows: np.ndarray, frame: np.ndarray) -> None:
        """Make frames ``0..frame[j]`` of env ``rows[j]`` available in the packed tape,
        simulating each env's crowd in whole chunks where it lacks them."""
        short = self.filled[rows] <= frame
        for env, f in zip(rows[short].tolist(), frame[short].tolist(), strict=True):
            tape = self.tapes[env]
            assert tape is not None
            tape.ensure(min(f, self.horizon))
            self._copy_frames(env)

    def record(self, rows: np.ndarray, robot_positions: np.ndarray) -> None:
        """Robot-visible crowds: step env ``rows[j]``'s people one frame, reacting to the
        robot at ``robot_positions[j]``, and record the frame."""
        for j, env in enumerate(rows.tolist()):
            sim, tape = self.simulators[env], self.tapes[env]
            assert sim is not None and tape is not None
            frame = sim.step(robot_position=robot_positions[j], robot_radius=self.robot_r[env])
            tape.append(*frame)
            self._copy_frames(env)

    def _copy_frames(self, env: int) -> None:
        tape = self.tapes[env]
        assert tape is not None
        start, stop = int(self.filled[env]), min(tape.length, self.frames)
        if stop > start:
            h = int(self.n_humans[env])
            self.tape_pos[env, start:stop, :h] = tape.positions[start:stop]
            self.tape_vel[env, start:stop, :h] = tape.velocities[start:stop]
            self.filled[env] = stop

    def _fit_people(self, h: int) -> None:
        if h <= self.human_r.shape[1]:
            return
        n = len(self.goals)
        human_r = np.zeros((n, h))
        human_r[:, : self.human_r.shape[1]] = self.human_r
        self.human_r = human_r
        for name in ("tape_pos", "tape_vel"):
            old = getattr(self, name)
            new = np.zeros((n, self.frames, h, 2))
            new[:, :, : old.shape[2]] = old
            setattr(self, name, new)

    def _fit_segments(self, s: int) -> None:
        if s <= self.seg_a.shape[1]:
            return
        n = len(self.goals)
        for name in ("seg_a", "seg_b"):
            old = getattr(self, name)
            new = np.zeros((n, s, 2))
            new[:, : old.shape[1]] = old
            setattr(self, name, new)
