"""Typed, validated options of :class:`crowdnav_env.env.CrowdNavEnv`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from crowdnav_env.scenarios import ON_GOAL_CHOICES, SCENARIOS, HumanParams
from crowdnav_env.scenarios.base import validate_scenario_options
from crowdnav_env.splits import SPLITS

OBSERVATION_MODES = ("flat", "dict")


@dataclass(frozen=True)
class CrowdNavConfig:
    """Every option of ``CrowdNav-v0`` (pass them to ``gym.make`` as keywords).

    :param scenario: scenario family: ``room``, ``circle_crossing``, ``square_crossing``,
        ``corridor`` or ``mixed``.
    :param n_humans: number of people, 0..50.
    :param scenario_options: family-specific options (see each generator's docstring).
    :param human_radius: person disc radius, m.
    :param human_speed: person preferred speed, m/s.
    :param randomize_attributes: random person speeds U(0.5, 1.5) m/s and radii U(0.3, 0.5) m.
    :param on_goal: what a person does at its goal: ``"stop"``, ``"new_goal"``, or ``None``
        for the family's default.
    :param robot_visible: people react to the robot (no crowd tape); default False.
    :param robot_radius: robot disc radius, m.
    :param robot_speed: robot preferred speed, m/s.
    :param dt: time step, s.
    :param time_limit: episode length, s. ``None``: taken from the ``TimeLimit`` wrapper's
        ``max_episode_steps`` (100 steps = 25 s for the registered ids).
    :param n_headings: headings of the action lattice, evenly spaced from the goal direction.
    :param speed_fractions: step lengths of the lattice as fractions of ``robot_speed * dt``.
    :param sensor_range: people farther than this (m, centre to centre) are not observed.
    :param k_nearest: people slots in the observation (nearest first, zero padded).
    :param n_rays: range rays to static obstacles, evenly spaced from the goal direction.
    :param ray_range: maximum ray length, m.
    :param observation: ``"flat"`` (a Box) or ``"dict"`` (adds a local costmap image).
    :param costmap_size: costmap side in cells (``observation="dict"``).
    :param costmap_resolution: costmap cell size, m.
    :param success_reward: reward on reaching the goal.
    :param collision_penalty: reward on a collision (negative).
    :param discomfort_dist: gap below which the discomfort penalty applies, m.
    :param discomfort_penalty_factor: discomfort reward is (gap - discomfort_dist) * factor * dt.
    :param progress_coef: potential-based shaping: coef * (previous - current goal distance),
        per metre. 0.1 lets PPO learn (the progress terms of a straight run total about the
        success reward times 0.8 on the 8 m crossing).
    :param seed_split: seed range ``reset()`` draws scenario seeds from when no
        ``options={"scenario_seed": ...}`` is given: ``train``, ``validation`` or ``test``.
    :param tape_chunk: frames of crowd simulated per lazy extension of the tape.
    """

    scenario: str = "room"
    n_humans: int = 5
    scenario_options: Mapping[str, Any] = field(default_factory=dict)
    human_radius: float = 0.3
    human_speed: float = 1.0
    randomize_attributes: bool = False
    on_goal: str | None = None
    robot_visible: bool = False
    robot_radius: float = 0.3
    robot_speed: float = 1.0
    dt: float = 0.25
    time_limit: float | None = None
    n_headings: int = 16
    speed_fractions: tuple[float, ...] = (0.5, 1.0)
    sensor_range: float = float("inf")
    k_nearest: int = 5
    n_rays: int = 16
    ray_range: float = 4.0
    observation: str = "flat"
    costmap_size: int = 32
    costmap_resolution: float = 0.2
    success_reward: float = 1.0
    collision_penalty: float = -0.25
    discomfort_dist: float = 0.2
    discomfort_penalty_factor: float = 0.5
    progress_coef: float = 0.1
    seed_split: str = "train"
    tape_chunk: int = 16

    @classmethod
    def from_kwargs(cls, kwargs: Mapping[str, Any]) -> CrowdNavConfig:
        """Build a config, raising ``ValueError`` for unknown keys (listing the valid ones)."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown CrowdNav option(s) {unknown}; valid options: {valid}")
        kw = dict(kwargs)
        if "speed_fractions" in kw:
            kw["speed_fractions"] = tuple(float(v) for v in kw["speed_fractions"])
        return cls(**kw)

    def __post_init__(self) -> None:
        object.__setattr__(self, "scenario_options", dict(self.scenario_options))
        errors = list(self._errors())
        if errors:
            raise ValueError("invalid CrowdNav config: " + "; ".join(errors))

    def _errors(self):
        if self.scenario not in SCENARIOS:
            yield f"scenario must be one of {sorted(SCENARIOS)}, got {self.scenario!r}"
        else:
            try:
                validate_scenario_options(self.scenario, self.scenario_options)
            except ValueError as e:
                yield str(e)
        if not isinstance(self.n_humans, int) or not 0 <= self.n_humans <= 50:
            yield f"n_humans must be an int in 0..50, got {self.n_humans!r}"
        for name in (
            "human_radius",
            "human_speed",
            "robot_radius",
            "robot_speed",
            "dt",
            "ray_range",
            "costmap_resolution",
            "sensor_range",
        ):
            if not getattr(self, name) > 0:
                yield f"{name} must be > 0, got {getattr(self, name)!r}"
        if self.on_goal is not None and self.on_goal not in ON_GOAL_CHOICES:
            yield f"on_goal must be one of {ON_GOAL_CHOICES} or None, got {self.on_goal!r}"
        if self.time_limit is not None and not self.time_limit >= self.dt:
            yield f"time_limit must be >= dt ({self.dt} s) or None, got {self.time_limit!r}"
        for name, lo in (
            ("n_headings", 1),
            ("k_nearest", 0),
            ("n_rays", 0),
            ("costmap_size", 4),
            ("tape_chunk", 1),
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or v < lo:
                yield f"{name} must be an int >= {lo}, got {v!r}"
        fr = self.speed_fractions
        if not fr or any(not 0 < f <= 2 for f in fr) or len(set(fr)) != len(fr):
            yield f"speed_fractions must be distinct values in (0, 2], got {fr!r}"
        if self.observation not in OBSERVATION_MODES:
            yield f"observation must be one of {OBSERVATION_MODES}, got {self.observation!r}"
        if self.collision_penalty > 0:
            yield f"collision_penalty must be <= 0, got {self.collision_penalty}"
        if self.discomfort_dist < 0 or self.discomfort_penalty_factor < 0 or self.progress_coef < 0:
            yield "discomfort_dist, discomfort_penalty_factor and progress_coef must be >= 0"
        if self.seed_split not in SPLITS:
            yield f"seed_split must be one of {sorted(SPLITS)}, got {self.seed_split!r}"

    @property
    def human_params(self) -> HumanParams:
        return HumanParams(
            n_humans=self.n_humans,
            human_radius=self.human_radius,
            human_speed=self.human_speed,
            randomize_attributes=self.randomize_attributes,
            on_goal=self.on_goal,
            robot_radius=self.robot_radius,
            robot_speed=self.robot_speed,
        )

    @property
    def n_actions(self) -> int:
        return self.n_headings * len(self.speed_fractions) + 1
