"""Pedestrian motion: social-force steering integrated by one pymunk space for all people.

Each frame (the env's ``dt``) the steering of every person is computed in one vectorised
expression (Helbing & Molnar's social force: goal attraction, anisotropic exponential
repulsion from other people and from obstacles); the resulting desired velocities are
written to all pymunk bodies in one batch call and the space is stepped, so contacts
between people and with walls are resolved by the physics engine and nobody passes through
a wall or another person.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch

from crowdnav_env.scenarios.base import Scenario
from crowdnav_env.sim import crowd_kernels

#: Free pymunk batch buffers, for reading and for writing bodies. pymunk 7.4 never frees a
#: ``Buffer``'s C arrays (no ``ffi.gc``): a new pair per simulator (per episode) grew the RSS
#: by ~2 MB per 100k env steps (``benchmarks/soak.py``), so simulators reuse them.
_FREE_BUFFERS: dict[str, list[pymunk.batch.Buffer]] = {"get": [], "set": []}
_FREE_LOCK = threading.Lock()


def _take_buffer(kind: str) -> pymunk.batch.Buffer:
    with _FREE_LOCK:
        free = _FREE_BUFFERS[kind]
        return free.pop() if free else pymunk.batch.Buffer()


def _give_back(get_buffer: pymunk.batch.Buffer, set_buffer: pymunk.batch.Buffer) -> None:
    with _FREE_LOCK:
        _FREE_BUFFERS["get"].append(get_buffer)
        _FREE_BUFFERS["set"].append(set_buffer)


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


_FIELDS = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY


class CrowdSimulator:
    """Steps every person of a :class:`Scenario` by ``dt`` per call to :meth:`step`.

    :param scenario: the world (people, waypoints, obstacles).
    :param dt: frame length, s.
    :param params: social-force constants.
    """

    def __init__(
        self, scenario: Scenario, dt: float, params: SocialForceParams | None = None
    ) -> None:
        self.scenario = scenario
        self.dt = float(dt)
        self.params = params or SocialForceParams()
        n = scenario.n_humans
        self.radii = np.asarray(scenario.human_radii)
        self.speeds = np.asarray(scenario.human_speeds)
        self.waypoints = np.asarray(scenario.human_waypoints)
        self.waypoint_index = np.zeros(n, dtype=np.int64)
        self.stopped = self.speeds <= 0.0
        self.position = np.array(scenario.human_starts, dtype=np.float64)
        self.velocity = np.zeros((n, 2))
        goal0 = self.waypoints[:, 0, :] if n else np.zeros((0, 2))
        self.heading = np.arctan2(*(goal0 - self.position).T[::-1]) if n else np.zeros(0)
        self._obs_a = scenario.static_map.edge_a
        self._obs_b = scenario.static_map.edge_b
        # Speed cap; people who stand (speed 0) are never steered, only pushed by contacts.
        self._cap = self.params.max_speed_factor * self.speeds
        self._space = self._build_space()
        # Two batch buffers: one bound once to ``_record`` (written in place every frame),
        # one pymunk fills on reads. Records follow pymunk's native body order, which
        # includes the static body when obstacles are attached to it: map it once.
        self._attach_buffers(record=True)

    def _attach_buffers(self, record: bool) -> None:
        """Take the two batch buffers (given back when this simulator is collected), map the
        body order and (``record``) read the first records."""
        self._get_buffer = _take_buffer("get")
        self._set_buffer = _take_buffer("set")
        weakref.finalize(self, _give_back, self._get_buffer, self._set_buffer)
        self._rows = self._person_rows()
        if record:
            self._record = self._read_records()
        self._set_buffer.set_float_buf(self._record)

    def __getstate__(self) -> dict:
        """Copy/pickle support (env copies for exact rollouts): pymunk's batch buffers are
        C objects; the copy takes its own."""
        state = self.__dict__.copy()
        del state["_get_buffer"], state["_set_buffer"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._attach_buffers(record=False)

    def _build_space(self) -> pymunk.Space:
        # Shapes keep pymunk's defaults, friction 0 and elasticity 0 (checked by the tests):
        # setting them again costs ~5 us a person.
        space = pymunk.Space()
        space.iterations = 10
        static = space.static_body
        space.add(*(pymunk.Poly(static, poly.tolist()) for poly in self.scenario.obstacles))
        self._person_bodies = []
        for p, r in zip(self.position.tolist(), self.radii.tolist(), strict=True):
            body = pymunk.Body(1.0, float("inf"))
            self._person_bodies.append(body)
            body.position = (p[0], p[1])
            space.add(body, pymunk.Circle(body, r))
        return space

    def _person_rows(self) -> np.ndarray:
        """Record row of each person in pymunk's batch order."""
        self._get_buffer.clear()
        pymunk.batch.get_space_bodies(
            self._space, pymunk.batch.BodyFields.BODY_ID, self._get_buffer
        )
        ids = list(memoryview(self._get_buffer.int_buf()).cast("P"))
        row = {body_id: i for i, body_id in enumerate(ids)}
        return np.array([row[b.id] for b in self._person_bodies], dtype=np.int64)

    def _read_records(self) -> np.ndarray:
        self._get_buffer.clear()
        pymunk.batch.get_space_bodies(self._space, _FIELDS, self._get_buffer)
        return np.frombuffer(self._get_buffer.float_buf(), dtype=np.float64).reshape(-1, 4).copy()

    def desired_velocity(
        self, robot_position: np.ndarray | None = None, robot_radius: float = 0.3
    ) -> np.ndarray:
        """Velocity each person steers to this frame (social force, one explicit step)."""
        prm = self.params
        has_robot = robot_position is not None
        robot = np.asarray(robot_position if has_robot else (0.0, 0.0), dtype=np.float64)
        return crowd_kernels.social_force_velocity(
            self.position,
            self.velocity,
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
            prm.tau,
            prm.human_strength,
            prm.human_range,
            prm.anisotropy,
            prm.obstacle_strength,
            prm.obstacle_range,
            self.dt,
            self._record,
            self._rows,
        )

    def step(
        self, robot_position: np.ndarray | None = None, robot_radius: float = 0.3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one frame; returns the simulator's own (positions, velocities, headings)
        arrays, which the next call overwrites: copy them to keep them."""
        n = len(self.position)
        if n == 0:
            return self.position, self.velocity, self.heading
        self.desired_velocity(robot_position, robot_radius)  # fills self._record
        pymunk.batch.set_space_bodies(self._space, _FIELDS, self._set_buffer)
        h = self.dt / self.params.substeps
        for _ in range(self.params.substeps):
            self._space.step(h)
        self._get_buffer.clear()
        pymunk.batch.get_space_bodies(self._space, _FIELDS, self._get_buffer)
        out = np.frombuffer(self._get_buffer.float_buf(), dtype=np.float64).reshape(-1, 4)
        crowd_kernels.crowd_update(
            out,
            self._rows,
            self.position,
            self.velocity,
            self.heading,
            self.waypoints,
            self.waypoint_index,
            self.stopped,
            self.dt,
            self.params.goal_tolerance,
            self.scenario.on_goal == "new_goal",
        )
        return self.position, self.velocity, self.heading
