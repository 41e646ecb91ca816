"""The predicted world: the crowd as the robot forecasts it now, at constant velocity.

A planner may not read the crowd's future. :func:`predicted_world` builds a
:class:`~crowdnav_env.sim.world.CrowdWorld` whose tape is a :class:`PredictedTape`: the
people the robot sees at frame ``step`` (a :class:`~crowdnav_env.features.CrowdSnapshot`),
each walking on at the velocity it has now. Everything the tape world offers then works on
the forecast with the same kernels: batched ``observe`` and masks, ``transition`` (collisions
with the predicted people), ``rewards``, costmaps, and the feature counts of
:func:`~crowdnav_env.features.segment_feature_counts_on_tape` (pass ``world.scenario`` and
``world.tape``). At frame ``step`` its observation of the robot is the env's own.

>>> import gymnasium as gym
>>> import numpy as np
>>> import crowdnav_env
>>> from crowdnav_env.features import CrowdSnapshot
>>> from crowdnav_env.sim.predicted import predicted_world
>>> env = gym.make("CrowdNav-v0")
>>> obs, _ = env.reset(seed=0)
>>> u = env.unwrapped
>>> world = predicted_world(CrowdSnapshot.from_env(env), u.scenario, u.config, u.horizon, 0)
>>> vec, masks = world.observe(u.robot_position[None], u.last_displacement[None], np.array([0]))
>>> bool(np.array_equal(vec[0], obs))
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.scenarios import Scenario
from crowdnav_env.sim.world import CrowdWorld

if TYPE_CHECKING:
    from crowdnav_env.features import CrowdSnapshot

#: Frames a :class:`PredictedTape` adds at a time beyond the ones asked for.
CHUNK = 32


class PredictedTape:
    """Frames of people walking at constant velocity from frame ``step`` on.

    Frame ``t`` holds ``positions0 + (t - step) * dt * velocities0`` (frames before ``step``
    follow the same line backwards; a planner starting at ``step`` never reads them), the
    velocities and headings of frame ``step`` throughout. It has :class:`CrowdTape`'s read
    interface, so :class:`~crowdnav_env.sim.world.CrowdWorld` and the tape feature counts
    take it as they take the recorded crowd.

    :param positions0: (H, 2) people's positions at frame ``step``, m.
    :param velocities0: (H, 2) their velocities, m/s.
    :param headings0: (H,) their walking directions, rad.
    :param dt: seconds per frame.
    :param step: the frame the forecast starts from.
    """

    recorded = False

    def __init__(
        self,
        positions0: np.ndarray,
        velocities0: np.ndarray,
        headings0: np.ndarray,
        dt: float,
        step: int,
    ) -> None:
        pos = np.array(positions0, dtype=np.float64).reshape(-1, 2)
        vel = np.array(velocities0, dtype=np.float64)
        head = np.array(headings0, dtype=np.float64)
        if vel.shape != pos.shape or head.shape != pos.shape[:1]:
            raise ValueError(
                f"velocities0 must be {pos.shape} and headings0 ({len(pos)},), got "
                f"{vel.shape} and {head.shape}"
            )
        if not dt > 0 or int(step) < 0:
            raise ValueError(f"dt must be > 0 and step >= 0, got dt={dt!r}, step={step!r}")
        self.dt, self.step = float(dt), int(step)
        self._pos0, self._vel0, self._head0 = pos, vel, head
        self.length = 0
        self._frames: tuple[np.ndarray, np.ndarray, np.ndarray] = (
            np.empty((0, len(pos), 2)),
            np.empty((0, len(pos), 2)),
            np.empty((0, len(pos))),
        )
        self.ensure(self.step + CHUNK)

    @property
    def positions(self) -> np.ndarray:
        """(T, H, 2) positions of the frames made so far (read-only)."""
        return self._frames[0]

    @property
    def velocities(self) -> np.ndarray:
        """(T, H, 2) velocities (those of frame ``step``, read-only)."""
        return self._frames[1]

    @property
    def headings(self) -> np.ndarray:
        """(T, H) headings (those of frame ``step``, read-only)."""
        return self._frames[2]

    def ensure(self, last_frame: int) -> None:
        """Make sure frames ``0..last_frame`` exist (a further :data:`CHUNK` made with them)."""
        if last_frame < self.length:
            return
        n = int(last_frame) + 1 + CHUNK
        t = (np.arange(n, dtype=np.float64) - self.step) * self.dt
        pos = self._pos0[None] + t[:, None, None] * self._vel0[None]
        vel = np.broadcast_to(self._vel0, (n, *self._vel0.shape))
        head = np.broadcast_to(self._head0, (n, *self._head0.shape))
        frames = (pos, np.ascontiguousarray(vel), np.ascontiguousarray(head))
        for a in frames:
            a.flags.writeable = False
        self._frames, self.length = frames, n

    def frames(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (B, H, 2), velocities (B, H, 2), headings (B, H) at frames ``steps``."""
        steps = np.asarray(steps)
        self.ensure(int(steps.max(initial=0)))
        return self.positions[steps], self.velocities[steps], self.headings[steps]


def predicted_world(
    snapshot: CrowdSnapshot,
    scenario: Scenario,
    config: CrowdNavConfig,
    horizon: int,
    step: int,
) -> CrowdWorld[PredictedTape]:
    """The :class:`~crowdnav_env.sim.world.CrowdWorld` of ``scenario``'s map and goal with
    the people of ``snapshot`` (what the robot sees at frame ``step``) walking on at constant
    velocity. It reads nothing of the crowd but the snapshot.

    :param snapshot: what the robot observes at frame ``step``
        (:meth:`~crowdnav_env.features.CrowdSnapshot.from_env`).
    :param scenario: the episode's scenario (its map, goal and robot; its people are not read).
    :param config: the env's options. :param horizon: the episode length, steps.
    :param step: the frame of the snapshot: the world's frame ``t`` is ``t - step`` frames
        of forecast.
    """
    if not np.array_equal(np.asarray(snapshot.goal), np.asarray(scenario.robot_goal)):
        raise ValueError(
            f"the snapshot's goal {np.asarray(snapshot.goal).tolist()} is not the scenario's "
            f"{np.asarray(scenario.robot_goal).tolist()}: a snapshot of another episode?"
        )
    tape = PredictedTape(
        snapshot.people_pos, snapshot.people_vel, snapshot.people_heading, config.dt, step
    )
    return CrowdWorld(scenario, tape, config, horizon, human_radii=snapshot.people_radius)
