"""Pedestrian motion: social-force steering integrated by one chipmunk space for all people.

Each frame (the env's ``dt``) the steering of every person is computed in one vectorised
expression (Helbing & Molnar's social force: goal attraction, anisotropic exponential
repulsion from other people and from obstacles); the resulting desired velocities are
written to all bodies in one batch call and the space is stepped, so contacts between
people and with walls are resolved by the physics engine (chipmunk, pymunk's C engine, driven
through the C calls pymunk makes: :mod:`crowdnav_env.sim.chipmunk`) and nobody passes
through a wall or another person.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from crowdnav_env import libm
from crowdnav_env.scenarios.base import Scenario
from crowdnav_env.sim import chipmunk, crowd_kernels
from crowdnav_env.sim.chipmunk import CrowdSpace


@dataclass(frozen=True)
class SocialForceParams:
    """Social-force constants (Helbing & Molnar 1995; Moussaid et al. 2009 ranges).

    :param tau: relaxation time towards the desired velocity, s.
    :param human_strength: A of the person-person repulsion, m/s^2.
    :param human_range: B of the person-person repulsion, m.
    :param anisotropy: lambda: weight of repulsion from people behind (1 = isotropic).
    :param obstacle_strength: A of the obstacle repulsion, m/s^2.
    :param obstacle_range: B of the obstacle repulsion, m.
    :param max_speed_factor: speed cap as a multiple of the preferred speed.
    :param goal_tolerance: distance at which a waypoint counts as reached, m.
    :param substeps: pymunk steps per frame.
    """

    tau: float = 0.5
    human_strength: float = 2.1
    human_range: float = 0.3
    anisotropy: float = 0.35
    obstacle_strength: float = 10.0
    obstacle_range: float = 0.2
    max_speed_factor: float = 1.3
    goal_tolerance: float = 0.3
    substeps: int = 2


#: Iterations of the crowd space's solver.
CROWD_ITERATIONS = 10


class CrowdStart(NamedTuple):
    """A crowd's state at frame 0 (fresh arrays), as the crowd kernel takes it."""

    position: np.ndarray  # (H, 2)
    velocity: np.ndarray  # (H, 2), zeros
    heading: np.ndarray  # (H,) rad, towards the first waypoint
    waypoint_index: np.ndarray  # (H,) int64, zeros
    stopped: np.ndarray  # (H,) bool: people of speed 0
    speed_cap: np.ndarray  # (H,)
    cycle: bool  # people walk on through their waypoints (on_goal="new_goal")


def crowd_start(scenario: Scenario, params: SocialForceParams) -> CrowdStart:
    """The state a :class:`CrowdSimulator` of ``scenario`` starts from (a vector env writes
    it into its padded arrays)."""
    n = scenario.n_humans
    position = np.array(scenario.human_starts, dtype=np.float64)
    waypoints = np.asarray(scenario.human_waypoints)
    to_first = waypoints[:, 0, :] - position
    heading = libm.arctan2(to_first[:, 1], to_first[:, 0]) if n else np.zeros(0)
    speeds = np.asarray(scenario.human_speeds)
    return CrowdStart(
        position=position,
        velocity=np.zeros((n, 2)),
        heading=heading,
        waypoint_index=np.zeros(n, dtype=np.int64),
        stopped=speeds <= 0.0,
        # People who stand (speed 0) are never steered, only pushed by contacts.
        speed_cap=params.max_speed_factor * speeds,
        cycle=scenario.on_goal == "new_goal",
    )


def kernel_constants(params: SocialForceParams, dt: float) -> np.ndarray:
    """The crowd kernel's constants (8,): tau, A and B of people, anisotropy, A and B of
    obstacles, the frame length and the goal tolerance."""
    p = params
    return np.array(
        [
            p.tau,
            p.human_strength,
            p.human_range,
            p.anisotropy,
            p.obstacle_strength,
            p.obstacle_range,
            float(dt),
            p.goal_tolerance,
        ]
    )


class CrowdSimulator:
    """Steps every person of a :class:`Scenario` by ``dt`` per frame.

    :param scenario: the world (people, waypoints, obstacles).
    :param dt: frame length, s.
    :param params: social-force constants.

    :meth:`run` simulates many frames in one compiled call (pymunk's C engine is called from
    the kernel, see :mod:`crowdnav_env.sim.chipmunk`); :meth:`step` is one frame, optionally
    reacting to the robot.
    """

    def __init__(
        self,
        scenario: Scenario,
        dt: float,
        params: SocialForceParams | None = None,
    ) -> None:
        self.scenario = scenario
        self.dt = float(dt)
        self.params = params or SocialForceParams()
        self.radii = np.asarray(scenario.human_radii)
        self.speeds = np.asarray(scenario.human_speeds)
        self.waypoints = np.asarray(scenario.human_waypoints)
        start = crowd_start(scenario, self.params)
        self.position, self.velocity, self.heading = start.position, start.velocity, start.heading
        self.waypoint_index, self.stopped = start.waypoint_index, start.stopped
        self._cap, self._cycle = start.speed_cap, start.cycle
        self._obs_a = scenario.static_map.edge_a
        self._obs_b = scenario.static_map.edge_b
        self._constants = kernel_constants(self.params, self.dt)
        self._space = CrowdSpace(scenario.obstacles, self.position, self.radii, CROWD_ITERATIONS)
        #: The frames simulated so far, to replay for copies: [frames, robot x, y, radius]
        #: per :meth:`run` call (NaN x without a robot).
        self._log: list[tuple[int, float, float, float]] = []

    @property
    def space(self) -> CrowdSpace:
        """The chipmunk space of the people and obstacles."""
        return self._space

    def __getstate__(self) -> dict:
        """Copy/pickle support (env copies for exact rollouts): the scenario and the frames
        simulated so far; the copy rebuilds its space and replays them. (The crowd is
        deterministic, and a replay also rebuilds chipmunk's contact state, which copying
        the arrays alone would not.)"""
        return {"scenario": self.scenario, "dt": self.dt, "params": self.params, "log": self._log}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["scenario"], state["dt"], state["params"])  # type: ignore[misc]
        for frames, x, y, radius in state["log"]:
            h = len(self.position)
            out = np.empty((frames, h, 2)), np.empty((frames, h, 2)), np.empty((frames, h))
            robot = None if np.isnan(x) else np.array([x, y])
            self.run(*out, 0, frames, robot_position=robot, robot_radius=radius)

    def run(
        self,
        out_position: np.ndarray,
        out_velocity: np.ndarray,
        out_heading: np.ndarray,
        start: int,
        stop: int,
        robot_position: np.ndarray | None = None,
        robot_radius: float = 0.3,
    ) -> None:
        """Simulate ``stop - start`` frames and write them to ``out_*[start:stop]`` ((T, H, 2)
        and (T, H) arrays), in one compiled call. With ``robot_position`` people avoid a
        robot standing there in every frame."""
        if stop <= start or len(self.position) == 0:
            return
        has_robot = robot_position is not None
        robot = np.asarray(robot_position if has_robot else (0.0, 0.0), dtype=np.float64)
        x, y = (float(robot[0]), float(robot[1])) if has_robot else (np.nan, np.nan)
        self._log.append((stop - start, x, y, float(robot_radius)))
        space = self._space
        crowd_kernels.advance(
            stop - start,
            out_position,
            out_velocity,
            out_heading,
            start,
            self.position,
            self.velocity,
            self.heading,
            self.waypoints,
            self.waypoint_index,
            self.speeds,
            self.stopped,
            self._cap,
            self.radii,
            robot,
            float(robot_radius),
            has_robot,
            self._obs_a,
            self._obs_b,
            self._constants,
            self._cycle,
            self.params.substeps,
            space.records,
            space.rows,
            space.counter,
            space.space,
            space.data,
            chipmunk.SET_BODIES,
            chipmunk.GET_BODIES,
            chipmunk.EACH_BODY,
            chipmunk.SPACE_STEP,
        )

    def step(
        self, robot_position: np.ndarray | None = None, robot_radius: float = 0.3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one frame; returns the simulator's own (positions, velocities, headings)
        arrays, which the next call overwrites: copy them to keep them."""
        self.run(
            self.position[None],
            self.velocity[None],
            self.heading[None],
            0,
            1,
            robot_position,
            robot_radius,
        )
        return self.position, self.velocity, self.heading
