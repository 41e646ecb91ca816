"""The open families' and the corridor's people made in compiled code.

:func:`open_people` gives the people :func:`~crowdnav_env.scenarios.make_scenario` gives for
a seed, bit for bit, without a Python object on the way: the scenario's generator is
:mod:`~crowdnav_env.scenarios.pcg64`'s, the attributes are ``human_attributes``' draws and
the placement takes one round of proposals per call of ``place_from_draws``, the draws of
one ``rng.random`` call per round (what ``place_people``'s windows of rounds amount to). A
vector env's batched resets call it for every env that resets in a step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crowdnav_env.geometry_kernels import jit
from crowdnav_env.scenarios import kernels, pcg64
from crowdnav_env.scenarios.base import SCENARIOS, HumanParams, _family_key
from crowdnav_env.scenarios.crossing import ROBOT_GOAL, ROBOT_START
from crowdnav_env.scenarios.sampling import BATCH, MAX_TRIES, SPAWN_GAP

#: The families :func:`open_people` makes, and their proposal layouts.
OPEN_FAMILIES = {
    "circle_crossing": kernels.CIRCLE,
    "square_crossing": kernels.SQUARE,
    "corridor": kernels.CORRIDOR,
}


@jit
def human_attributes(state, randomize, human_radius, human_speed, radii, speeds):
    """``sampling.human_attributes`` from ``state``: with ``randomize``,
    ``rng.uniform(0.3, 0.5, n)`` into ``radii`` then ``rng.uniform(0.5, 1.5, n)`` into
    ``speeds``; else the given radius and speed."""
    n = radii.shape[0]
    if randomize:
        for i in range(n):
            radii[i] = pcg64.uniform(state, 0.3, 0.5)
        for i in range(n):
            speeds[i] = pcg64.uniform(state, 0.5, 1.5)
    else:
        radii[:] = human_radius
        speeds[:] = human_speed


@jit
def corridor_size(length, width, n):
    """The corridor's length (grown so that ``n`` people fit) and its half length and width."""
    length = max(length, 4.0 + 1.6 * n / max(width - 0.8, 0.7))
    return length, length / 2, width / 2


@jit
def open_people(
    kind,
    seed,
    key,
    randomize,
    human_radius,
    human_speed,
    robot_radius,
    layout_size,
    arena_half_size,
    separate_goals,
    starts,
    goals,
    radii,
    speeds,
):
    """Family ``kind``'s people for scenario ``seed`` (family key ``key``) into ``starts``,
    ``goals``, ``radii`` and ``speeds`` (n people): ``layout_size`` is the circle's radius,
    the square's width or the corridor's width, ``arena_half_size`` the arena option's value
    (the corridor's: its length). Returns the arena's half size (the circle's grows it, as
    its family does; the corridor's length, grown likewise) and the people placed: fewer
    than n when one found no pair in ``MAX_TRIES`` proposals (the family raises then)."""
    entropy = np.empty(4, dtype=np.uint64)
    state = np.empty(4, dtype=np.uint64)
    pcg64.entropy_state(entropy[: pcg64.seed_words(seed, key, entropy)], state)
    return open_people_from(
        kind, state, randomize, human_radius, human_speed, robot_radius, layout_size,
        arena_half_size, separate_goals, starts, goals, radii, speeds,
    )  # fmt: skip


@jit
def open_people_from(
    kind,
    state,
    randomize,
    human_radius,
    human_speed,
    robot_radius,
    layout_size,
    arena_half_size,
    separate_goals,
    starts,
    goals,
    radii,
    speeds,
):
    """:func:`open_people` drawing from the PCG64 ``state`` (4,) (stepped in place)."""
    n = radii.shape[0]
    human_attributes(state, randomize, human_radius, human_speed, radii, speeds)
    if kind == kernels.CIRCLE:
        r_max = 0.3
        for i in range(n):
            r_max = max(r_max, radii[i])
        needed = n * (2 * r_max + SPAWN_GAP) * 1.3 / (2 * np.pi)
        radius = max(layout_size, needed)
        arena_half_size = max(arena_half_size, radius + 2.0)
        prm = np.array([radius, human_speed])
    else:
        prm = np.array([layout_size])
    robot_start = np.array([ROBOT_START[0], ROBOT_START[1]])
    robot_goal = np.array([ROBOT_GOAL[0], ROBOT_GOAL[1]])
    sides = np.zeros(n)
    if kind == kernels.CORRIDOR:  # the corridor family's proposals and robot
        arena_half_size, half_l, half_w = corridor_size(arena_half_size, layout_size, n)
        r_max = 0.3
        for i in range(n):
            r_max = max(r_max, radii[i])
            sides[i] = 1.0 if i % 2 == 0 else -1.0
        y0, y1 = -half_w + r_max + 0.05, half_w - r_max - 0.05
        prm = np.array([y0, y1, -half_l + 0.5, half_l - 0.5, half_l])
        robot_start[0], robot_start[1] = -half_l + 1.0, 0.0
        robot_goal[0], robot_goal[1] = half_l - 1.0, 0.0
    per_round = kernels.DRAWS_PER_PROPOSAL[kind] * BATCH
    draws = np.empty(per_round)
    min_clear = np.full(n, -np.inf)
    no_points, no_radii, no_polys = np.zeros((0, 2)), np.zeros(0), np.zeros(1, dtype=np.int64)
    for i in range(n):
        placed = i
        for _ in range(MAX_TRIES // BATCH):
            pcg64.fill_doubles(state, draws)
            placed = kernels.place_from_draws(
                draws,
                kind,
                prm,
                sides,
                BATCH,
                i,
                starts,
                goals,
                radii,
                robot_start,
                robot_goal,
                robot_radius,
                SPAWN_GAP,
                no_points,
                no_radii,
                separate_goals,
                min_clear,
                np.zeros(4),
                no_points,
                no_points,
                no_polys,
                no_points,
                no_points,
            )
            if placed > i:
                break
        if placed == i:
            return arena_half_size, i
    return arena_half_size, n


def open_family_arguments(
    family: str, params: HumanParams, options: dict[str, Any]
) -> tuple[int, int, float, float, bool]:
    """:func:`open_people`'s kind, family key, layout size, arena option and goal rule for
    ``family`` with scenario ``options`` (their defaults filled in)."""
    import inspect

    defaults = {
        k: p.default
        for k, p in inspect.signature(SCENARIOS[family]).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    given = {**defaults, **options}
    if family == "corridor":  # people who walk on may share goal areas
        separate = (params.on_goal or "new_goal") == "stop"
        return (
            OPEN_FAMILIES[family],
            _family_key(family),
            float(given["width"]),
            float(given["length"]),
            separate,
        )
    size = given["circle_radius"] if family == "circle_crossing" else given["square_width"]
    return (
        OPEN_FAMILIES[family],
        _family_key(family),
        float(size),
        float(given["arena_half_size"]),
        True,
    )
