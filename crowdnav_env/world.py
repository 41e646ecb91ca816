"""Batched, pure functions of (scenario, crowd tape, robot positions, steps).

:class:`CrowdWorld` is what ``env.step()`` calls with a batch of one, and what SeqGAIL's
Monte-Carlo completions and the expert's look-ahead call with thousands of hypothetical
robot positions at once. Nothing here mutates the env: the same inputs give the same outputs.

Conventions: ``positions`` (B, 2) world metres; ``steps`` (B,) frame indices (the robot is
at ``positions[i]`` at time ``steps[i] * dt``); actions index the lattice of
:meth:`CrowdWorld.candidate_points`. The goal-aligned robot frame has +x pointing from the
robot to its goal and +y to the left of that.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from crowdnav_env import geometry
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.scenarios import Scenario
from crowdnav_env.tape import CrowdTape

#: Collision codes of :attr:`Transition.collision`.
NO_COLLISION, HUMAN_COLLISION, OBSTACLE_COLLISION = 0, 1, 2
COLLISION_NAMES = {NO_COLLISION: None, HUMAN_COLLISION: "human", OBSTACLE_COLLISION: "obstacle"}
#: Values per observed person: x, y, vx, vy (robot frame), gap (m), present flag.
PERSON_FEATURES = 6
REWARD_TERMS = ("success", "collision", "discomfort", "progress")
COSTMAP_CHANNELS = ("obstacles", "people", "people_vx", "people_vy", "goal")


class Transition(NamedTuple):
    """Outcome of moving each robot of a batch along one lattice action for one step."""

    positions: np.ndarray  # (B, 2) end points
    collision: np.ndarray  # (B,) int8 collision code
    min_gap: np.ndarray  # (B,) smallest surface gap to a person during the step, m
    success: np.ndarray  # (B,) reached the goal without collision
    goal_distance: np.ndarray  # (B,) distance to the goal at the end, m


class CrowdWorld:
    """Batched observations, masks, transitions and rewards for one scenario and tape.

    :param scenario: the episode's world.
    :param tape: the crowd's frames (simulated lazily, or recorded when the robot is visible).
    :param config: the env options (lattice, sensor, observation, reward).
    :param horizon: episode length in steps (for the time-left slot).
    """

    def __init__(
        self, scenario: Scenario, tape: CrowdTape, config: CrowdNavConfig, horizon: int
    ) -> None:
        self.scenario = scenario
        self.tape = tape
        self.config = config
        self.horizon = int(horizon)
        c = config
        angles = 2 * np.pi * np.arange(c.n_headings) / c.n_headings
        radii = np.asarray(c.speed_fractions) * c.robot_speed * c.dt
        local = radii[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], -1)[None]
        #: (n, 2) lattice in the goal-aligned frame: speeds-major, then headings; last = stay.
        self.lattice = np.concatenate([local.reshape(-1, 2), np.zeros((1, 2))])
        self.max_step = float(radii.max())
        ray_angles = 2 * np.pi * np.arange(c.n_rays) / max(c.n_rays, 1)
        self._ray_local = np.stack([np.cos(ray_angles), np.sin(ray_angles)], -1)
        smap = scenario.static_map
        self._seg_a, self._seg_b = smap.seg_a, smap.seg_b
        self._goal = np.asarray(scenario.robot_goal)
        self._robot_r = float(scenario.robot_radius)
        self._human_r = np.asarray(scenario.human_radii)
        #: Length of the flat observation.
        self.obs_dim = 4 + c.k_nearest * PERSON_FEATURES + c.n_rays + c.n_actions

    # ----------------------------------------------------------------- frames and lattice
    def goal_frame(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cos and sin of the robot-to-goal direction and the goal distance, each (B,)."""
        g = self._goal - positions
        dist = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
        safe = np.where(dist > 1e-9, dist, 1.0)
        cos = np.where(dist > 1e-9, g[:, 0] / safe, 1.0)
        return cos, g[:, 1] / safe, dist

    def candidate_points(self, positions: np.ndarray) -> np.ndarray:
        """World coordinates (B, n, 2) of every lattice action from ``positions``."""
        cos, sin, _ = self.goal_frame(positions)
        return positions[:, None, :] + geometry.rotate(self.lattice[None], cos[:, None], sin[:, None])

    def action_points(self, positions: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """End points (B, 2) of ``actions`` (B,) taken from ``positions``."""
        cos, sin, _ = self.goal_frame(positions)
        return positions + geometry.rotate(self.lattice[np.asarray(actions)], cos, sin)

    def _static_clear(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Whether the robot disc swept from ``p0`` (B, 2) to ``p1`` (B, ..., 2) stays clear."""
        r = self._robot_r
        near = geometry.point_segment_distance(p0, self._seg_a, self._seg_b).min(-1)
        ok = np.ones(p1.shape[:-1], dtype=bool)
        rows = np.flatnonzero(near <= self.max_step + r)  # broad phase: only near walls
        if len(rows):
            q0 = np.broadcast_to(p0[rows].reshape((len(rows),) + (1,) * (p1.ndim - 2) + (2,)),
                                 p1[rows].shape)
            d = geometry.segment_segment_distance(q0, p1[rows], self._seg_a, self._seg_b)
            ok[rows] = d.min(-1) >= r
        return ok

    def action_masks(self, positions: np.ndarray) -> np.ndarray:
        """(B, n) bool: False where the swept robot disc would touch an obstacle or leave."""
        return self._static_clear(positions, self.candidate_points(positions))

    # ----------------------------------------------------------------------- transitions
    def transition(
        self, positions: np.ndarray, actions: np.ndarray, steps: np.ndarray
    ) -> Transition:
        """Move each robot along its action from frame ``steps`` to ``steps + 1``.

        Collisions are continuous: the robot moves along its segment while every person
        moves linearly between their tape frames, and the closest approach is checked.
        A static collision (a masked action) takes precedence over a human one.
        """
        steps = np.asarray(steps)
        p1 = self.action_points(positions, actions)
        n = len(positions)
        collision = np.zeros(n, dtype=np.int8)
        if self.scenario.n_humans:
            self.tape.ensure(int(steps.max(initial=0)) + 1)
            h0 = self.tape._pos[steps]
            h1 = self.tape._pos[steps + 1]
            dmin, _ = geometry.moving_points_min_distance(
                h0 - positions[:, None, :], h1 - p1[:, None, :]
            )
            gap = (dmin - self._human_r - self._robot_r).min(-1)
            collision[gap < 0] = HUMAN_COLLISION
        else:
            gap = np.full(n, np.inf)
        static_ok = self._static_clear(positions, p1[:, None, :])[:, 0]
        collision[~static_ok] = OBSTACLE_COLLISION
        g = self._goal - p1
        dist = np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2)
        success = (dist < self._robot_r) & (collision == NO_COLLISION)
        return Transition(p1, collision, gap, success, dist)

    def rewards(
        self, prev_goal_distance: np.ndarray, tr: Transition
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """CrowdNav's reward plus progress shaping: (total (B,), named terms)."""
        c = self.config
        collided = tr.collision != NO_COLLISION
        success = np.where(tr.success, c.success_reward, 0.0)
        collision = np.where(collided, c.collision_penalty, 0.0)
        uncomfortable = (tr.min_gap < c.discomfort_dist) & ~collided & ~tr.success
        discomfort = np.where(
            uncomfortable, (tr.min_gap - c.discomfort_dist) * c.discomfort_penalty_factor * c.dt, 0.0
        )
        progress = c.progress_coef * (prev_goal_distance - tr.goal_distance)
        terms = {"success": success, "collision": collision, "discomfort": discomfort,
                 "progress": progress}
        return success + collision + discomfort + progress, terms

    # ---------------------------------------------------------------------- observations
    def observe(
        self, positions: np.ndarray, last_displacements: np.ndarray, steps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Flat observations (B, obs_dim) float32 and the action masks (B, n) bool.

        See :class:`crowdnav_env.env.CrowdNavEnv` for the slot table.
        """
        c = self.config
        steps = np.asarray(steps)
        b = len(positions)
        cos, sin, dist = self.goal_frame(positions)
        out = np.zeros((b, self.obs_dim), dtype=np.float32)
        out[:, 0] = dist
        d = last_displacements
        out[:, 1] = d[:, 0] * cos + d[:, 1] * sin
        out[:, 2] = -d[:, 0] * sin + d[:, 1] * cos
        out[:, 3] = np.clip(1.0 - steps / self.horizon, 0.0, 1.0)
        k = c.k_nearest
        col = 4
        if k and self.scenario.n_humans:
            out[:, col : col + k * PERSON_FEATURES] = self._people_slots(
                positions, steps, cos, sin
            ).reshape(b, -1)
        col += k * PERSON_FEATURES
        if c.n_rays:
            dirs = geometry.rotate(self._ray_local[None], cos[:, None], sin[:, None])
            out[:, col : col + c.n_rays] = geometry.ray_segment_distance(
                positions, dirs, self._seg_a, self._seg_b, c.ray_range
            )
        col += c.n_rays
        masks = self.action_masks(positions)
        out[:, col:] = masks
        return out, masks

    def _people_slots(
        self, positions: np.ndarray, steps: np.ndarray, cos: np.ndarray, sin: np.ndarray
    ) -> np.ndarray:
        c = self.config
        k = c.k_nearest
        self.tape.ensure(int(steps.max(initial=0)))
        rel = self.tape._pos[steps] - positions[:, None, :]  # (B, H, 2)
        vel = self.tape._vel[steps]
        dist = np.sqrt(rel[..., 0] ** 2 + rel[..., 1] ** 2)
        visible = dist <= c.sensor_range
        key = np.where(visible, dist, np.inf)
        h = key.shape[1]
        order = np.argsort(key, axis=1, kind="stable")[:, : min(k, h)]
        take = lambda a: np.take_along_axis(a, order, axis=1)  # noqa: E731
        rx, ry = take(rel[..., 0]), take(rel[..., 1])
        vx, vy = take(vel[..., 0]), take(vel[..., 1])
        present = take(visible)
        cs, sn = cos[:, None], sin[:, None]
        slots = np.zeros((len(positions), k, PERSON_FEATURES))
        m = order.shape[1]
        slots[:, :m, 0] = rx * cs + ry * sn
        slots[:, :m, 1] = -rx * sn + ry * cs
        slots[:, :m, 2] = vx * cs + vy * sn
        slots[:, :m, 3] = -vx * sn + vy * cs
        slots[:, :m, 4] = take(dist) - self._human_r[order] - self._robot_r
        slots[:, :m, 5] = 1.0
        slots[:, :m] *= present[..., None]
        return slots

    def costmap(self, positions: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Local goal-aligned image (B, 5, S, S) float32, channels :data:`COSTMAP_CHANNELS`.

        Row index grows along the robot frame's +x (towards the goal), column along +y;
        the robot sits at the centre.
        """
        c = self.config
        s, res = c.costmap_size, c.costmap_resolution
        steps = np.asarray(steps)
        b = len(positions)
        cos, sin, _ = self.goal_frame(positions)
        ax = (np.arange(s) - (s - 1) / 2) * res
        gx, gy = np.meshgrid(ax, ax, indexing="ij")
        local = np.stack([gx, gy], -1)  # (S, S, 2)
        world = positions[:, None, None, :] + geometry.rotate(
            local[None], cos[:, None, None], sin[:, None, None]
        )  # (B, S, S, 2)
        out = np.zeros((b, len(COSTMAP_CHANNELS), s, s), dtype=np.float32)
        grid, gres, origin = self.scenario.static_map.occupancy
        idx = np.floor((world - origin) / gres).astype(np.int64)
        inside = (idx[..., 0] >= 0) & (idx[..., 0] < grid.shape[1]) & (idx[..., 1] >= 0) & (
            idx[..., 1] < grid.shape[0]
        )
        occ = np.ones(world.shape[:-1], dtype=bool)
        occ[inside] = grid[idx[..., 1][inside], idx[..., 0][inside]]
        out[:, 0] = occ
        if self.scenario.n_humans:
            self.tape.ensure(int(steps.max(initial=0)))
            hp, hv = self.tape._pos[steps], self.tape._vel[steps]  # (B, H, 2)
            rel = world[:, :, :, None, :] - hp[:, None, None, :, :]
            on = np.sqrt((rel**2).sum(-1)) < self._human_r  # (B, S, S, H)
            visible = np.linalg.norm(hp - positions[:, None], axis=-1) <= c.sensor_range
            on &= visible[:, None, None, :]
            out[:, 1] = on.any(-1)
            vx = hv[..., 0] * cos[:, None] + hv[..., 1] * sin[:, None]
            vy = -hv[..., 0] * sin[:, None] + hv[..., 1] * cos[:, None]
            out[:, 2] = np.einsum("bijh,bh->bij", on, vx)
            out[:, 3] = np.einsum("bijh,bh->bij", on, vy)
        out[:, 4] = np.linalg.norm(world - self._goal, axis=-1) < self._robot_r
        return out
