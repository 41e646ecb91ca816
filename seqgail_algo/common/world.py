"""Which CrowdNav world a model was trained in, and the check that an env is that world.

The env side owns what a world is (:data:`~crowdnav_env.config.WORLD_FIELDS` and
:meth:`~crowdnav_env.config.CrowdNavConfig.world_differences`); every learner's ``load`` calls
:func:`check_world` with the world it recorded.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.detection import crowdnav_of


def world_of(env: Any) -> CrowdNavConfig | None:
    """The config of the CrowdNav env behind ``env`` (an env, vector env or ``VecEnv``), or
    None for another env or none."""
    base = crowdnav_of(env) if env is not None else None
    return None if base is None else base.config


def check_world(
    trained: CrowdNavConfig | Mapping[str, Any] | None, env: Any, what: str = "the model"
) -> None:
    """``ValueError`` naming the differing fields when ``env`` is a CrowdNav env of another
    world than ``trained`` (a config or its ``asdict``; None: not recorded, nothing checked).
    """
    now = world_of(env)
    if trained is None or now is None:
        return
    if isinstance(trained, CrowdNavConfig):
        trained = dataclasses.asdict(trained)
    if not isinstance(trained, Mapping):
        raise ValueError(f"{what} records its training world as {type(trained).__name__}")
    diff = now.world_differences(trained)
    if diff:
        lines = ", ".join(f"{k}: model {a!r} vs env {b!r}" for k, (a, b) in diff.items())
        raise ValueError(
            f"{what} was trained in another world than the env ({lines}); make the env with "
            "the options it was trained with, or pass allow_other_world=True"
        )
