"""``room``: a walled room with random furniture and people walking between random points."""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from crowdnav_env.geometry import box_polygon
from crowdnav_env.scenarios import pcg64, room_kernels
from crowdnav_env.scenarios.base import (
    HumanParams,
    Scenario,
    _family_key,
    number_error,
    range_error,
    register_scenario,
)
from crowdnav_env.scenarios.room_kernels import MAX_FURNITURE, N_WAYPOINTS
from crowdnav_env.scenarios.sampling import ScenarioGenerationError

WALL_THICKNESS = 0.2
#: Bounds of room_size, m: a 50 m room takes ~12 ms a reset and ~0.25 s a first expert plan
#: (100 m: ~1 s; 1e5 m asked for a 3.2 TiB path-existence grid).
ROOM_SIZE = (4.0, 50.0)


def _check(options: Mapping[str, Any]) -> Iterator[str]:
    size = options["room_size"]
    size_err = number_error("room_size", size, *ROOM_SIZE, "m")
    side = size if size_err is None else ROOM_SIZE[1]
    errors = [
        size_err,
        range_error("n_furniture", options["n_furniture"], 0, MAX_FURNITURE, integer=True),
        range_error("furniture_size", options["furniture_size"], 0.0, side, "m"),
        number_error("min_separation", options["min_separation"], 0.0, 0.9 * side * 2**0.5, "m"),
        number_error("group_fraction", options["group_fraction"], 0.0, 1.0),
    ]
    yield from (e for e in errors if e is not None)


@functools.lru_cache(maxsize=16)
def _walls(half: float) -> tuple[np.ndarray, ...]:
    """The four wall boxes around a room of half side ``half`` (cached, so read-only;
    Scenario copies them)."""
    t, size = WALL_THICKNESS, 2 * half + 2 * WALL_THICKNESS
    walls = (
        box_polygon(0.0, half + t / 2, size, t),
        box_polygon(0.0, -half - t / 2, size, t),
        box_polygon(half + t / 2, 0.0, t, size),
        box_polygon(-half - t / 2, 0.0, t, size),
    )
    for wall in walls:
        wall.setflags(write=False)
    return walls


def scene_attributes(params: HumanParams, n_standing: int) -> tuple[bool, float, float, float, int]:
    """:func:`~crowdnav_env.scenarios.room_kernels.room_scene`'s people attributes."""
    return (
        bool(params.randomize_attributes),
        float(params.human_radius),
        float(params.human_speed),
        float(params.robot_radius),
        int(n_standing),
    )


def scene_options(
    room_size: float,
    n_furniture: tuple[int, int],
    furniture_size: tuple[float, float],
    min_separation: float,
) -> tuple[float, tuple[int, int], tuple[float, float], float]:
    """:func:`~crowdnav_env.scenarios.room_kernels.room_scene`'s options: (half side,
    (lo, hi) boxes, (lo, hi) box sides, min separation)."""
    lo, hi = (int(v) for v in n_furniture)
    return (
        room_size / 2,
        (lo, hi),
        (float(furniture_size[0]), float(furniture_size[1])),
        float(min_separation),
    )


def room_arguments(
    params: HumanParams, options: dict[str, Any]
) -> tuple[int, tuple[bool, float, float, float, int], tuple[Any, ...], np.ndarray]:
    """What a vector env's batched room resets hand
    :func:`~crowdnav_env.scenarios.room_kernels.room_scene` for ``params`` and scenario
    ``options`` (defaults filled in): the family key, the attributes, the options and the
    walls (4, 4, 2)."""
    import inspect

    given = {
        k: p.default
        for k, p in inspect.signature(room).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    given.update(options)
    n_standing = round(given["group_fraction"] * params.n_humans)
    return (
        _family_key("room"),
        scene_attributes(params, n_standing),
        scene_options(
            given["room_size"],
            given["n_furniture"],
            given["furniture_size"],
            given["min_separation"],
        ),
        np.array(_walls(given["room_size"] / 2)),
    )


def failure(outcome: int, n: int, n_standing: int, placed: int) -> str:
    """Why :func:`~crowdnav_env.scenarios.room_kernels.room_scene` made no scenario of ``n``
    people (``n_standing`` standing), its ``outcome`` and walkers ``placed``."""
    if outcome == room_kernels.NO_LAYOUT:
        return "could not draw a room layout with a feasible robot path"
    if outcome == room_kernels.NO_GROUP_SPACE:
        return "no free space for a standing group in the room"
    if outcome == room_kernels.NO_GROUPS:
        return f"could not place {n_standing} standing people in the room"
    return (
        f"could not place {n - n_standing} people in room without overlaps "
        f"(placed {placed}); use fewer people or a larger space"
    )


@register_scenario("room", check=_check)
def room(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    room_size: float = 10.0,
    n_furniture: tuple[int, int] = (2, 5),
    furniture_size: tuple[float, float] = (0.4, 2.0),
    min_separation: float = 6.0,
    group_fraction: float = 0.0,
) -> Scenario:
    """Square walled room, random boxes (furniture), random robot start and goal.

    Layouts are redrawn until a path for the robot (a disc of its radius) exists from start
    to goal. Walking people move in straight, obstacle-free legs between random free
    waypoints (``on_goal="new_goal"`` by default: they keep walking).

    :param room_size: inner side of the room, m, in [4, 50].
    :param n_furniture: inclusive range (lo, hi) of the number of boxes, 0 <= lo <= hi <= 50.
    :param furniture_size: range (lo, hi) of box side lengths, m, 0 < lo <= hi <= room_size.
    :param min_separation: minimum robot start-to-goal distance, m, in
        [0, 0.9 * room_size * sqrt(2)].
    :param group_fraction: fraction of the people standing still in groups of 2-3, in [0, 1].

    The options are checked (``ValueError``) by ``make_scenario`` and ``gym.make``. The
    scenario is made in one compiled call
    (:func:`~crowdnav_env.scenarios.room_kernels.room_scene`) from ``rng``'s PCG64 state,
    which it then hands back to ``rng``.
    """
    half = room_size / 2
    bounds = np.array([-half, -half, half, half])
    n = params.n_humans
    n_standing = round(group_fraction * n)
    robot, furniture = np.zeros((2, 2)), np.zeros((MAX_FURNITURE, 4, 2))
    starts, waypoints = np.zeros((n, 2)), np.zeros((n, N_WAYPOINTS, 2))
    radii, speeds = np.zeros(n), np.zeros(n)
    # the whole generator in one compiled call, on the generator's state (handed back after)
    state, half_buf = pcg64.state_of(rng)
    outcome, n_boxes, placed = room_kernels.room_scene(
        state,
        half_buf,
        scene_attributes(params, n_standing),
        scene_options(room_size, n_furniture, furniture_size, min_separation),
        robot,
        furniture,
        starts,
        waypoints,
        radii,
        speeds,
    )
    pcg64.set_state(rng, state, half_buf)
    if outcome != room_kernels.OK:
        raise ScenarioGenerationError(failure(outcome, n, n_standing, placed))
    return Scenario(
        family="room",
        seed=seed,
        bounds=bounds,
        obstacles=_walls(half) + tuple(furniture[:n_boxes]),
        robot_start=robot[0],
        robot_goal=robot[1],
        robot_radius=params.robot_radius,
        robot_speed=params.robot_speed,
        human_starts=starts,
        human_waypoints=waypoints,
        human_radii=radii,
        human_speeds=speeds,
        on_goal=params.on_goal or "new_goal",
        options={
            "room_size": room_size,
            "n_furniture": tuple(n_furniture),
            "furniture_size": tuple(furniture_size),
            "min_separation": min_separation,
            "group_fraction": group_fraction,
        },
    )
