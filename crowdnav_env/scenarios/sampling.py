"""Shared pieces of the scenario generators: attributes, spawn rejection, path existence."""

from __future__ import annotations

from collections.abc import Callable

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


#: Proposals drawn per rejection round (checked in one vectorised expression).
BATCH = 16

#: The static-map arguments of ``first_clear_pair`` when no clearance is required.
_NO_MAP = (
    np.zeros(4),
    np.zeros((0, 2)),
    np.zeros((0, 2)),
    np.zeros(1, dtype=np.int64),
    np.zeros((0, 2)),
    np.zeros((0, 2)),
)

PairSampler = Callable[[np.random.Generator, int, int], tuple[np.ndarray, np.ndarray]]


def place_people(
    rng: np.random.Generator,
    radii: np.ndarray,
    sample_pairs: PairSampler,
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
    """Rejection-sample a (start, goal) pair per person, CrowdNav style.

    ``sample_pairs(rng, i, k)`` proposes up to ``k`` (start, goal) pairs for person ``i`` as
    two (k', 2) arrays; the first acceptable one is taken.

    A start must keep ``r_i + r_j + SPAWN_GAP`` from every other start, from the robot's
    start and from the ``occupied`` discs (e.g. people standing still), and a goal the same
    from every other goal (if ``separate_goals``) and the robot's goal. With a
    ``static_map``, the start of person ``i`` must also have a static clearance (0 where
    blocked) of at least ``start_clearance[i]`` (tested in the compiled check, only for the
    proposals it reaches).
    """
    n = len(radii)
    starts, goals = np.zeros((n, 2)), np.zeros((n, 2))
    occ = np.zeros((0, 2)) if occupied is None else np.asarray(occupied, dtype=np.float64)
    occ_r = np.zeros(0) if occupied_radii is None else np.asarray(occupied_radii, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    robot_start = np.asarray(robot_start, dtype=np.float64)
    robot_goal = np.asarray(robot_goal, dtype=np.float64)
    if static_map is None:
        smap_args = _NO_MAP
        min_clear = np.full(n, -np.inf)
    else:
        smap_args = (*static_map.blocked_args, static_map.seg_a, static_map.seg_b)
        min_clear = np.asarray(start_clearance, dtype=np.float64)
    for i, r in enumerate(radii):
        robot_gap = r + robot_radius + SPAWN_GAP
        need = radii[:i] + r + SPAWN_GAP
        occ_need = occ_r + r + SPAWN_GAP
        for _ in range(MAX_TRIES // BATCH):
            s, g = sample_pairs(rng, i, BATCH)
            hit = kernels.first_clear_pair(
                np.ascontiguousarray(s, dtype=np.float64),
                np.ascontiguousarray(g, dtype=np.float64),
                starts[:i],
                goals[:i],
                need,
                robot_start,
                robot_goal,
                robot_gap,
                occ,
                occ_need,
                separate_goals,
                min_clear[i],
                *smap_args,
            )
            if hit >= 0:
                starts[i], goals[i] = s[hit], g[hit]
                break
        else:
            raise ScenarioGenerationError(
                f"could not place {n} people in {what} without overlaps "
                f"(placed {i}); use fewer people or a larger space"
            )
    return starts, goals


def path_exists(
    free: np.ndarray, xs: np.ndarray, ys: np.ndarray, a: np.ndarray, b: np.ndarray
) -> bool:
    """Whether the free cell of ``b`` is in the free component of ``a``'s cell (4-connected,
    the cells nearest each point): a compiled flood fill from ``a`` that stops on reaching
    ``b`` (``tests/reference.py``'s ``connected`` labels the whole grid instead)."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return bool(kernels.grid_reachable(free, xs, ys, pa, pb))
