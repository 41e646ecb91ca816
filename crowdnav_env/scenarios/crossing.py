"""CrowdNav's open-space families: ``circle_crossing`` and ``square_crossing``.

The robot goes from (0, -4) to (0, 4); there are no static obstacles, only the arena box.
With ``on_goal="new_goal"`` people walk back and forth between their start and goal.
"""

from __future__ import annotations

import numpy as np

from crowdnav_env.scenarios.base import HumanParams, Scenario, register_scenario
from crowdnav_env.scenarios.sampling import SPAWN_GAP, human_attributes, place_people

ROBOT_START = np.array([0.0, -4.0])
ROBOT_GOAL = np.array([0.0, 4.0])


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


@register_scenario("circle_crossing")
def circle_crossing(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    circle_radius: float = 4.0,
    arena_half_size: float = 7.0,
) -> Scenario:
    """People start on a circle and walk to the diametrically opposite point (CrowdNav).

    :param circle_radius: circle radius, m; grown automatically when the people would not
        fit on it (about 0.8 m of circumference per person).
    :param arena_half_size: the arena is the square [-s, s]^2, m; grown to keep 2 m around
        the circle.
    """
    radii, speeds = human_attributes(rng, params)
    needed = params.n_humans * (2 * radii.max(initial=0.3) + SPAWN_GAP) * 1.3 / (2 * np.pi)
    radius = max(circle_radius, needed)
    arena_half_size = max(arena_half_size, radius + 2.0)

    def pair(r: np.random.Generator, _: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        angle = r.random(k) * 2 * np.pi
        noise = (r.random((k, 2)) - 0.5) * params.human_speed
        start = radius * np.stack([np.cos(angle), np.sin(angle)], axis=1) + noise
        return start, -start

    starts, goals = place_people(
        rng, radii, pair, ROBOT_START, ROBOT_GOAL, params.robot_radius, "circle_crossing"
    )
    options = {"circle_radius": circle_radius, "arena_half_size": arena_half_size}
    return _open_scenario(
        "circle_crossing", seed, params, starts, goals, radii, speeds, arena_half_size, options
    )


@register_scenario("square_crossing")
def square_crossing(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    square_width: float = 10.0,
    arena_half_size: float = 7.0,
) -> Scenario:
    """People start on one side of a square and cross to a random point on the other (CrowdNav).

    :param square_width: side of the square people start and end in, m.
    :param arena_half_size: the arena is the square [-s, s]^2, m.
    """
    if square_width / 2 > arena_half_size:
        raise ValueError("square_width / 2 must not exceed arena_half_size")
    radii, speeds = human_attributes(rng, params)

    def pair(r: np.random.Generator, _: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        sign = np.where(r.random(k) > 0.5, -1.0, 1.0)
        u = r.random((k, 4))
        start = np.stack([u[:, 0] * square_width * 0.5 * sign, (u[:, 1] - 0.5) * square_width], 1)
        goal = np.stack([u[:, 2] * square_width * 0.5 * -sign, (u[:, 3] - 0.5) * square_width], 1)
        return start, goal

    starts, goals = place_people(
        rng, radii, pair, ROBOT_START, ROBOT_GOAL, params.robot_radius, "square_crossing"
    )
    options = {"square_width": square_width, "arena_half_size": arena_half_size}
    return _open_scenario(
        "square_crossing", seed, params, starts, goals, radii, speeds, arena_half_size, options
    )
