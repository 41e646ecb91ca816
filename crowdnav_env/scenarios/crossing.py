"""CrowdNav's open-space families: ``circle_crossing`` and ``square_crossing``.

The robot goes from (0, -4) to (0, 4); there are no static obstacles, only the arena box.
With ``on_goal="new_goal"`` people walk back and forth between their start and goal.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from crowdnav_env.scenarios.base import HumanParams, Scenario, number_error, register_scenario
from crowdnav_env.scenarios.sampling import SPAWN_GAP, Proposals, human_attributes, place_people

ROBOT_START = np.array([0.0, -4.0])
ROBOT_GOAL = np.array([0.0, 4.0])
#: Bounds of the arena half size, m: room for the robot's start and goal at y = -+4, and at
#: most a 100 m square (the planner's 5 cm clearance grid then has 4 M cells, ~0.15 s a plan).
ARENA_HALF_SIZE = (5.0, 50.0)


def _check_arena(options: Mapping[str, Any]) -> Iterator[str]:
    err = number_error("arena_half_size", options["arena_half_size"], *ARENA_HALF_SIZE, "m")
    if err:
        yield err


def _check_circle(options: Mapping[str, Any]) -> Iterator[str]:
    yield from _check_arena(options)
    err = number_error(
        "circle_radius", options["circle_radius"], 0.0, ARENA_HALF_SIZE[1] - 2.0, "m", True
    )
    if err:
        yield err


def _check_square(options: Mapping[str, Any]) -> Iterator[str]:
    arena = list(_check_arena(options))
    yield from arena
    width = options["square_width"]
    hi = 2 * options["arena_half_size"] if not arena else 2 * ARENA_HALF_SIZE[1]
    err = number_error("square_width", width, 0.0, hi, "m", low_open=True)
    if err:
        yield err + ("" if arena else " (square_width / 2 must not exceed arena_half_size)")


def _open_scenario(
    family: str,
    seed: int,
    params: HumanParams,
    starts: np.ndarray,
    goals: np.ndarray,
    radii: np.ndarray,
    speeds: np.ndarray,
    half_size: float,
    options: dict,
) -> Scenario:
    return Scenario(
        family=family,
        seed=seed,
        bounds=np.array([-half_size, -half_size, half_size, half_size]),
        obstacles=(),
        robot_start=ROBOT_START,
        robot_goal=ROBOT_GOAL,
        robot_radius=params.robot_radius,
        robot_speed=params.robot_speed,
        human_starts=starts,
        human_waypoints=np.stack([goals, starts], axis=1),
        human_radii=radii,
        human_speeds=speeds,
        on_goal=params.on_goal or "stop",
        options=options,
    )


@register_scenario("circle_crossing", check=_check_circle)
def circle_crossing(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    circle_radius: float = 4.0,
    arena_half_size: float = 7.0,
) -> Scenario:
    """People start on a circle and walk to the diametrically opposite point (CrowdNav).

    :param circle_radius: circle radius, m, in (0, 48]; grown automatically when the people
        would not fit on it (about 0.8 m of circumference per person).
    :param arena_half_size: the arena is the square [-s, s]^2, m, s in [5, 50]; grown to keep
        2 m around the circle.
    """
    radii, speeds = human_attributes(rng, params)
    needed = params.n_humans * (2 * radii.max(initial=0.3) + SPAWN_GAP) * 1.3 / (2 * np.pi)
    radius = max(circle_radius, needed)
    arena_half_size = max(arena_half_size, radius + 2.0)

    # start: a point of the circle plus uniform noise of +-human_speed / 2; goal: -start
    proposals = Proposals.circle(radius, params.human_speed)
    starts, goals = place_people(
        rng, radii, proposals, ROBOT_START, ROBOT_GOAL, params.robot_radius, "circle_crossing"
    )
    options = {"circle_radius": circle_radius, "arena_half_size": arena_half_size}
    return _open_scenario(
        "circle_crossing", seed, params, starts, goals, radii, speeds, arena_half_size, options
    )


@register_scenario("square_crossing", check=_check_square)
def square_crossing(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    square_width: float = 10.0,
    arena_half_size: float = 7.0,
) -> Scenario:
    """People start on one side of a square and cross to a random point on the other (CrowdNav).

    :param square_width: side of the square people start and end in, m, in (0, 2 s].
    :param arena_half_size: the arena is the square [-s, s]^2, m, s in [5, 50].
    """
    radii, speeds = human_attributes(rng, params)

    # start: a uniform point of a random half of the square; goal: one of the other half
    starts, goals = place_people(
        rng,
        radii,
        Proposals.square(square_width),
        ROBOT_START,
        ROBOT_GOAL,
        params.robot_radius,
        "square_crossing",
    )
    options = {"square_width": square_width, "arena_half_size": arena_half_size}
    return _open_scenario(
        "square_crossing", seed, params, starts, goals, radii, speeds, arena_half_size, options
    )
