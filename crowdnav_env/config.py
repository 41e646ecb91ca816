"""Typed, validated options of :class:`crowdnav_env.env.CrowdNavEnv`."""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crowdnav_env.scenarios import ON_GOAL_CHOICES, SCENARIOS, HumanParams
from crowdnav_env.scenarios.base import validate_scenario_options
from crowdnav_env.splits import SPLITS

OBSERVATION_MODES = ("flat", "dict")
_POSITIVE = (
    "human_radius",
    "human_speed",
    "robot_radius",
    "robot_speed",
    "dt",
    "ray_range",
    "costmap_resolution",
    "sensor_range",
)
_FLOATS = (
    *_POSITIVE,
    "success_reward",
    "collision_penalty",
    "discomfort_dist",
    "discomfort_penalty_factor",
    "progress_coef",
)
#: Integer options and their (minimum, maximum). ``costmap_size`` 256: a step takes ~20 ms and
#: an observation 1.3 MB (400: ~50 ms and 3.2 MB, 6.5 GB for a 2048-step rollout buffer); the
#: others keep the observation and the action lattice small (there are at most 50 people).
_INTS = {
    "n_headings": (1, 360),
    "k_nearest": (0, 50),
    "n_rays": (0, 360),
    "costmap_size": (4, 256),
    "tape_chunk": (1, 4096),
    "gap_lookahead": (1, 100),
}
#: At most this many step lengths in the action lattice.
MAX_SPEED_FRACTIONS = 16


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


@dataclass(frozen=True)
class CrowdNavConfig:
    """Every option of ``CrowdNav-v0`` (pass them to ``gym.make`` as keywords).

    :param scenario: scenario family: ``room``, ``circle_crossing``, ``square_crossing``,
        ``corridor``, ``mixed`` or ``upo`` (the UPO scans).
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
    :param time_limit: episode length, s, for a ``CrowdNavEnv`` built directly (``None``:
        25 s). Under ``gym.make`` the ``TimeLimit``'s ``max_episode_steps`` sets the length
        (100 steps for the registered ids); a ``time_limit`` that contradicts it raises.
    :param n_headings: headings of the action lattice, evenly spaced from the goal direction
        (1..360).
    :param speed_fractions: step lengths of the lattice as fractions of ``robot_speed * dt``
        (1..16 distinct values in (0, 2]).
    :param sensor_range: people farther than this (m, centre to centre) are not observed.
    :param k_nearest: people slots in the observation (nearest first, zero padded), 0..50.
    :param n_rays: range rays to static obstacles, evenly spaced from the goal direction,
        0..360.
    :param ray_range: maximum ray length, m.
    :param observation: ``"flat"`` (a Box) or ``"dict"`` (adds a local costmap image).
    :param costmap_size: costmap side in cells (``observation="dict"``), 4..256.
    :param costmap_resolution: costmap cell size, m.
    :param cost_to_go: append the free-path length to the goal through the static map
        (``crowdnav_env.geodesic``) at the robot and at each candidate point, as ``n + 1``
        slots after the action mask (see the env's slot table).
    :param predicted_gaps: append each candidate point's smallest surface gap to the observed
        people over the next ``gap_lookahead`` steps, all moving at constant velocity (the
        safety layer's prediction), m, clipped to [-1, 2], as ``n`` slots after those.
    :param gap_lookahead: the look-ahead of ``predicted_gaps``, steps, 1..100.
    :param success_reward: reward on reaching the goal.
    :param collision_penalty: reward on a collision (negative).
    :param discomfort_dist: gap below which the discomfort penalty applies, m.
    :param discomfort_penalty_factor: discomfort reward is (gap - discomfort_dist) * factor * dt.
    :param progress_coef: progress shaping, per metre: coef * (previous - current goal
        distance), the difference of the potential -coef * distance (the undiscounted form:
        an episode's terms add up to coef * (start - final distance)). Default 0.25: with it
        MaskablePPO reaches the goal in 73% of test crossings after 150k steps (3 seeds),
        against 59% at 0.1 and 0% without shaping (``benchmarks/ppo_shaping.py``).
    :param seed_split: seed range ``reset()`` draws scenario seeds from when no
        ``options={"scenario_seed": ...}`` is given: ``train``, ``validation`` or ``test``.
    :param tape_chunk: frames of crowd simulated per lazy extension of the tape, 1..4096.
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
    costmap_size: int = 40
    costmap_resolution: float = 0.2
    cost_to_go: bool = False
    predicted_gaps: bool = False
    gap_lookahead: int = 2
    success_reward: float = 1.0
    collision_penalty: float = -0.25
    discomfort_dist: float = 0.2
    discomfort_penalty_factor: float = 0.5
    progress_coef: float = 0.25
    seed_split: str = "train"
    tape_chunk: int = 16

    @classmethod
    def from_kwargs(cls, kwargs: Mapping[str, Any]) -> CrowdNavConfig:
        """Build a config, raising ``ValueError`` for unknown keys (listing the valid ones)."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown CrowdNav option(s) {unknown}; valid options: {valid}")
        return cls(**kwargs)

    def __post_init__(self) -> None:
        type_errors = list(self._type_errors())
        if type_errors:
            raise ValueError("invalid CrowdNav config: " + "; ".join(type_errors))
        set_ = object.__setattr__
        set_(self, "scenario_options", dict(self.scenario_options))
        set_(self, "speed_fractions", tuple(float(f) for f in self.speed_fractions))
        for name in _FLOATS:
            set_(self, name, float(getattr(self, name)))
        if self.time_limit is not None:
            set_(self, "time_limit", float(self.time_limit))
        errors = list(self._errors())
        if errors:
            raise ValueError("invalid CrowdNav config: " + "; ".join(errors))

    def _type_errors(self) -> Iterator[str]:
        for name in _FLOATS:
            if not _is_real(getattr(self, name)):
                yield f"{name} must be a number, got {getattr(self, name)!r}"
        if self.time_limit is not None and not _is_real(self.time_limit):
            yield f"time_limit must be a number of seconds or None, got {self.time_limit!r}"
        if not isinstance(self.n_humans, (int, np.integer)) or isinstance(self.n_humans, bool):
            yield f"n_humans must be an int in 0..50, got {self.n_humans!r}"
        for name, (lo, hi) in _INTS.items():
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool):
                yield f"{name} must be an int in {lo}..{hi}, got {v!r}"
        for name in (
            "randomize_attributes",
            "robot_visible",
            "cost_to_go",
            "predicted_gaps",
        ):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                yield f"{name} must be True or False, got {getattr(self, name)!r}"
        for name in ("scenario", "observation", "seed_split"):
            if not isinstance(getattr(self, name), str):
                yield f"{name} must be a string, got {getattr(self, name)!r}"
        if not isinstance(self.scenario_options, Mapping):
            yield f"scenario_options must be a dict, got {self.scenario_options!r}"
        fr = self.speed_fractions
        if (
            isinstance(fr, (str, bytes))
            or not isinstance(fr, Sequence | np.ndarray)
            or not all(_is_real(f) for f in fr)
        ):
            yield f"speed_fractions must be a sequence of numbers, got {fr!r}"

    def _errors(self) -> Iterator[str]:
        for name in _FLOATS:
            if not math.isfinite(getattr(self, name)) and name != "sensor_range":
                yield f"{name} must be finite, got {getattr(self, name)!r}"
        if self.scenario not in SCENARIOS:
            yield f"scenario must be one of {sorted(SCENARIOS)}, got {self.scenario!r}"
        else:
            try:
                validate_scenario_options(self.scenario, self.scenario_options)
            except ValueError as e:
                yield str(e)
        if not 0 <= self.n_humans <= 50:
            yield f"n_humans must be an int in 0..50, got {self.n_humans!r}"
        for name in _POSITIVE:
            if not getattr(self, name) > 0:
                yield f"{name} must be > 0, got {getattr(self, name)!r}"
        if self.on_goal is not None and self.on_goal not in ON_GOAL_CHOICES:
            yield f"on_goal must be one of {ON_GOAL_CHOICES} or None, got {self.on_goal!r}"
        if self.time_limit is not None and not self.dt <= self.time_limit < math.inf:
            yield f"time_limit must be >= dt ({self.dt} s) or None, got {self.time_limit!r}"
        for name, (lo, hi) in _INTS.items():
            if not lo <= getattr(self, name) <= hi:
                yield f"{name} must be an int in {lo}..{hi}, got {getattr(self, name)!r}"
        fr = self.speed_fractions
        if (
            not fr
            or len(fr) > MAX_SPEED_FRACTIONS
            or any(not 0 < f <= 2 for f in fr)
            or len(set(fr)) != len(fr)
        ):
            yield (
                f"speed_fractions must be 1..{MAX_SPEED_FRACTIONS} distinct values in (0, 2], "
                f"got {fr!r}"
            )
        if self.observation not in OBSERVATION_MODES:
            yield f"observation must be one of {OBSERVATION_MODES}, got {self.observation!r}"
        if self.collision_penalty > 0:
            yield f"collision_penalty must be <= 0, got {self.collision_penalty}"
        for name in ("discomfort_dist", "discomfort_penalty_factor", "progress_coef"):
            if getattr(self, name) < 0:
                yield f"{name} must be >= 0, got {getattr(self, name)}"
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

    def world_differences(self, other: Mapping[str, Any]) -> dict[str, tuple[Any, Any]]:
        """The :data:`WORLD_FIELDS` where ``other`` (another config's ``asdict``, or a
        dataset's recorded ``env_config``) differs from this config, as
        ``{field: (theirs, ours)}``; fields ``other`` does not record are not compared."""
        ours = dataclasses.asdict(self)
        return {
            k: (other[k], ours[k])
            for k in WORLD_FIELDS
            if k in other and _comparable(other[k]) != _comparable(ours[k])
        }


#: The config fields that define a world: the scenarios, the crowd, the robot and the action
#: lattice. Two envs that agree on them replay the same scenario seeds identically (rewards,
#: rendering, the observation type and the seed split may differ).
WORLD_FIELDS = (
    "scenario",
    "n_humans",
    "scenario_options",
    "human_radius",
    "human_speed",
    "randomize_attributes",
    "on_goal",
    "robot_visible",
    "robot_radius",
    "robot_speed",
    "dt",
    "n_headings",
    "speed_fractions",
    "sensor_range",
    "k_nearest",
    "n_rays",
    "ray_range",
)


def _comparable(v: Any) -> Any:
    """A config value as JSON records it (tuples as lists, infinities as "inf")."""
    if isinstance(v, tuple | list):
        return [_comparable(x) for x in v]
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return v


def options_markdown() -> str:
    """The option table of docs/environment.md (name, default, meaning), from the class docs."""
    doc = inspect.getdoc(CrowdNavConfig) or ""
    params = dict(re.findall(r":param (\w+): (.*?)(?=\n:param|\Z)", doc, re.S))
    rows = ["| option | default | meaning |", "|---|---|---|"]
    for f in dataclasses.fields(CrowdNavConfig):
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            raise TypeError(f"CrowdNavConfig.{f.name} has no default")
        text = " ".join(params.get(f.name, "").split()).replace("``", "`").replace("|", "\\|")
        rows.append(f"| `{f.name}` | `{default!r}` | {text} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(options_markdown())
