"""Shared pieces of the scenario generators: attributes, spawn rejection, path existence."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage

from crowdnav_env.scenarios.base import HumanParams

#: Extra gap kept between spawned discs (CrowdNav's discomfort distance), m.
SPAWN_GAP = 0.2
MAX_TRIES = 2000


class ScenarioGenerationError(RuntimeError):
    """A generator could not place everything (e.g. too many people for the space)."""


def human_attributes(rng: np.random.Generator, params: HumanParams) -> tuple[np.ndarray, np.ndarray]:
    """Radii and preferred speeds of ``params.n_humans`` people."""
    n = params.n_humans
    if params.randomize_attributes:
        return rng.uniform(0.3, 0.5, n), rng.uniform(0.5, 1.5, n)
    return np.full(n, params.human_radius), np.full(n, params.human_speed)


def place_people(
    rng: np.random.Generator,
    radii: np.ndarray,
    sample_pair: Callable[[np.random.Generator, int], tuple[np.ndarray, np.ndarray]],
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    robot_radius: float,
    what: str,
    occupied: np.ndarray | None = None,
    occupied_radii: np.ndarray | None = None,
    separate_goals: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Rejection-sample a (start, goal) pair per person, CrowdNav style.

    ``sample_pair(rng, i)`` proposes a (start, goal) for person ``i``.

    A start must keep ``r_i + r_j + SPAWN_GAP`` from every other start, from the robot's
    start and from the ``occupied`` discs (e.g. people standing still), and a goal the same
    from every other goal (if ``separate_goals``) and the robot's goal.
    """
    starts: list[np.ndarray] = []
    goals: list[np.ndarray] = []
    placed_r: list[float] = []
    occ = np.zeros((0, 2)) if occupied is None else np.asarray(occupied, dtype=float)
    occ_r = np.zeros(0) if occupied_radii is None else np.asarray(occupied_radii, dtype=float)
    for i, r in enumerate(radii):
        for _ in range(MAX_TRIES):
            s, g = sample_pair(rng, i)
            ok_s = np.linalg.norm(s - robot_start) >= r + robot_radius + SPAWN_GAP
            ok_g = np.linalg.norm(g - robot_goal) >= r + robot_radius + SPAWN_GAP
            if ok_s and len(occ):
                ok_s = bool(np.all(np.linalg.norm(occ - s, axis=1) >= occ_r + r + SPAWN_GAP))
            if ok_s and ok_g and starts:
                need = np.asarray(placed_r) + r + SPAWN_GAP
                ok_s = bool(np.all(np.linalg.norm(np.asarray(starts) - s, axis=1) >= need))
                if separate_goals:
                    ok_g = bool(np.all(np.linalg.norm(np.asarray(goals) - g, axis=1) >= need))
            if ok_s and ok_g:
                starts.append(s)
                goals.append(g)
                placed_r.append(float(r))
                break
        else:
            raise ScenarioGenerationError(
                f"could not place {len(radii)} people in {what} without overlaps "
                f"(placed {len(starts)}); use fewer people or a larger space"
            )
    return np.reshape(starts, (-1, 2)), np.reshape(goals, (-1, 2))


def connected(
    free: np.ndarray, xs: np.ndarray, ys: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """For points (P, 2): whether each lies in the free component of the first point."""
    labels, _ = ndimage.label(free)
    res = xs[1] - xs[0] if len(xs) > 1 else 1.0
    ix = np.clip(np.rint((points[:, 0] - xs[0]) / res).astype(int), 0, len(xs) - 1)
    iy = np.clip(np.rint((points[:, 1] - ys[0]) / res).astype(int), 0, len(ys) - 1)
    lab = labels[iy, ix]
    return (lab == lab[0]) & (lab > 0)

