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

import functools
from collections.abc import Callable
from typing import Generic, NamedTuple, TypeVar

import numpy as np

from crowdnav_env import libm, safety_kernels
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.geodesic import GoalDistanceField
from crowdnav_env.scenarios import Scenario
from crowdnav_env.sim import world_kernels
from crowdnav_env.sim.tape import TapeFrames

#: The tape type of a :class:`CrowdWorld`: the episode's :class:`CrowdTape` (the env's
#: world) or a forecast (:class:`~crowdnav_env.sim.predicted.PredictedTape`).
TapeT = TypeVar("TapeT", bound=TapeFrames)

#: Collision codes of :attr:`Transition.collision`.
NO_COLLISION, HUMAN_COLLISION, OBSTACLE_COLLISION = 0, 1, 2
COLLISION_NAMES = {NO_COLLISION: None, HUMAN_COLLISION: "human", OBSTACLE_COLLISION: "obstacle"}
#: Values per observed person: x, y, vx, vy (robot frame), gap (m), present flag.
PERSON_FEATURES = 6
REWARD_TERMS = ("success", "collision", "discomfort", "progress")
COSTMAP_CHANNELS = ("obstacles", "people", "people_vx", "people_vy", "goal")
#: Bound of the ``cost_to_go`` slots' per-candidate change, in longest steps.
COST_TO_GO_CLIP = 2.0
#: Range of the ``predicted_gaps`` slots, m.
GAP_RANGE = (-1.0, 2.0)


def action_lattice(config: CrowdNavConfig) -> np.ndarray:
    """(n, 2) action end points relative to the robot in the goal-aligned frame (m).

    Action ``i * n_headings + k`` is step length ``speed_fractions[i] * robot_speed * dt``
    along heading ``2 pi k / n_headings``; the last action (0, 0) is "stay".
    """
    return lattice_and_reach(config)[0]


def lattice_and_reach(config: CrowdNavConfig) -> tuple[np.ndarray, float]:
    """:func:`action_lattice` (a fresh copy) and its longest step, m."""
    c = config
    lattice, reach = _lattice(c.n_headings, tuple(c.speed_fractions), c.robot_speed, c.dt)
    return lattice.copy(), reach


@functools.lru_cache(maxsize=64)
def _lattice(
    n_headings: int, speed_fractions: tuple[float, ...], robot_speed: float, dt: float
) -> tuple[np.ndarray, float]:
    """:func:`action_lattice` and its longest step, computed once per process (callers copy)."""
    angles = 2 * np.pi * np.arange(n_headings) / n_headings
    radii = np.asarray(speed_fractions) * robot_speed * dt
    ring = radii[:, None, None] * np.stack(libm.cos_sin(angles), -1)[None]
    lattice = np.concatenate([ring.reshape(-1, 2), np.zeros((1, 2))])
    return lattice, float(np.linalg.norm(lattice, axis=1).max())


@functools.lru_cache(maxsize=64)
def _ray_directions(n_rays: int) -> np.ndarray:
    """(R, 2) unit ray directions in the goal-aligned frame (callers copy)."""
    ray_angles = 2 * np.pi * np.arange(n_rays) / max(n_rays, 1)
    return np.stack(libm.cos_sin(ray_angles), -1)


def ray_directions(n_rays: int) -> np.ndarray:
    """(R, 2) unit directions of the obstacle rays in the goal-aligned frame."""
    return _ray_directions(n_rays).copy()


def reward_params(config: CrowdNavConfig) -> np.ndarray:
    """The reward kernel's parameters (success reward, collision penalty, discomfort
    distance, discomfort penalty per m and step, progress coefficient)."""
    c = config
    return np.array(
        [
            c.success_reward,
            c.collision_penalty,
            c.discomfort_dist,
            c.discomfort_penalty_factor * c.dt,
            c.progress_coef,
        ]
    )


class Transition(NamedTuple):
    """Outcome of moving each robot of a batch along one lattice action for one step."""

    positions: np.ndarray  # (B, 2) end points
    collision: np.ndarray  # (B,) int8 collision code
    min_gap: np.ndarray  # (B,) smallest surface gap to a person during the step, m
    success: np.ndarray  # (B,) reached the goal without collision
    goal_distance: np.ndarray  # (B,) distance to the goal at the end, m
    reward: np.ndarray | None = None  # (B,) the env's reward for the step
    reward_terms: np.ndarray | None = None  # (B, 4) its terms, in REWARD_TERMS order


def reward_terms(terms: np.ndarray) -> dict[str, np.ndarray]:
    """Name the columns of a (B, 4) reward-terms array (:data:`REWARD_TERMS`)."""
    return dict(zip(REWARD_TERMS, terms.T, strict=True))


class CrowdWorld(Generic[TapeT]):
    """Batched observations, masks, transitions and rewards for one scenario and tape.

    :param scenario: the episode's world.
    :param tape: the crowd's frames (simulated lazily, or recorded when the robot is visible).
    :param config: the env options (lattice, sensor, observation, reward).
    :param horizon: episode length in steps (for the time-left slot).
    :param human_radii: (H,) radii of the tape's people (default the scenario's; a predicted
        world, :func:`crowdnav_env.sim.predicted.predicted_world`, holds only the people the
        robot sees).

    Any tape with :class:`~crowdnav_env.sim.tape.TapeFrames`' read interface serves: the
    episode's :class:`CrowdTape` or :class:`~crowdnav_env.sim.predicted.PredictedTape`'s
    constant-velocity forecast.
    """

    def __init__(
        self,
        scenario: Scenario,
        tape: TapeT,
        config: CrowdNavConfig,
        horizon: int,
        human_radii: np.ndarray | None = None,
    ) -> None:
        self.scenario = scenario
        self.tape = tape
        self.config = config
        self.horizon = int(horizon)
        c = config
        #: (n, 2) lattice in the goal-aligned frame (see :func:`action_lattice`).
        self.lattice, self.max_step = lattice_and_reach(c)
        self._ray_local = ray_directions(c.n_rays)
        smap = scenario.static_map
        self._seg_a, self._seg_b = smap.seg_a, smap.seg_b
        self._goal = np.asarray(scenario.robot_goal)
        self._reward_params = reward_params(c)
        self._robot_r = float(scenario.robot_radius)
        radii = scenario.human_radii if human_radii is None else human_radii
        self._human_r = np.ascontiguousarray(radii, dtype=np.float64)
        if self._human_r.shape != (tape.positions.shape[1],):
            raise ValueError(
                f"human_radii must be ({tape.positions.shape[1]},): one per person of the "
                f"tape, got shape {self._human_r.shape}"
            )
        #: Length of the flat observation.
        self.obs_dim = flat_dim(c)

    # ----------------------------------------------------------------- frames and lattice
    def goal_frame(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cos and sin of the robot-to-goal direction and the goal distance, each (B,).

        At the goal itself (distance below 1e-9 m) the direction is +x of the world.
        """
        return world_kernels.goal_frames(_points(positions), self._goal)

    def candidate_points(self, positions: np.ndarray) -> np.ndarray:
        """World coordinates (B, n, 2) of every lattice action from ``positions``."""
        return world_kernels.candidate_points(_points(positions), self._goal, self.lattice)

    def action_masks(self, positions: np.ndarray) -> np.ndarray:
        """(B, n) bool: False where the swept robot disc would touch an obstacle or leave."""
        return world_kernels.action_masks(
            _points(positions),
            self._goal,
            self.lattice,
            self._seg_a,
            self._seg_b,
            self._robot_r,
            self.max_step,
        )

    # ----------------------------------------------------------------------- transitions
    def transition(
        self,
        positions: np.ndarray,
        actions: np.ndarray,
        steps: np.ndarray,
        *,
        validate: bool = True,
    ) -> Transition:
        """Move each robot along its action from frame ``steps`` to ``steps + 1``.

        Collisions are continuous: the robot moves along its segment while every person
        moves linearly between their tape frames, and the closest approach is checked.
        A static collision (a masked action) takes precedence over a human one.

        :param validate: check and convert the arrays and extend the tape (default). The env's
            own step passes False with (B, 2) float64 positions, (B,) int64 actions and steps
            whose next frame the tape already holds.
        """
        if not validate:
            return self._transition(positions, actions, steps)
        positions = _points(positions)
        steps = self._steps(steps, len(positions), ahead=1)
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape != (len(positions),) or (
            len(actions) and not 0 <= actions.min() <= actions.max() < len(self.lattice)
        ):
            raise ValueError(
                f"actions must be ({len(positions)},) ints in [0, {len(self.lattice)}), "
                f"got shape {actions.shape}"
            )
        return self._transition(positions, actions, steps)

    def _transition(
        self, positions: np.ndarray, actions: np.ndarray, steps: np.ndarray
    ) -> Transition:
        """:meth:`transition` on validated arrays (tape already extended)."""
        return Transition(
            *world_kernels.transition(
                positions,
                actions,
                steps,
                self._goal,
                self.lattice,
                self.tape.positions,
                self._human_r,
                self._robot_r,
                self._seg_a,
                self._seg_b,
                self._reward_params,
            )
        )

    def _steps(self, steps: np.ndarray, n: int, ahead: int = 0) -> np.ndarray:
        steps = np.asarray(steps, dtype=np.int64)
        if steps.shape != (n,):
            raise ValueError(f"steps must have shape ({n},), got {steps.shape}")
        if n and steps.min() < 0:
            raise ValueError("steps must be >= 0")
        if n:
            self.tape.ensure(int(steps.max()) + ahead)
        return steps

    def rewards(
        self, prev_goal_distance: np.ndarray, tr: Transition
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """CrowdNav's reward plus progress shaping from ``prev_goal_distance`` (B,) to the end
        of ``tr``: (total (B,), named terms). :meth:`transition` already returns both for
        progress measured from its start positions (``tr.reward``, ``tr.reward_terms``)."""
        total, terms = world_kernels.rewards(
            np.asarray(prev_goal_distance, dtype=np.float64),
            tr.goal_distance,
            tr.collision,
            tr.success,
            tr.min_gap,
            self._reward_params,
        )
        return total, reward_terms(terms)

    # ---------------------------------------------------------------------- observations
    def observe(
        self,
        positions: np.ndarray,
        last_displacements: np.ndarray,
        steps: np.ndarray,
        *,
        validate: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Flat observations (B, obs_dim) float32 and the action masks (B, n) bool.

        See :class:`crowdnav_env.env.CrowdNavEnv` for the slot table.

        :param validate: check and convert the arrays and extend the tape (default). The env's
            own step passes False with (B, 2) float64 arrays and (B,) int64 steps the tape
            already holds.
        """
        if not validate:
            return self._observe(positions, last_displacements, steps)
        positions = _points(positions)
        disp = _points(last_displacements)
        if disp.shape != positions.shape:
            raise ValueError(f"last_displacements must be {positions.shape}, got {disp.shape}")
        steps = self._steps(steps, len(positions))
        return self._observe(positions, disp, steps)

    def _observe(
        self, positions: np.ndarray, disp: np.ndarray, steps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`observe` on validated arrays (tape already extended)."""
        obs, masks = self._observe_base(positions, disp, steps)
        obs = append_candidate_slots(
            obs, self.config, self.lattice, lambda: self.cost_to_go(positions)
        )
        return obs, masks

    @functools.cached_property
    def goal_distance(self) -> GoalDistanceField:
        """The free-path length to the goal through the static map (built on first use)."""
        return GoalDistanceField.build(self.scenario.static_map, self._goal, self._robot_r)

    def cost_to_go(self, positions: np.ndarray) -> np.ndarray:
        """The ``cost_to_go`` slots (B, n + 1) float32 of ``positions``: the free-path length
        to the goal (m, capped at 100), then each candidate point's change of it in units of
        the longest step, clipped to +-:data:`COST_TO_GO_CLIP` (the cap where the point is cut
        off from the goal; 0 for every point where the robot itself is)."""
        return self.goal_distance.slots(
            _points(positions),
            self._goal,
            self.lattice,
            self.max_step,
            COST_TO_GO_CLIP,
            world_kernels.OBS_MAX_DISTANCE,
        )

    def _observe_base(
        self, positions: np.ndarray, disp: np.ndarray, steps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c = self.config
        return world_kernels.observe(
            positions,
            disp,
            steps,
            float(self.horizon),
            self._goal,
            self.tape.positions,
            self.tape.velocities,
            self._human_r,
            self._robot_r,
            float(c.sensor_range),
            c.k_nearest,
            self._ray_local,
            float(c.ray_range),
            self._seg_a,
            self._seg_b,
            self.lattice,
            self.max_step,
        )

    def costmap(self, positions: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Local goal-aligned image (B, 5, S, S) float32, channels :data:`COSTMAP_CHANNELS`.

        Row index grows along the robot frame's +x (towards the goal), column along +y;
        the robot sits at the centre. One compiled call for the whole batch (the numpy form
        is ``tests/reference.py``'s ``costmap``).
        """
        c = self.config
        positions = _points(positions)
        steps = self._steps(steps, len(positions))
        cos, sin, _ = self.goal_frame(positions)
        grid, gres, origin = self.scenario.static_map.occupancy
        return world_kernels.costmap(
            positions,
            cos,
            sin,
            self._goal.astype(np.float64),
            self._robot_r,
            self.tape.positions[steps],
            self.tape.velocities[steps],
            self._human_r.astype(np.float64),
            float(c.sensor_range),
            grid,
            float(gres),
            origin.astype(np.float64),
            int(c.costmap_size),
            float(c.costmap_resolution),
        )


def mask_slice_of(config: CrowdNavConfig) -> slice:
    """Where the action mask sits in the flat observation (the dict's ``"vector"``) of an env
    with this config: the ``n_actions`` slots after the rays (the last ones unless
    ``cost_to_go`` or ``predicted_gaps`` append theirs)."""
    dim = 4 + config.k_nearest * PERSON_FEATURES + config.n_rays
    return slice(dim, dim + config.n_actions)


def flat_dim(config: CrowdNavConfig) -> int:
    """Length of the flat observation of an env with ``config``: 4 + 6 K + R + n, plus
    n + 1 with ``cost_to_go`` and n with ``predicted_gaps``."""
    c = config
    extra = (c.n_actions + 1 if c.cost_to_go else 0) + (c.n_actions if c.predicted_gaps else 0)
    return mask_slice_of(c).stop + extra


def append_candidate_slots(
    obs: np.ndarray,
    config: CrowdNavConfig,
    lattice: np.ndarray,
    cost_to_go: Callable[[], np.ndarray],
) -> np.ndarray:
    """Flat observations ``obs`` (B, 4 + 6 K + R + n) with the config's per-candidate slots
    appended in their order: ``cost_to_go()`` (B, n + 1), then :func:`candidate_gaps`."""
    extra = []
    if config.cost_to_go:
        extra.append(cost_to_go())
    if config.predicted_gaps:
        extra.append(candidate_gaps(obs, config, lattice))
    return np.concatenate([obs, *extra], axis=1) if extra else obs


def candidate_gaps(obs: np.ndarray, config: CrowdNavConfig, lattice: np.ndarray) -> np.ndarray:
    """The ``predicted_gaps`` slots (B, n) float32 of flat observations ``obs`` (B, >= 4 + 6 K):
    each move's smallest predicted surface gap to the observed people over the config's
    ``gap_lookahead`` steps (``safety_kernels.predicted_gaps``), clipped to :data:`GAP_RANGE`
    (the top where nobody is observed)."""
    k = config.k_nearest
    people = np.ascontiguousarray(obs[:, 4 : 4 + k * PERSON_FEATURES], dtype=np.float64)
    dt = float(config.dt)
    gaps = safety_kernels.predicted_gaps(
        people.reshape(len(obs), k, PERSON_FEATURES), lattice, dt, config.gap_lookahead * dt
    )
    return np.clip(gaps, *GAP_RANGE).astype(np.float32)


def _points(a: np.ndarray) -> np.ndarray:
    """Validate and convert a (B, 2) array of points to contiguous float64."""
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"expected an array of 2-D points with shape (B, 2), got {arr.shape}")
    return arr
