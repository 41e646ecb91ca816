"""Agents that act in the env without learning: reference policies and the demonstrator registry.

The registry also names highway-env's demonstrators, which live with the rest of that domain in
the package :mod:`crowdnav_highway` (the ``highway`` extra) and are imported only when asked for.
"""

from crowdnav_env.agents.demonstrators import (
    DEMONSTRATORS,
    Demonstrator,
    default_demonstrator,
    get_demonstrator_factory,
    make_demonstrator,
    register_demonstrator,
)
from crowdnav_env.agents.policies import GoalSeekingPolicy

__all__ = [
    "DEMONSTRATORS",
    "Demonstrator",
    "GoalSeekingPolicy",
    "default_demonstrator",
    "get_demonstrator_factory",
    "make_demonstrator",
    "register_demonstrator",
]
