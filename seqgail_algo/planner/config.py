"""The planner's settings: one frozen, validated :class:`PlannerConfig` of three parts.

>>> PlannerConfig.from_kwargs(n_candidates=32).sampling.n_candidates
32
"""

from __future__ import annotations

from dataclasses import dataclass

from seqgail_algo.common.config import (
    Choice,
    ConfigPart,
    Flag,
    Int,
    LearnerConfig,
    Real,
    setting,
)

#: What can rank the planner's candidates (``scoring.selection``).
SELECTIONS = ("cost", "critic", "both")


@dataclass(frozen=True)
class Sampling(ConfigPart):
    """How candidate paths are drawn from the generator on the predicted crowd."""

    n_candidates: int = setting(16, Int(1), "candidate paths sampled at each replan (K)")
    plan_horizon: int = setting(
        20, Int(1), "steps of each candidate path (fewer when the episode ends sooner)"
    )
    temperature: float = setting(
        1.0, Real(0, low_open=True), "divides the generator's logits before sampling"
    )
    greedy_candidate: bool = setting(
        True, Flag(), "the first candidate takes the generator's argmax at every step"
    )


@dataclass(frozen=True)
class Replanning(ConfigPart):
    """When the executed plan is replaced."""

    replan_every: int = setting(4, Int(1), "steps of a plan executed before replanning")
    shield_margin: float = setting(
        0.1,
        Real(0),
        "surface gap (m) every sampled and executed move keeps to the predicted people",
    )
    shield_lookahead: int = setting(
        2, Int(1), "steps of constant-velocity prediction behind the margin"
    )


@dataclass(frozen=True)
class Refinement(ConfigPart):
    """What is executed of the chosen candidate."""

    refine: bool = setting(
        False,
        Flag(),
        "refine the chosen lattice path off the lattice by shortcuts (each straight edge "
        "checked against obstacles and the predicted people, and no costlier than the "
        "stretch it replaces) and follow it as the expert follows its plan: the safe move "
        "nearest the point one step ahead on it; False: execute the candidate's own moves",
    )
    rrt_samples: int = setting(
        0,
        Int(0),
        "0: off; else the path followed is an RRT* on the predicted crowd (the expert's "
        "planner and cost) of this many samples, a share rrt_bias of them drawn around the "
        "sampled candidates' points, followed as refine's path is (shortcut after it with "
        "refine); the chosen candidate's moves when it finds no way to the goal",
    )
    rrt_bias: float = setting(
        0.25, Real(0, 1), "with rrt_samples: the share of RRT* samples drawn near the candidates"
    )
    rrt_jitter: float = setting(
        0.2, Real(0), "with rrt_samples: std (m) of the noise added to a candidate's point"
    )


@dataclass(frozen=True)
class Scoring(ConfigPart):
    """How a candidate is scored (lower is better): by ``selection``, the expert's cost
    w . F(P) of the path plus an estimate of the rest of the way for a path that has not
    arrived, or a sequence critic's -log D of what was executed followed by the path, or
    both; plus a penalty for a predicted collision."""

    selection: str = setting(
        "cost",
        Choice(SELECTIONS),
        "what ranks the candidates: 'cost' (the expert-style cost), 'critic' (-log D of a "
        "trained sequence critic, PathPlanner(critic=...)), 'both' (cost + critic_weight x "
        "-log D)",
    )
    critic_weight: float = setting(
        1.0, Real(0), "with selection='both': the weight of the critic's -log D in the score"
    )

    collision_penalty: float = setting(
        100.0, Real(0), "added to the cost of a path that collides with the predicted crowd"
    )
    to_go_weight: float = setting(
        1.0,
        Real(0),
        "weight of the estimated cost from an unfinished path's end to the goal (its "
        "free-path distance to the goal at the goal and obstacle terms of its end point)",
    )


@dataclass(frozen=True)
class PlannerConfig(LearnerConfig):
    """Every planner setting, in four parts (see each part's fields)."""

    learner = "planner config"

    sampling: Sampling = Sampling()
    replanning: Replanning = Replanning()
    scoring: Scoring = Scoring()
    refinement: Refinement = Refinement()


if __name__ == "__main__":
    print(PlannerConfig.markdown())
