"""Pedestrian motion: social-force steering integrated by one pymunk space for all people.

Each frame (the env's ``dt``) the steering of every person is computed in one vectorised
expression (Helbing & Molnar's social force: goal attraction, anisotropic exponential
repulsion from other people and from obstacles); the resulting desired velocities are
written to all pymunk bodies in one batch call and the space is stepped, so contacts
between people and with walls are resolved by the physics engine and nobody passes through
a wall or another person.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch

from crowdnav_env import geometry
from crowdnav_env.scenarios.base import Scenario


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
        self._pair_mask = ~np.eye(n, dtype=bool)
        self._space = self._build_space()
        # Two batch buffers: one bound once to ``_record`` (written in place every frame),
        # one pymunk fills on reads. Records follow pymunk's native body order, which
        # includes the static body when obstacles are attached to it: map it once.
        self._get_buffer = pymunk.batch.Buffer()
        self._rows = self._person_rows()
        self._record = self._read_records()
        self._set_buffer = pymunk.batch.Buffer()
        self._set_buffer.set_float_buf(self._record)

    def _build_space(self) -> pymunk.Space:
        space = pymunk.Space()
        space.iterations = 10
        for poly in self.scenario.obstacles:
            shape = pymunk.Poly(space.static_body, [tuple(v) for v in poly])
            shape.friction = 0.0
            space.add(shape)
        self._person_bodies = []
        for p, r in zip(self.position, self.radii, strict=True):
            body = pymunk.Body(1.0, float("inf"))
            self._person_bodies.append(body)
            body.position = (float(p[0]), float(p[1]))
            shape = pymunk.Circle(body, float(r))
            shape.friction = 0.0
            shape.elasticity = 0.0
            space.add(body, shape)
        return space

    def _person_rows(self) -> np.ndarray:
        """Record row of each person in pymunk's batch order."""
        self._get_buffer.clear()
        pymunk.batch.get_space_bodies(self._space, pymunk.batch.BodyFields.BODY_ID, self._get_buffer)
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
        p, v, prm = self.position, self.velocity, self.params
        n = len(p)
        goal = self.waypoints[np.arange(n), self.waypoint_index]
        to_goal = goal - p
        dist_goal = np.linalg.norm(to_goal, axis=1)
        e = to_goal / np.maximum(dist_goal, 1e-9)[:, None]
        target_speed = np.where(self.stopped, 0.0, self.speeds)
        # Slow down when arriving so people who stop do so at their goal.
        target_speed = np.minimum(target_speed, dist_goal / prm.tau)
        force = (target_speed[:, None] * e - v) / prm.tau

        others, others_r = p, self.radii
        if robot_position is not None:
            others = np.concatenate([p, robot_position[None]])
            others_r = np.concatenate([self.radii, [robot_radius]])
        diff = p[:, None, :] - others[None, :, :]  # (n, m, 2) from other to self
        dist = np.linalg.norm(diff, axis=-1)
        nrm = diff / np.maximum(dist, 1e-9)[..., None]
        gap = self.radii[:, None] + others_r[None, :] - dist
        mag = prm.human_strength * np.exp(gap / prm.human_range)
        # Anisotropy: people ahead (along my desired direction) repel more than those behind.
        cos_phi = -np.einsum("nd,nmd->nm", e, nrm)
        mag = mag * (prm.anisotropy + (1 - prm.anisotropy) * (1 + cos_phi) / 2)
        mask = np.ones_like(dist, dtype=bool)
        mask[:, :n] = self._pair_mask
        force += np.einsum("nm,nmd->nd", np.where(mask, mag, 0.0), nrm)

        if len(self._obs_a):
            q, d_obs = geometry.closest_point_on_segments(p, self._obs_a, self._obs_b)
            away = (p[:, None, :] - q) / np.maximum(d_obs, 1e-9)[..., None]
            mag_o = prm.obstacle_strength * np.exp((self.radii[:, None] - d_obs) / prm.obstacle_range)
            force += np.einsum("ns,nsd->nd", mag_o, away)

        v_new = v + force * self.dt
        speed = np.linalg.norm(v_new, axis=1)
        cap = np.where(self.stopped & (self.speeds <= 0), 0.0, prm.max_speed_factor * self.speeds)
        cap = np.maximum(cap, 1e-9)
        return v_new * np.minimum(1.0, cap / np.maximum(speed, 1e-9))[:, None]

    def step(
        self, robot_position: np.ndarray | None = None, robot_radius: float = 0.3
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one frame; returns copies of (positions, velocities, headings)."""
        n = len(self.position)
        if n == 0:
            return self.position.copy(), self.velocity.copy(), self.heading.copy()
        v_des = self.desired_velocity(robot_position, robot_radius)
        rec, rows = self._record, self._rows
        rec[rows, 0:2] = self.position
        rec[rows, 2:4] = v_des
        pymunk.batch.set_space_bodies(self._space, _FIELDS, self._set_buffer)
        h = self.dt / self.params.substeps
        for _ in range(self.params.substeps):
            self._space.step(h)
        self._get_buffer.clear()
        pymunk.batch.get_space_bodies(self._space, _FIELDS, self._get_buffer)
        out = np.frombuffer(self._get_buffer.float_buf(), dtype=np.float64).reshape(-1, 4)
        new_pos = out[rows, 0:2]
        # The frame's velocity is the displacement it actually made (contacts included).
        self.velocity = (new_pos - self.position) / self.dt
        self.position = new_pos
        moving = np.linalg.norm(self.velocity, axis=1) > 0.05
        self.heading = np.where(
            moving, np.arctan2(self.velocity[:, 1], self.velocity[:, 0]), self.heading
        )
        self._advance_waypoints()
        return self.position.copy(), self.velocity.copy(), self.heading.copy()

    def _advance_waypoints(self) -> None:
        n = len(self.position)
        goal = self.waypoints[np.arange(n), self.waypoint_index]
        arrived = np.linalg.norm(goal - self.position, axis=1) < self.params.goal_tolerance
        if self.scenario.on_goal == "new_goal":
            w = self.waypoints.shape[1]
            self.waypoint_index = np.where(arrived, (self.waypoint_index + 1) % w, self.waypoint_index)
        else:
            self.stopped |= arrived
