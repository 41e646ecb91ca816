"""The UPO labels as a demonstrator: their paths followed on the env's action lattice.

In a ``upo`` scenario (:mod:`crowdnav_env.scenarios.upo`) the demonstrator reads the label of
the scenario's image as a polyline (:func:`~crowdnav_env.scenarios.upo_labels.label_polyline`)
and steers along it as the RRT* expert steers along its plan
(:func:`~crowdnav_env.planning.expert.path_action`): each step, the allowed action whose point
is closest to the polyline's point one step ahead of the robot. It never replans and ignores
the people (the label is the demonstration), so a label that passes closer to a person than
the two radii ends in a collision.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.planning.expert import path_action
from crowdnav_env.scenarios import upo, upo_labels


class UpoLabelFollower:
    """Follows the label of a ``upo`` scenario's image (module docstring); the dataset
    ``Demonstrator`` interface (``reset(env)``, ``act(env, obs)``, ``last_path``, the label
    polyline in world coordinates, and ``last_planning_time``, always 0)."""

    name = "upo-label"

    def __init__(self, set_name: str | None = None) -> None:
        """:param set_name: the UPO set it follows (then its metadata lists the set's images
        in seed order, binding a dataset's scenario seeds to files); None: any."""
        self.set_name = set_name
        self.metadata: dict[str, Any] = {
            "algorithm": "upo-label",
            "set": set_name,
            "files": None if set_name is None else list(upo.set_images(set_name)),
            "polyline": (
                f"shortest 8-connected path through the label pixels >= "
                f"{upo_labels.PATH_THRESHOLD}, Douglas-Peucker within {upo_labels.SIMPLIFY} m"
            ),
            "steering": "allowed action closest to the polyline point one step ahead",
        }
        self.last_path = np.zeros((0, 2))
        self.last_planning_time = 0.0

    def reset(self, env: gym.Env) -> None:
        """Read the label of the scenario's image (``ValueError`` for another family)."""
        scenario = unwrapped_crowdnav(env).scenario
        if scenario.family != "upo" or not {"set", "file"} <= set(scenario.options):
            raise ValueError(
                f"UpoLabelFollower follows the labels of 'upo' scenarios, not {scenario.family!r}"
            )
        if self.set_name is not None and scenario.options["set"] != self.set_name:
            raise ValueError(
                f"this follower follows {self.set_name!r}, the scenario is of "
                f"{scenario.options['set']!r}"
            )
        self.last_path = upo_labels.label_polyline(
            scenario.options["set"], scenario.options["file"]
        )

    def act(self, env: gym.Env, observation: Any = None) -> int:
        """The lattice action along the label polyline."""
        if not len(self.last_path):
            raise RuntimeError("call reset(env) after env.reset() before act()")
        u = unwrapped_crowdnav(env)
        return path_action(u, self.last_path, u.robot_position)
