"""``corridor``: a walled corridor with two-way pedestrian flow; the robot walks its length."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from crowdnav_env.geometry import box_polygon
from crowdnav_env.scenarios.base import HumanParams, Scenario, number_error, register_scenario
from crowdnav_env.scenarios.sampling import Proposals, human_attributes, place_people

WALL_THICKNESS = 0.2
#: Bounds of the options, m.
LENGTH = (6.0, 200.0)
WIDTH = (1.5, 20.0)


def _check(options: Mapping[str, Any]) -> Iterator[str]:
    for name, (lo, hi) in (("length", LENGTH), ("width", WIDTH)):
        err = number_error(name, options[name], lo, hi, "m")
        if err:
            yield err


@register_scenario("corridor", check=_check)
def corridor(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    length: float = 14.0,
    width: float = 4.0,
) -> Scenario:
    """Walls at y = +-width/2; people walk along x in both directions (alternating).

    The robot goes from (-length/2 + 1, 0) to (length/2 - 1, 0). With the default
    ``on_goal="new_goal"`` people turn round at the end and walk back.

    :param length: corridor length, m, in [6, 200]; grown automatically so that the people
        fit (about 1.6 m^2 each).
    :param width: corridor width, m, in [1.5, 20].
    """
    length = max(length, 4.0 + 1.6 * params.n_humans / max(width - 0.8, 0.7))
    half_l, half_w = length / 2, width / 2
    robot_start = np.array([-half_l + 1.0, 0.0])
    robot_goal = np.array([half_l - 1.0, 0.0])
    radii, speeds = human_attributes(rng, params)
    directions = np.where(np.arange(params.n_humans) % 2 == 0, 1.0, -1.0)
    rmax = radii.max(initial=0.3)

    # start: a uniform point along the corridor; goal: towards the end the person walks to
    proposals = Proposals.corridor(
        (-half_w + rmax + 0.05, half_w - rmax - 0.05),
        (-half_l + 0.5, half_l - 0.5),
        half_l,
        directions,
    )
    on_goal = params.on_goal or "new_goal"
    # People who walk on may share goal areas; people who stop there may not.
    starts, goals = place_people(
        rng,
        radii,
        proposals,
        robot_start,
        robot_goal,
        params.robot_radius,
        "corridor",
        separate_goals=on_goal == "stop",
    )
    back = goals.copy()
    back[:, 0] = -goals[:, 0]
    walls = (
        box_polygon(0.0, half_w + WALL_THICKNESS / 2, length, WALL_THICKNESS),
        box_polygon(0.0, -half_w - WALL_THICKNESS / 2, length, WALL_THICKNESS),
    )
    return Scenario(
        family="corridor",
        seed=seed,
        bounds=np.array([-half_l, -half_w, half_l, half_w]),
        obstacles=walls,
        robot_start=robot_start,
        robot_goal=robot_goal,
        robot_radius=params.robot_radius,
        robot_speed=params.robot_speed,
        human_starts=starts,
        human_waypoints=np.stack([goals, back], axis=1),
        human_radii=radii,
        human_speeds=speeds,
        on_goal=on_goal,
        options={"length": length, "width": width},
    )
