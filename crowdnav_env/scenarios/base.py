"""The immutable :class:`Scenario`, the common parameters and the scenario registry."""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from crowdnav_env.scenarios.seeds import seeded_generator
from crowdnav_env.static_map import StaticMap

ON_GOAL_CHOICES = ("stop", "new_goal")


class HumanParams(NamedTuple):
    """Parameters shared by every scenario family.

    :param n_humans: number of people (0..50).
    :param human_radius: disc radius of a person, m.
    :param human_speed: preferred walking speed, m/s.
    :param randomize_attributes: draw each person's speed from U(0.5, 1.5) m/s and radius
        from U(0.3, 0.5) m (CrowdNav's ``randomize_attributes``).
    :param on_goal: ``"stop"`` (stand at the goal) or ``"new_goal"`` (walk on to a new one);
        ``None`` takes the family's default.
    :param robot_radius: robot disc radius, m.
    :param robot_speed: robot preferred speed, m/s.
    """

    n_humans: int = 5
    human_radius: float = 0.3
    human_speed: float = 1.0
    randomize_attributes: bool = False
    on_goal: str | None = None
    robot_radius: float = 0.3
    robot_speed: float = 1.0


def _readonly(a: Any, dtype: Any = np.float64) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Scenario:
    """One episode's world, fully determined by (family, seed, options).

    Obstacles are convex polygons (counter-clockwise corner arrays). People walk through
    their ``human_waypoints`` in order (``on_goal="new_goal"`` cycles through them;
    ``"stop"`` halts at the first); a person with speed 0 stands still. A person's heading
    at frame 0 (what the features' asymmetric f2 reads) points to its first waypoint, and a
    standing person keeps it: the ``upo`` family faces its standing people the way their
    images show with a first waypoint 1 cm ahead. All arrays are read-only.
    """

    family: str
    seed: int
    bounds: np.ndarray  # (4,) xmin, ymin, xmax, ymax of the region the robot may occupy
    obstacles: tuple[np.ndarray, ...]
    robot_start: np.ndarray
    robot_goal: np.ndarray
    robot_radius: float
    robot_speed: float
    human_starts: np.ndarray  # (H, 2)
    human_waypoints: np.ndarray  # (H, W, 2)
    human_radii: np.ndarray  # (H,)
    human_speeds: np.ndarray  # (H,)
    on_goal: str
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "bounds", _readonly(self.bounds))
        set_(self, "obstacles", tuple(_readonly(p) for p in self.obstacles))
        for name in ("robot_start", "robot_goal", "human_starts", "human_waypoints"):
            set_(self, name, _readonly(getattr(self, name)))
        set_(self, "human_radii", _readonly(self.human_radii))
        set_(self, "human_speeds", _readonly(self.human_speeds))
        h = len(self.human_starts)
        if self.human_starts.shape != (h, 2) or self.human_waypoints.shape[::2] != (h, 2):
            raise ValueError("human_starts must be (H, 2) and human_waypoints (H, W, 2)")
        if self.on_goal not in ON_GOAL_CHOICES:
            raise ValueError(f"on_goal must be one of {ON_GOAL_CHOICES}, got {self.on_goal!r}")
        for poly in self.obstacles:
            if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
                raise ValueError("each obstacle must be a (k >= 3, 2) polygon")

    @property
    def n_humans(self) -> int:
        return len(self.human_starts)

    @cached_property
    def static_map(self) -> StaticMap:
        """The obstacles and arena box with vectorised clearance queries."""
        return StaticMap(self.obstacles, self.bounds)


ScenarioGenerator = Callable[..., Scenario]
#: Checks a family's options (every option, defaults filled in): yields one message per error.
OptionsCheck = Callable[[Mapping[str, Any]], Iterator[str]]
SCENARIOS: dict[str, ScenarioGenerator] = {}
_OPTION_CHECKS: dict[str, OptionsCheck] = {}
#: (family, repr of the sorted options) of options found valid: an env checks the same
#: options at every reset (about 10 us). repr tells 1, 1.0, True and lists from tuples apart.
_VALID_OPTIONS: set[tuple[str, str]] = set()


def register_scenario(
    name: str, check: OptionsCheck | None = None
) -> Callable[[ScenarioGenerator], ScenarioGenerator]:
    """Decorator adding a generator ``fn(rng, seed, params, **options) -> Scenario``.

    :param check: validates the family's options (types, ranges, bounds) before anything is
        generated; called with every option (defaults filled in), it yields error messages.
    """

    def deco(fn: ScenarioGenerator) -> ScenarioGenerator:
        SCENARIOS[name] = fn
        if check is not None:
            _OPTION_CHECKS[name] = check
        _VALID_OPTIONS.clear()
        return fn

    return deco


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


def number_error(
    name: str, v: Any, lo: float, hi: float, unit: str = "", low_open: bool = False
) -> str | None:
    """The message for an option that is not a finite number in ``[lo, hi]`` (``(lo, hi]``
    with ``low_open``), else None."""
    if _is_number(v) and math.isfinite(v) and (lo < v if low_open else lo <= v) and v <= hi:
        return None
    where = f"{'(' if low_open else '['}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")
    return f"{name} must be a finite number in {where}, got {v!r}"


def range_error(
    name: str, v: Any, lo: float, hi: float, unit: str = "", integer: bool = False
) -> str | None:
    """The message for an option that is not a pair ``(a, b)`` with ``lo <= a <= b <= hi``
    (ints with ``integer``, else finite numbers; ``lo < a`` for numbers), else None."""
    ok = (
        isinstance(v, tuple | list | np.ndarray)
        and len(v) == 2
        and all(
            isinstance(x, int | np.integer) and not isinstance(x, bool)
            if integer
            else _is_number(x) and math.isfinite(x)
            for x in v
        )
    )
    if ok and (lo <= v[0] if integer else lo < v[0]) and v[0] <= v[1] <= hi:
        return None
    kind = "ints" if integer else "numbers"
    bound = f"{lo:g} <= lo" if integer else f"{lo:g} < lo"
    return (
        f"{name} must be a pair of {kind} (lo, hi) with {bound} <= hi <= {hi:g}"
        + (f" {unit}" if unit else "")
        + f", got {v!r}"
    )


def scenario_option_names(family: str) -> list[str]:
    """The keyword options a scenario family accepts."""
    return list(_option_names(SCENARIOS[family]))


@functools.cache
def _option_names(fn: ScenarioGenerator) -> tuple[str, ...]:
    sig = inspect.signature(fn)
    return tuple(n for n, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY)


@functools.cache
def _option_defaults(fn: ScenarioGenerator) -> dict[str, Any]:
    sig = inspect.signature(fn)
    return {n: sig.parameters[n].default for n in _option_names(fn)}


def _options_key(family: str, options: Any) -> tuple[str, str] | None:
    try:
        return (family, repr(sorted(options.items())))
    except (AttributeError, TypeError):  # not a mapping, or keys that do not sort
        return None


def validate_scenario_options(family: str, options: Mapping[str, Any]) -> None:
    """Raise ``ValueError`` for an unknown family or option (naming the valid ones) or an
    invalid option value (its type, range or bound, checked by the family's ``check``)."""
    key = _options_key(family, options)
    if key in _VALID_OPTIONS:
        return
    if family not in SCENARIOS:
        raise ValueError(f"unknown scenario {family!r}; valid: {sorted(SCENARIOS)}")
    if not isinstance(options, Mapping):
        raise ValueError(f"scenario_options must be a dict, got {options!r}")
    valid = scenario_option_names(family)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for scenario {family!r}; valid: {valid}")
    check = _OPTION_CHECKS.get(family)
    if check is not None:
        errors = list(check({**_option_defaults(SCENARIOS[family]), **options}))
        if errors:
            raise ValueError(f"invalid options for scenario {family!r}: " + "; ".join(errors))
    if key is not None and len(_VALID_OPTIONS) < 1024:
        _VALID_OPTIONS.add(key)


def make_scenario(
    family: str,
    seed: int,
    params: HumanParams | None = None,
    options: Mapping[str, Any] | None = None,
) -> Scenario:
    """Generate the scenario of ``family`` for ``seed`` (deterministic)."""
    options = dict(options or {})
    validate_scenario_options(family, options)
    params = params or HumanParams()
    if not 0 <= params.n_humans <= 50:
        raise ValueError(f"n_humans must be in 0..50, got {params.n_humans}")
    if params.on_goal is not None and params.on_goal not in ON_GOAL_CHOICES:
        raise ValueError(
            f"on_goal must be one of {ON_GOAL_CHOICES} or None, got {params.on_goal!r}"
        )
    # = np.random.default_rng(np.random.SeedSequence([seed, family key])), bit for bit
    rng = seeded_generator(int(seed), _family_key(family))
    return SCENARIOS[family](rng, int(seed), params, **options)


def _family_key(family: str) -> int:
    # A stable (process-independent) integer per family; Python's str hash is salted.
    return int.from_bytes(family.encode()[:8].ljust(8, b"\0"), "little")
