"""Shared pieces of the scenario generators: attributes, spawn rejection, path existence."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from crowdnav_env.scenarios import kernels
from crowdnav_env.scenarios.base import HumanParams
from crowdnav_env.static_map import StaticMap

#: Extra gap kept between spawned discs (CrowdNav's discomfort distance), m.
SPAWN_GAP = 0.2
MAX_TRIES = 2000


class ScenarioGenerationError(RuntimeError, ValueError):
    """A generator could not place everything (e.g. too many people for the space).

    Also a ``ValueError``: it means options that do not fit together (raised at ``reset()``,
    for the scenario seed being drawn), and the command line reports it in one line."""


def uniform_points(
    rng: np.random.Generator, low: np.ndarray, high: np.ndarray, k: int
) -> np.ndarray:
    """``rng.uniform(low, high, (k, 2))`` for 2-vector bounds, bit for bit and from the same
    draws, at a third of its cost (its argument checks and a broadcast over the 2-wide axis
    took about 10 us a call, as much as the rest of a rejection round)."""
    return kernels.scale_rows(rng.random((k, 2)), low, high - low)


def human_attributes(
    rng: np.random.Generator, params: HumanParams
) -> tuple[np.ndarray, np.ndarray]:
    """Radii and preferred speeds of ``params.n_humans`` people."""
    n = params.n_humans
    if params.randomize_attributes:
        return rng.uniform(0.3, 0.5, n), rng.uniform(0.5, 1.5, n)
    return np.full(n, params.human_radius), np.full(n, params.human_speed)


#: Proposals drawn per rejection round (checked in one compiled call).
BATCH = 16
#: People whose first rounds are drawn and placed in one compiled call.
WINDOW = 16

#: The static-map arguments of ``place_from_draws`` when no clearance is required.
_NO_MAP = (
    np.zeros(4),
    np.zeros((0, 2)),
    np.zeros((0, 2)),
    np.zeros(1, dtype=np.int64),
    np.zeros((0, 2)),
    np.zeros((0, 2)),
)


@dataclass(frozen=True)
class Proposals:
    """How a family proposes (start, goal) pairs from uniform draws, compiled in
    :func:`~crowdnav_env.scenarios.kernels.place_from_draws` (``kernels._proposals`` gives
    each layout's expressions; ``tests/reference.py`` the numpy ones they equal).

    :param kind: ``kernels.CIRCLE``, ``SQUARE``, ``BOX`` or ``CORRIDOR``.
    :param params: the layout's numbers (circle: radius, speed; square: width; box: x0, y0,
        x1, y1; corridor: y_low, y_high, x_low, x_high, half_length).
    :param sides: per person, the corridor's walking direction (+-1; None elsewhere).
    """

    kind: int
    params: tuple[float, ...]
    sides: np.ndarray | None = None

    @classmethod
    def circle(cls, radius: float, speed: float) -> Proposals:
        """Starts on a circle with noise of ``speed``, goals opposite (CrowdNav)."""
        return cls(kernels.CIRCLE, (radius, speed))

    @classmethod
    def square(cls, width: float) -> Proposals:
        """Starts on one side of a square of ``width``, goals on the other (CrowdNav)."""
        return cls(kernels.SQUARE, (width,))

    @classmethod
    def box(cls, bounds: np.ndarray) -> Proposals:
        """Uniform points of ``bounds`` (x0, y0, x1, y1), start = goal."""
        return cls(kernels.BOX, tuple(float(b) for b in bounds))

    @classmethod
    def corridor(
        cls,
        y_range: tuple[float, float],
        x_range: tuple[float, float],
        half_length: float,
        sides: np.ndarray,
    ) -> Proposals:
        """Starts along a corridor, goals towards its ends by each person's side."""
        return cls(kernels.CORRIDOR, (*y_range, *x_range, half_length), sides)


def place_people(
    rng: np.random.Generator,
    radii: np.ndarray,
    proposals: Proposals,
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    robot_radius: float,
    what: str,
    occupied: np.ndarray | None = None,
    occupied_radii: np.ndarray | None = None,
    separate_goals: bool = True,
    static_map: StaticMap | None = None,
    start_clearance: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rejection-sample a (start, goal) pair per person, CrowdNav style: rounds of BATCH
    ``proposals`` per person, the first acceptable one taken.

    A start must keep ``r_i + r_j + SPAWN_GAP`` from every other start, from the robot's
    start and from the ``occupied`` discs (e.g. people standing still), and a goal the same
    from every other goal (if ``separate_goals``) and the robot's goal. With a
    ``static_map``, the start of person ``i`` must also have a static clearance (0 where
    blocked) of at least ``start_clearance[i]`` (tested only for the proposals reached).

    The draws are those of one ``rng.random`` call per round, person after person. To make
    one compiled call for many people, the first rounds of the next WINDOW people are drawn
    at once; when a person's round finds no pair, the generator is stepped back over the
    later people's draws (``advance``) so that person's next round draws next, as in a loop
    of one call per round (generators without ``advance`` draw one round per call).
    """
    n = len(radii)
    starts, goals = np.zeros((n, 2)), np.zeros((n, 2))
    args = _proposal_arguments(proposals, n)
    rest = _placement_arguments(
        starts,
        goals,
        radii,
        robot_start,
        robot_goal,
        robot_radius,
        occupied,
        occupied_radii,
        separate_goals,
        static_map,
        start_clearance,
    )
    _place_in_rounds(rng, n, proposals.kind, args, rest, what)
    return starts, goals


def _proposal_arguments(proposals: Proposals, n: int) -> tuple[int, np.ndarray, np.ndarray, int]:
    """The kernel's arguments describing ``proposals`` for ``n`` people (kind, parameters,
    sides, BATCH)."""
    sides = np.zeros(n) if proposals.sides is None else np.asarray(proposals.sides, float)
    return (
        proposals.kind,
        np.asarray(proposals.params, dtype=np.float64),
        sides,
        BATCH,
    )


def _placement_arguments(
    starts: np.ndarray,
    goals: np.ndarray,
    radii: np.ndarray,
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    robot_radius: float,
    occupied: np.ndarray | None,
    occupied_radii: np.ndarray | None,
    separate_goals: bool,
    static_map: StaticMap | None,
    start_clearance: np.ndarray | None,
) -> tuple[Any, ...]:
    """The kernel's arguments after the draws and the proposals: the output arrays
    ``starts`` and ``goals`` (filled in place), the people, the robot, the occupied discs,
    the goal rule and the static map's clearance test (see :func:`place_people`)."""
    n = len(radii)
    occ = np.zeros((0, 2)) if occupied is None else np.asarray(occupied, dtype=np.float64)
    occ_r = np.zeros(0) if occupied_radii is None else np.asarray(occupied_radii, dtype=np.float64)
    if static_map is None:
        smap_args = _NO_MAP
        min_clear = np.full(n, -np.inf)
    else:
        smap_args = (*static_map.blocked_args, static_map.seg_a, static_map.seg_b)
        min_clear = np.asarray(start_clearance, dtype=np.float64)
    return (
        starts,
        goals,
        np.asarray(radii, dtype=np.float64),
        np.asarray(robot_start, dtype=np.float64),
        np.asarray(robot_goal, dtype=np.float64),
        float(robot_radius),
        SPAWN_GAP,
        occ,
        occ_r,
        separate_goals,
        min_clear,
        *smap_args,
    )


def _place_in_rounds(
    rng: np.random.Generator,
    n: int,
    kind: int,
    args: tuple[int, np.ndarray, np.ndarray, int],
    rest: tuple[Any, ...],
    what: str,
) -> None:
    """Run the placement kernel on rounds of draws until all ``n`` people are placed (the
    draws of the next WINDOW people at once, stepped back when a round fails; see
    :func:`place_people`).

    :raises ScenarioGenerationError: a person found no pair in MAX_TRIES proposals.
    """
    bitgen = rng.bit_generator
    window = WINDOW if hasattr(bitgen, "advance") else 1
    per_round = kernels.DRAWS_PER_PROPOSAL[kind] * BATCH
    failed = np.zeros(n, dtype=np.int64)
    placed = 0
    while placed < n:
        ahead = min(n - placed, window)
        nxt = kernels.place_from_draws(rng.random(per_round * ahead), *args, placed, *rest)
        if nxt < placed + ahead:  # person nxt's round found no pair
            unused = placed + ahead - nxt - 1  # later people's rounds, drawn too early
            if unused:
                _step_back(bitgen, per_round * unused)
            failed[nxt] += 1
            if failed[nxt] == MAX_TRIES // BATCH:
                raise ScenarioGenerationError(
                    f"could not place {n} people in {what} without overlaps "
                    f"(placed {nxt}); use fewer people or a larger space"
                )
        placed = nxt


def _step_back(bitgen: np.random.BitGenerator, draws: int) -> None:
    """Undo the last ``draws`` 64-bit draws of ``bitgen`` (their doubles), keeping a buffered
    32-bit half that ``advance`` would clear (uniform doubles never use it)."""
    state = bitgen.state
    bitgen.advance(-draws)  # type: ignore[attr-defined]
    if state.get("has_uint32"):
        back = dict(bitgen.state)
        back["has_uint32"], back["uinteger"] = state["has_uint32"], state["uinteger"]
        bitgen.state = back


def path_exists(
    free: np.ndarray, xs: np.ndarray, ys: np.ndarray, a: np.ndarray, b: np.ndarray
) -> bool:
    """Whether the free cell of ``b`` is in the free component of ``a``'s cell (4-connected,
    the cells nearest each point): a compiled flood fill from ``a`` that stops on reaching
    ``b`` (``tests/reference.py``'s ``connected`` labels the whole grid instead)."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return bool(kernels.grid_reachable(free, xs, ys, pa, pb))
