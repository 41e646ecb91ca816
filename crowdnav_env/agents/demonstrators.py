"""Demonstrators: the experts whose episodes become demonstration datasets.

A demonstrator is driven by :func:`crowdnav_env.datasets.generate_demonstrations` one episode
at a time::

    obs, info = env.reset(options={"scenario_seed": s})
    demonstrator.reset(env)
    while not done:
        action = demonstrator.act(env, obs)   # may read env.unwrapped (scenario, people now)
        demonstrator.last_path               # (T, 2) its latest plan, world coordinates
        demonstrator.last_planning_time      # seconds spent planning in that act() (0 if none)
        obs, reward, terminated, truncated, info = env.step(action)

Demonstrators are made by name from :data:`DEMONSTRATORS` (``name -> factory(**kwargs)``).
Add one with :func:`register_demonstrator`; the factory may be given lazily as a
``"module:attribute"`` string, imported on first use (and in every worker process), e.g.
``register_demonstrator("rrtstar", "crowdnav_env.planning.rrtstar:RRTStarDemonstrator")``.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from crowdnav_env.agents.policies import GoalSeekingPolicy
from crowdnav_env.env import unwrapped_crowdnav


@runtime_checkable
class Demonstrator(Protocol):
    """What dataset generation needs from an expert."""

    #: Algorithm name, e.g. ``"goal-seeking"``, ``"rrtstar"`` (the dataset's algorithm_name).
    name: str
    #: JSON-serialisable settings (cost weights, planner budget, ...), stored in the dataset.
    metadata: dict
    #: (T, 2) float: the continuous path of the latest plan, world coordinates.
    last_path: np.ndarray
    #: Seconds spent planning during the last ``act()`` (0 when it reused an old plan).
    last_planning_time: float

    def reset(self, env: gym.Env) -> None:
        """Start an episode; called right after ``env.reset(...)``."""
        ...

    def act(self, env: gym.Env, observation: Any) -> int:
        """The action for this step (may read ``env.unwrapped``)."""
        ...


#: Demonstrator factories by name: ``DEMONSTRATORS[name](**kwargs) -> Demonstrator``.
#: A value may also be a lazy ``"module:attribute"`` string (see :func:`get_demonstrator_factory`).
DEMONSTRATORS: dict[str, Callable[..., Demonstrator] | str] = {}


def register_demonstrator(
    name: str, factory: Callable[..., Demonstrator] | str, *, replace: bool = False
) -> None:
    """Make ``factory`` available as ``name`` (``crowdnav demos generate --policy name``).

    :param factory: a callable returning a :class:`Demonstrator`, or a ``"module:attribute"``
        string naming one (imported when first used, so registering costs no import). For
        parallel generation the factory must be importable by name in a fresh process (a
        module-level class or function, or such a string), not a lambda.
    :param replace: allow replacing an existing entry (else ``ValueError``).
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"demonstrator name must be a non-empty string, got {name!r}")
    if isinstance(factory, str):
        if factory.count(":") != 1:
            raise ValueError(f"a lazy factory must be 'module:attribute', got {factory!r}")
    elif not callable(factory):
        raise TypeError(f"factory must be callable or a 'module:attribute' string: {factory!r}")
    if name in DEMONSTRATORS and not replace and DEMONSTRATORS[name] is not factory:
        raise ValueError(f"demonstrator {name!r} is already registered (pass replace=True)")
    DEMONSTRATORS[name] = factory


def get_demonstrator_factory(name: str) -> Callable[..., Demonstrator]:
    """The factory registered as ``name`` (lazy strings are imported and cached)."""
    if name not in DEMONSTRATORS:
        raise ValueError(
            f"unknown demonstrator {name!r}; registered: {sorted(DEMONSTRATORS)} "
            "(add one with crowdnav_env.agents.demonstrators.register_demonstrator)"
        )
    factory = DEMONSTRATORS[name]
    if isinstance(factory, str):
        factory = _import_factory(factory)
        DEMONSTRATORS[name] = factory
    return factory


def make_demonstrator(name: str, **kwargs: Any) -> Demonstrator:
    """Build the demonstrator registered as ``name`` with ``kwargs``."""
    demo = get_demonstrator_factory(name)(**kwargs)
    missing = [
        a
        for a in ("name", "metadata", "reset", "act", "last_path", "last_planning_time")
        if not hasattr(demo, a)
    ]
    if missing:
        raise TypeError(f"demonstrator {name!r} lacks {missing} (see Demonstrator)")
    return demo


def default_demonstrator() -> str | None:
    """``"rrtstar"`` when registered, else None (the caller must choose)."""
    return "rrtstar" if "rrtstar" in DEMONSTRATORS else None


def _import_factory(spec: str) -> Callable[..., Demonstrator]:
    module, _, attr = spec.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class GoalSeekingDemonstrator:
    """:class:`~crowdnav_env.agents.policies.GoalSeekingPolicy` as a demonstrator.

    Its "plan" is the straight segment from the robot to the goal (``last_path``, (2, 2)),
    and ``last_planning_time`` is the wall time of the policy's ``predict``.

    :param avoid_people: dodge people predicted one step ahead at constant velocity.
    :param margin: required gap to a predicted person, m.
    """

    name = "goal-seeking"

    def __init__(self, avoid_people: bool = True, margin: float = 0.1) -> None:
        self.avoid_people = bool(avoid_people)
        self.margin = float(margin)
        self.metadata = {"avoid_people": self.avoid_people, "margin": self.margin}
        self.last_path = np.zeros((0, 2))
        self.last_planning_time = 0.0
        self._policy: GoalSeekingPolicy | None = None

    def reset(self, env: gym.Env) -> None:
        config = unwrapped_crowdnav(env).config
        if self._policy is None or self._policy.config != config:
            self._policy = GoalSeekingPolicy(
                config, avoid_people=self.avoid_people, margin=self.margin
            )
        self.last_path = np.zeros((0, 2))
        self.last_planning_time = 0.0

    def act(self, env: gym.Env, observation: Any) -> int:
        if self._policy is None:
            raise RuntimeError("call reset(env) after env.reset() before act()")
        u = unwrapped_crowdnav(env)
        started = time.perf_counter()
        action, _ = self._policy.predict(observation, deterministic=True)
        self.last_planning_time = time.perf_counter() - started
        self.last_path = np.stack(
            [u.robot_position, np.asarray(u.scenario.robot_goal, dtype=np.float64)]
        )
        return int(action)


register_demonstrator("goal-seeking", GoalSeekingDemonstrator)
# The RRT* expert (imported on first use, also in worker processes).
register_demonstrator("rrtstar", "crowdnav_env.planning.expert:RRTStarExpert")
# The UPO labels, followed on the action lattice (``upo`` scenarios only).
register_demonstrator("upo-label", "crowdnav_env.planning.label_follower:UpoLabelFollower")
# highway-env's drivers (need the `highway` extra; importing them registers its env ids).
register_demonstrator("highway-idm", "crowdnav_highway.expert:IDMExpert")
register_demonstrator("highway-lookahead", "crowdnav_highway.expert:LookaheadExpert")
