"""Fitting the cost weights by inverse RL: feature-count matching, as RRT*-IRL does.

Each demonstration is a path with the snapshot it was walked in. One iteration plans every
demonstration's start -> end with the current weights, compares the planned paths' mean
feature counts with the demonstrations', and moves the weights towards the features the
planner uses too much (w <- w + lr * (F_planned - F_demo) / scale, clipped at 0, renormalised
to sum 1: a cost weight grows when plans collect more of that feature than the
demonstrations do). The simulator's own pedestrians are a ready source of human-like
demonstrations (:func:`pedestrian_demonstrations`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from crowdnav_env.features import (
    DEFAULT_WEIGHTS,
    CrowdSnapshot,
    FeatureParams,
    check_weights,
    path_feature_counts,
)
from crowdnav_env.planning.rrtstar import RRTStarConfig, plan
from crowdnav_env.scenarios import HumanParams, make_scenario
from crowdnav_env.sim.crowd import CrowdSimulator
from crowdnav_env.sim.tape import CrowdTape


@dataclass(frozen=True)
class PathDemonstration:
    """A demonstrated path (T, 2) with arrival times (T,) and the snapshot at its start
    (its goal is the path's end)."""

    snapshot: CrowdSnapshot
    path: np.ndarray
    times: np.ndarray


@dataclass
class IRLResult:
    """Fitted weights and the history of the fit."""

    weights: np.ndarray
    history: list[dict] = field(default_factory=list)


def demo_feature_counts(
    demos: list[PathDemonstration], params: FeatureParams | None = None
) -> np.ndarray:
    """(N, 3) feature counts of the demonstrations in their own snapshots."""
    return np.array(
        [path_feature_counts(d.snapshot, d.path, d.times, params=params) for d in demos]
    )


def fit_weights(
    demos: list[PathDemonstration],
    initial: np.ndarray = DEFAULT_WEIGHTS,
    iterations: int = 20,
    learning_rate: float = 0.5,
    config: RRTStarConfig | None = None,
    params: FeatureParams | None = None,
    seed: int = 0,
) -> IRLResult:
    """Feature-count matching over ``demos``; returns the weights of the best iteration
    (smallest relative feature-count mismatch) and the per-iteration history."""
    if not demos:
        raise ValueError("fit_weights needs at least one demonstration")
    if iterations < 1 or learning_rate <= 0:
        raise ValueError("iterations must be >= 1 and learning_rate > 0")
    w = check_weights(initial).copy()
    f_demo = demo_feature_counts(demos, params).mean(axis=0)
    scale = np.maximum(np.abs(f_demo), 1e-9)
    result = IRLResult(weights=w.copy())
    best = np.inf
    for it in range(iterations):
        counts = []
        for k, d in enumerate(demos):
            p = plan(d.snapshot, d.path[0], config, w, seed=seed + 1000 * it + k, params=params)
            counts.append(path_feature_counts(d.snapshot, p.path, p.times, params=params))
        f_plan = np.mean(counts, axis=0)
        mismatch = float(np.abs((f_plan - f_demo) / scale).sum())
        result.history.append(
            {
                "iteration": it,
                "weights": w.tolist(),
                "plan_counts": f_plan.tolist(),
                "demo_counts": f_demo.tolist(),
                "mismatch": mismatch,
            }
        )
        if mismatch < best:
            best, result.weights = mismatch, w.copy()
        w = np.maximum(w + learning_rate * (f_plan - f_demo) / scale, 0.0)
        w = w / w.sum() if w.sum() > 0 else np.full(3, 1 / 3)
    return result


def pedestrian_demonstrations(
    family: str = "room",
    seeds: range | list[int] = range(0, 10),
    n_humans: int = 6,
    horizon: float = 6.0,
    dt: float = 0.25,
    min_length: float = 2.0,
) -> list[PathDemonstration]:
    """Demonstrations from the simulator's pedestrians: each person's next ``horizon``
    seconds from the first frame, in the snapshot of the others at that frame (the person
    plays the robot; paths shorter than ``min_length`` m are skipped)."""
    out: list[PathDemonstration] = []
    frames = round(horizon / dt)
    for seed in seeds:
        sc = make_scenario(family, int(seed), HumanParams(n_humans=n_humans))
        tape = CrowdTape(CrowdSimulator(sc, dt))
        tape.ensure(frames)
        pos, vel, head = tape.positions, tape.velocities, tape.headings
        smap = sc.static_map
        for h in range(sc.n_humans):
            path = pos[: frames + 1, h].copy()
            if np.linalg.norm(np.diff(path, axis=0), axis=1).sum() < min_length:
                continue
            others = np.arange(sc.n_humans) != h
            snap = CrowdSnapshot(
                goal=path[-1],
                robot_radius=float(sc.human_radii[h]),
                robot_speed=float(max(sc.human_speeds[h], 0.1)),
                seg_a=smap.seg_a,
                seg_b=smap.seg_b,
                bounds=smap.bounds,
                people_pos=pos[0, others].copy(),
                people_vel=vel[0, others].copy(),
                people_heading=head[0, others].copy(),
                people_radius=np.asarray(sc.human_radii)[others].copy(),
                static_map=smap,
            )
            out.append(PathDemonstration(snap, path, np.arange(frames + 1) * dt))
    return out
