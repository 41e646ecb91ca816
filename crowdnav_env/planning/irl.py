"""Fitting the cost weights by inverse RL: feature-count matching, as RRT*-IRL does.

Each demonstration is a path with the snapshot it was planned (or walked) in. One iteration
plans every demonstration's start -> goal with the current weights, compares the planned
paths' mean feature counts with the demonstrations', and moves the weights towards the
features the planner uses too much (w <- w + lr_t * (F_planned - F_demo) / scale, clipped at
0, renormalised to sum 1: a cost weight grows when plans collect more of that feature than the
demonstrations do). This is the subgradient step of the convex loss
w . (F_demo - F_planned(w)), so the weights that made the demonstrations are its fixed point
*if* each demonstration is scored where it was optimised: an expert that replans is
demonstrated by its plans, each in the snapshot it planned from
(:func:`expert_demonstrations`), not by its executed episode under the start snapshot (that
drove the people weight 0.45 -> 0.03). The planner is random, so by default every iteration
replans a demonstration with the same seeds (common random numbers) and the step shrinks as
lr / (1 + it) ** decay. The simulator's own pedestrians are a ready source of human-like
demonstrations (:func:`pedestrian_demonstrations`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.features import (
    DEFAULT_WEIGHTS,
    CrowdSnapshot,
    FeatureParams,
    check_weights,
    path_feature_counts,
)
from crowdnav_env.planning.expert import RRTStarExpert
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


def _plan_seeds(seed: int, n_demos: int, plans_per_demo: int, iteration: int, common: bool):
    """(n_demos, plans_per_demo) planner seeds of one iteration (the same every iteration
    when ``common``)."""
    key = [seed] if common else [seed, iteration]
    states = np.random.SeedSequence(key).generate_state(n_demos * plans_per_demo)
    return states.reshape(n_demos, plans_per_demo)


def planned_feature_counts(
    demos: list[PathDemonstration],
    weights: np.ndarray,
    seeds: np.ndarray,
    config: RRTStarConfig | None = None,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """(N, 3) feature counts of each demonstration's start -> goal planned with ``weights``,
    averaged over the planner ``seeds`` (N, K), in the demonstration's snapshot."""
    out = np.zeros((len(demos), 3))
    for k, d in enumerate(demos):
        for s in seeds[k]:
            p = plan(d.snapshot, d.path[0], config, weights, seed=int(s), params=params)
            out[k] += path_feature_counts(d.snapshot, p.path, p.times, params=params)
    return out / seeds.shape[1]


def _significant_mismatch(diff: np.ndarray, scale: np.ndarray, tolerance: float) -> float:
    """Sum over features of the relative mean difference of the (N, 3) per-demonstration
    ``diff`` beyond ``tolerance`` standard errors of that mean (0: matched within noise)."""
    g = np.abs(diff.mean(axis=0)) / scale
    if len(diff) > 1:
        g = np.maximum(g - tolerance * diff.std(axis=0, ddof=1) / np.sqrt(len(diff)) / scale, 0)
    return float(g.sum())


def fit_weights(
    demos: list[PathDemonstration],
    initial: np.ndarray = DEFAULT_WEIGHTS,
    iterations: int = 20,
    learning_rate: float = 1.0,
    config: RRTStarConfig | None = None,
    params: FeatureParams | None = None,
    seed: int = 0,
    plans_per_demo: int = 1,
    decay: float = 0.5,
    common_seeds: bool = True,
    tolerance: float = 1.0,
) -> IRLResult:
    """Feature-count matching over ``demos``; returns the weights of the best iteration
    and the per-iteration history.

    With g_j = mean(F_plan - F_demo)_j / scale_j, ``mismatch`` is sum_j |g_j| and
    ``significant_mismatch`` sum_j max(|g_j| - tolerance * se_j, 0), se_j the standard error
    of that mean over the demonstrations (the planner's and the demonstrations' randomness).
    The fit stops at the first iteration whose feature counts match within that noise
    (significant mismatch 0: the discrepancy principle), so it does not chase noise along the
    directions the demonstrations hardly constrain (on the expert's own demonstrations, the
    goal / obstacle trade-off); otherwise it returns the iteration of least significant
    mismatch.

    :param initial: starting weights (goal, people, obstacles), non-negative, sum 1.
    :param iterations: planning rounds (each plans every demonstration).
    :param learning_rate: step lr of the update on the relative feature-count difference.
    :param config: the planner's settings: those the demonstrator planned with, for its
        demonstrations' feature counts to be the planner's at the true weights.
    :param seed: base seed of the planner seeds.
    :param plans_per_demo: plans per demonstration and iteration, their counts averaged.
    :param decay: the step of iteration ``it`` is ``lr / (1 + it) ** decay`` (0: constant).
    :param common_seeds: replan each demonstration with the same seeds every iteration
        (common random numbers: iterations differ by the weights, not the planner's luck);
        False draws new seeds per iteration.
    :param tolerance: standard errors within which a feature-count difference counts as
        matched (0: run every iteration, best by ``mismatch``).
    """
    if not demos:
        raise ValueError("fit_weights needs at least one demonstration")
    if iterations < 1 or learning_rate <= 0:
        raise ValueError("iterations must be >= 1 and learning_rate > 0")
    if plans_per_demo < 1:
        raise ValueError(f"plans_per_demo must be >= 1, got {plans_per_demo}")
    if decay < 0 or tolerance < 0:
        raise ValueError(f"decay and tolerance must be >= 0, got {decay} and {tolerance}")
    w = check_weights(initial).copy()
    demo_counts = demo_feature_counts(demos, params)
    f_demo = demo_counts.mean(axis=0)
    scale = np.maximum(np.abs(f_demo), 1e-9)
    result = IRLResult(weights=w.copy())
    best = np.inf
    for it in range(iterations):
        seeds = _plan_seeds(seed, len(demos), plans_per_demo, it, common_seeds)
        counts = planned_feature_counts(demos, w, seeds, config, params)
        f_plan = counts.mean(axis=0)
        significant = _significant_mismatch(counts - demo_counts, scale, tolerance)
        mismatch = float(np.abs((f_plan - f_demo) / scale).sum())
        step = learning_rate / (1 + it) ** decay
        result.history.append(
            {
                "iteration": it,
                "weights": w.tolist(),
                "plan_counts": f_plan.tolist(),
                "demo_counts": f_demo.tolist(),
                "mismatch": mismatch,
                "significant_mismatch": significant,
                "learning_rate": step,
            }
        )
        if significant < best:
            best, result.weights = significant, w.copy()
        if significant == 0:
            break
        w = np.maximum(w + step * (f_plan - f_demo) / scale, 0.0)
        w = w / w.sum() if w.sum() > 0 else np.full(3, 1 / 3)
    return result


def expert_demonstrations(
    env: str | gym.Env = "CrowdNav-v0",
    scenario_seeds: range | list[int] = range(0, 4),
    weights: np.ndarray = DEFAULT_WEIGHTS,
    config: RRTStarConfig | None = None,
    expert_seed: int = 0,
    **env_options: Any,
) -> list[PathDemonstration]:
    """The RRT* expert's plans as demonstrations: the expert plays each scenario (reset with
    ``env.reset(seed=s, options={"scenario_seed": s})``, as the shipped datasets are
    recorded) and every plan it makes becomes a demonstration, with the snapshot it planned
    from and the plan's path and times (what the expert optimised, so feature-count
    matching at its ``weights`` is consistent).

    :param env: a registered CrowdNav id (made with ``env_options``) or a CrowdNav env.
    :param scenario_seeds: the scenarios played (use training-split seeds to fit).
    :param weights: the expert's cost weights.
    :param config: the expert's planner settings (default ``RRTStarConfig()``).
    :param expert_seed: the expert's planner seed.
    """
    own = isinstance(env, str)
    e = gym.make(env, **env_options) if isinstance(env, str) else env
    expert = RRTStarExpert(e, weights=weights, config=config, seed=expert_seed)
    out: list[PathDemonstration] = []
    try:
        for s in scenario_seeds:
            obs, _ = e.reset(seed=int(s), options={"scenario_seed": int(s)})
            expert.reset(e)
            done = False
            while not done:
                snapshot, n_plans = CrowdSnapshot.from_env(e), expert.n_plans
                action = expert.act(e, obs)
                if expert.n_plans > n_plans and expert.plan is not None:
                    p = expert.plan
                    out.append(PathDemonstration(snapshot, p.path.copy(), p.times.copy()))
                obs, _, terminated, truncated, _ = e.step(action)
                done = terminated or truncated
    finally:
        if own:
            e.close()
    return out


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
