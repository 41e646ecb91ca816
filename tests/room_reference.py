"""The ``room`` family's former numpy generator: the reference its compiled generator
(``crowdnav_env.scenarios.room_kernels``) is compared with, draw for draw.

It is the library's generator as it was before it moved into one compiled call, with two
changes: ``geometry.box_polygon`` makes the corners by elementwise products (as the library
now does), and the standing groups' distances are ``sqrt(dx * dx + dy * dy)`` (numpy's
``norm`` of a 2-vector is a BLAS dot product, which may fuse its multiply-add by CPU).
"""

from __future__ import annotations

import numpy as np

from crowdnav_env import libm
from crowdnav_env.geometry import box_polygon
from crowdnav_env.scenarios import kernels
from crowdnav_env.scenarios.base import HumanParams, Scenario
from crowdnav_env.scenarios.room import _walls  # the walls are not the generator's draws
from crowdnav_env.scenarios.sampling import (
    MAX_TRIES,
    SPAWN_GAP,
    Proposals,
    ScenarioGenerationError,
    human_attributes,
    path_exists,
    place_people,
    uniform_points,
)
from crowdnav_env.static_map import StaticMap

N_WAYPOINTS = 6
GROUP_RADIUS = 0.6
PATH_GRID = 0.15  # m, resolution of the path-existence check
_NOWHERE = np.zeros(0)


def _free_point(
    rng: np.random.Generator,
    smap: StaticMap,
    clearance: float,
    away_from: np.ndarray | None = None,
    min_distance: float = 0.0,
) -> np.ndarray | None:
    """A uniform point with ``clearance`` from the static map (and ``min_distance`` from
    ``away_from``), or None after MAX_TRIES proposals."""
    low, high = smap.bounds[:2], smap.bounds[2:]
    away = _NOWHERE if away_from is None else np.asarray(away_from, dtype=np.float64)
    for _ in range(MAX_TRIES // 32):
        # Propose a batch at once and take the first that fits (one compiled check).
        p = uniform_points(rng, low, high, 32)
        hit = kernels.first_free_point(
            p, clearance, away, min_distance, *smap.blocked_args, smap.seg_a, smap.seg_b
        )
        if hit >= 0:
            return p[hit]
    return None


def _layout(
    rng: np.random.Generator,
    n_furniture: tuple[int, int],
    furniture_size: tuple[float, float],
    half: float,
    rr: float,
    min_separation: float,
) -> tuple[tuple[np.ndarray, ...], StaticMap, np.ndarray, np.ndarray]:
    """Furniture, its static map, the robot's start and goal of a room of half side ``half``:
    drawn again (up to 100 times) until a disc of radius ``rr`` has a path from start to goal.

    :raises ScenarioGenerationError: no feasible layout in 100 draws.
    """
    lo, hi = n_furniture
    bounds = np.array([-half, -half, half, half])
    for _ in range(100):
        furniture = []
        for _ in range(int(rng.integers(lo, hi + 1))):
            w, h = rng.uniform(*furniture_size, 2)
            c = rng.uniform(-half + 1.0, half - 1.0, 2)
            furniture.append(box_polygon(c[0], c[1], w, h, rng.uniform(0, np.pi)))
        furniture_t = tuple(furniture)
        smap = StaticMap(furniture_t, bounds)
        start = _free_point(rng, smap, rr + 0.3)
        if start is None:
            continue
        goal = _free_point(rng, smap, rr + 0.3, start, min_separation)
        if goal is None:
            continue
        # 4-connected cells a disc of radius rr + res / 2 can occupy: any two neighbours are
        # joined by a segment with clearance >= rr, so a connected pair proves a real path.
        free, xs, ys = smap.free_grid(rr + PATH_GRID / 2, resolution=PATH_GRID)
        if path_exists(free, xs, ys, start, goal):
            return furniture_t, smap, start, goal
    raise ScenarioGenerationError("could not draw a room layout with a feasible robot path")


def _people(
    rng: np.random.Generator,
    params: HumanParams,
    radii: np.ndarray,
    speeds: np.ndarray,
    group_fraction: float,
    smap: StaticMap,
    start: np.ndarray,
    goal: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The people's starts, waypoints and speeds: the first ``group_fraction`` standing still
    in groups (speed 0), the others walking chains of waypoints from free starts."""
    rr = params.robot_radius
    bounds = smap.bounds
    n_standing = round(group_fraction * params.n_humans)
    standing = _standing_groups(rng, n_standing, smap, start, goal, rr)
    walkers = radii[n_standing:]

    # uniform points of the room: place_people keeps those with walkers + 0.1 of clearance
    w_starts, _ = place_people(
        rng,
        walkers,
        Proposals.box(bounds),
        start,
        goal,
        rr,
        "room",
        occupied=standing,
        occupied_radii=radii[:n_standing],
        static_map=smap,
        start_clearance=walkers + 0.1,
    )
    waypoints = np.empty((params.n_humans, N_WAYPOINTS, 2))
    waypoints[:n_standing] = standing[:, None, :]
    waypoints[n_standing:] = _waypoint_chains(rng, w_starts, walkers, smap)
    speeds = speeds.copy()
    speeds[:n_standing] = 0.0
    return np.concatenate([standing, w_starts]).reshape(-1, 2), waypoints, speeds


def reference_room(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    room_size: float,
    n_furniture: tuple[int, int],
    furniture_size: tuple[float, float],
    min_separation: float,
    group_fraction: float,
) -> Scenario:
    """The room family's scenario as the numpy generator made it (every option given)."""
    lo, hi = (int(n) for n in n_furniture)
    half = room_size / 2
    bounds = np.array([-half, -half, half, half])
    rr = params.robot_radius
    radii, speeds = human_attributes(rng, params)
    furniture_t, smap, start, goal = _layout(
        rng, (lo, hi), furniture_size, half, rr, min_separation
    )

    human_starts, waypoints, speeds = _people(
        rng, params, radii, speeds, group_fraction, smap, start, goal
    )
    return Scenario(
        family="room",
        seed=seed,
        bounds=bounds,
        obstacles=_walls(half) + furniture_t,
        robot_start=start,
        robot_goal=goal,
        robot_radius=rr,
        robot_speed=params.robot_speed,
        human_starts=human_starts,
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


def _waypoint_chains(
    rng: np.random.Generator,
    starts: np.ndarray,
    radii: np.ndarray,
    smap: StaticMap,
) -> np.ndarray:
    """Each walker's waypoints (W, N_WAYPOINTS, 2), reachable from each other by straight
    legs clear of the furniture; walker i's chain from its own N_WAYPOINTS * 48 uniform
    candidates, drawn for all walkers at once (the same draws, in the same order, as one
    draw per walker)."""
    n = N_WAYPOINTS * 48
    cand = uniform_points(rng, smap.bounds[:2], smap.bounds[2:], len(radii) * n)
    radii = np.asarray(radii, dtype=np.float64)
    return kernels.waypoint_chains(
        cand.reshape(len(radii), n, 2),
        np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, 2),
        N_WAYPOINTS,
        2.0,
        radii + 0.05,
        smap.seg_a,
        smap.seg_b,
        radii + 0.1,
        *smap.blocked_args,
    )


def _standing_groups(
    rng: np.random.Generator,
    n: int,
    smap: StaticMap,
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    robot_radius: float,
) -> np.ndarray:
    """Positions (n, 2) of people standing in groups of 2-3 on circles of GROUP_RADIUS.

    Only ``n == 1`` gives a lone standing person; otherwise the sizes are chosen so that no
    single person is left over for a last "group" of one.
    """
    out: list[np.ndarray] = []
    while len(out) < n:
        remaining = n - len(out)
        size = min(remaining, int(rng.integers(2, 4)))
        if remaining - size == 1:
            size = 5 - size  # 3 left: one group of 3; 4 left: 2 + 2
        for _ in range(MAX_TRIES):
            c = _free_point(rng, smap, GROUP_RADIUS + 0.6)
            if c is None:
                raise ScenarioGenerationError("no free space for a standing group in the room")
            to_start, to_goal = c - robot_start, c - robot_goal
            far = min(
                float(np.sqrt(to_start[0] * to_start[0] + to_start[1] * to_start[1])),
                float(np.sqrt(to_goal[0] * to_goal[0] + to_goal[1] * to_goal[1])),
            )
            if far < GROUP_RADIUS + robot_radius + 0.5 + SPAWN_GAP:
                continue
            if out and np.min(np.linalg.norm(np.asarray(out) - c, axis=1)) < 2 * GROUP_RADIUS + 0.8:
                continue
            phase = rng.uniform(0, 2 * np.pi)
            angles = phase + 2 * np.pi * np.arange(size) / max(size, 1)
            radius = GROUP_RADIUS if size > 1 else 0.0
            out.extend(c + radius * np.stack(libm.cos_sin(angles), axis=1))
            break
        else:
            raise ScenarioGenerationError(f"could not place {n} standing people in the room")
    return np.reshape(out, (-1, 2))
