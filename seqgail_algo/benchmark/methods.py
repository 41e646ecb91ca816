"""What the benchmark compares: methods (a policy to evaluate, maybe built from a trainer's
model) in the dict registry :data:`METHODS`, one row of the report each.

The trainers (how a model is learned, saved and loaded: :data:`TRAINERS`) are in
:mod:`~seqgail_algo.benchmark.trainers`, the saved models with their json in
:mod:`~seqgail_algo.benchmark.models`; their names are also importable from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import Policy
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.models import (
    ModelInfo,
    info_path,
    learner_options,
    learner_world,
    load_model,
    read_info,
    save_model,
    train_model,
    training_world,
)
from seqgail_algo.benchmark.trainers import (
    PPO_SETTINGS,
    PRETRAINING_SETTINGS,
    SEQGAIL_ABLATIONS,
    TRAINERS,
    MaskedPredictor,
    TrainContext,
    Trainer,
    get_trainer,
    is_crowdnav_id,
    seqgail_arguments,
)

__all__ = [
    "GENERIC_METHODS",
    "IRL_EPISODES",
    "IRL_ITERATIONS",
    "METHODS",
    "PLANNED",
    "PLAN_KEYS",
    "PLAN_SELECTIONS",
    "PPO_SETTINGS",
    "PRETRAINING_SETTINGS",
    "SEQGAIL_ABLATIONS",
    "SHIELDED",
    "SHIELD_KEYS",
    "TRAINERS",
    "MaskedPredictor",
    "Method",
    "ModelInfo",
    "TrainContext",
    "Trainer",
    "fitted_weights",
    "get_methods",
    "get_trainer",
    "info_path",
    "is_ablation",
    "is_crowdnav_id",
    "learner_options",
    "learner_world",
    "load_model",
    "read_info",
    "save_model",
    "seqgail_arguments",
    "train_model",
    "training_world",
]

#: The methods that apply to an env other than CrowdNav (the ``highway`` set): the rest
#: plan with CrowdNav's RRT* or its geometry (DAgger's labels, FCN, the safety layer).
GENERIC_METHODS = ("expert", "bc", "bc-lstm", "seqgail", "gail", "ppo")


def _expert(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.detection import crowdnav_of

    if crowdnav_of(env) is None:  # the highway set's demonstrator
        from crowdnav_highway import IDMExpert

        return IDMExpert(env)
    from crowdnav_env.planning import RRTStarExpert

    return RRTStarExpert(env)


def _straight(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.agents.policies import GoalSeekingPolicy

    return GoalSeekingPolicy(unwrapped_crowdnav(env).config, avoid_people=False)


def _expert_other_seed(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.planning import OTHER_SEED, RRTStarExpert

    return RRTStarExpert(env, seed=OTHER_SEED)


def _shielded(base: str) -> Callable[[Any, gym.Env, Budget], Policy]:
    """``base``'s policy behind the safety layer, ranked by its model's scores."""

    def make(model: Any, env: gym.Env, budget: Budget) -> Policy:
        from seqgail_algo.common.shield import shielded

        policy = METHODS[base].policy(model, env, budget)
        return shielded(policy, env, budget.shield_margin, budget.shield_lookahead, model=model)

    return make


#: The learned methods without a planner inside; each gets a ``METHOD+shield`` row.
SHIELDED = (
    "bc",
    "dagger",
    "bc-lstm",
    "seqgail",
    *SEQGAIL_ABLATIONS,
    "gail",
    "maskable-ppo",
    "ppo",
    "fcn",
)
SHIELD_KEYS = ("shield_margin", "shield_lookahead")


#: The ``METHOD+plan-rrt`` rows' refinement: an RRT* of the expert's 1,200 samples, a quarter
#: of them near the candidates (the bias chosen on 40 validation room scenarios, the sample
#: count on 200 validation scenarios of open, room and dense: docs/planner.md).
PLAN_RRT_SETTINGS: dict[str, Any] = {"rrt_samples": 1200, "rrt_bias": 0.25}


def _planned(base: str, **row: Any) -> Callable[[Any, gym.Env, Budget], Policy]:
    """``base``'s model as the receding-horizon planner (:class:`~seqgail_algo.planner.
    PathPlanner`) with the row's settings ``row`` and the budget's planner settings over
    them; its safety layer takes the budget's margin and look-ahead unless
    ``planner.shield_margin`` / ``planner.shield_lookahead`` are given."""

    def make(model: Any, env: gym.Env, budget: Budget) -> Policy:
        from seqgail_algo.planner import PathPlanner

        shield = {
            "shield_margin": budget.shield_margin,
            "shield_lookahead": budget.shield_lookahead,
        }
        settings = {**shield, **row, **budget.learner_settings("planner")}
        return PathPlanner(model, env, **settings)

    return make


#: The recurrent generators that get a ``METHOD+plan`` row (sampling whole paths from their
#: own state on the predicted crowd).
PLANNED = ("bc-lstm", "seqgail")
PLAN_KEYS = (*SHIELD_KEYS, "planner.*")

#: The planner's other ways of choosing among its candidates: each of :data:`PLANNED` gets a
#: ``METHOD+plan-NAME`` row of each. They train a critic or fit weights when the policy is
#: made, so they count as ablation rows (:func:`is_ablation`: not in a preset's default
#: methods unless it runs ablations).
PLAN_SELECTIONS = {
    "critic": "ranked by its sequence discriminator trained to convergence as a critic",
    "irl": "ranked by the expert-style cost with IRL-fitted weights",
    "both": "ranked by the IRL-fitted cost plus the critic's -log D",
}
#: What the ``irl`` and ``both`` rows fit the weights on: the expert's plans in the first
#: IRL_EPISODES training-split scenarios of the set, IRL_ITERATIONS rounds from uniform weights.
IRL_EPISODES, IRL_ITERATIONS = 8, 10


def fitted_weights(env: gym.Env, episodes: int = IRL_EPISODES) -> Any:
    """The cost weights fitted by feature-count matching (:func:`~crowdnav_env.planning.irl.
    fit_weights`) on the RRT* expert's plans in ``env``'s first ``episodes`` training-split
    scenarios."""
    from crowdnav_env.planning import expert_demonstrations, fit_weights
    from crowdnav_env.splits import SPLITS

    demos = expert_demonstrations(env, SPLITS["train"][:episodes])
    return fit_weights(demos, np.full(3, 1 / 3), IRL_ITERATIONS).weights


def _planned_by(base: str, selection: str) -> Callable[[Any, gym.Env, Budget], Policy]:
    """``base``'s ``+plan`` policy choosing by ``selection`` (of :data:`PLAN_SELECTIONS`):
    the critic trained on the model's own demonstrations behind the planner's layer, the
    weights fitted on the set's expert (:func:`fitted_weights`)."""

    def make(model: Any, env: gym.Env, budget: Budget) -> Policy:
        from crowdnav_env.safety import SafetyShield
        from seqgail_algo.planner import PathPlanner, train_critic

        settings = {
            "shield_margin": budget.shield_margin,
            "shield_lookahead": budget.shield_lookahead,
            **budget.learner_settings("planner"),
        }
        extra: dict[str, Any] = {}
        if selection != "irl":
            margin, lookahead = settings["shield_margin"], settings["shield_lookahead"]
            shield = SafetyShield.for_env(env, margin, lookahead)
            extra["critic"] = train_critic(model, env, shield=shield)
            settings["selection"] = selection
        if selection != "critic":
            extra["weights"] = fitted_weights(env)
        return PathPlanner(model, env, **extra, **settings)

    return make


def _fcn_rrtstar(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.planning import OTHER_SEED
    from seqgail_algo.fcn import FCNRRTStarExpert

    # Not the reference expert's seed: the samples not drawn from the map would be its own.
    return FCNRRTStarExpert(model, env, fcn_bias=budget.fcn_bias, seed=OTHER_SEED)


@dataclass(frozen=True)
class Method:
    """One row of the benchmark's tables.

    :param name: the name (``--methods``).
    :param title: description for the report.
    :param trainer: the :data:`TRAINERS` kind it trains (None: no training of its own).
    :param needs: a method whose model (same set and training seed) must exist first:
        SeqGAIL continues from BC-LSTM's pre-training, FCN-RRT* plans with the FCN's map.
    :param make_policy: (model or None, env, budget) -> policy; None: the model itself.
    :param extra_keys: budget fields it depends on besides its trainer's.
    :param cost: a rough relative cost, to start expensive jobs first.
    """

    name: str
    title: str
    trainer: str | None = None
    needs: str | None = None
    make_policy: Callable[[Any, gym.Env, Budget], Policy] | None = None
    extra_keys: tuple[str, ...] = ()
    cost: int = 1

    @property
    def learned(self) -> bool:
        return self.trainer is not None or self.needs is not None

    @property
    def model_trainer(self) -> Trainer | None:
        """The trainer of the model this method acts with (its own or its ``needs``'s)."""
        kind = self.trainer or (METHODS[self.needs].trainer if self.needs else None)
        return TRAINERS[kind] if kind else None

    @property
    def observation(self) -> str:
        t = self.model_trainer
        return t.observation if t is not None else "flat"

    def budget_keys(self) -> tuple[str, ...]:
        keys = list(self.extra_keys)
        for name in (self.needs, self.name):
            m = METHODS[name] if name else None
            if m is not None and m.trainer is not None:
                keys += [k for k in TRAINERS[m.trainer].budget_keys if k not in keys]
        return tuple(keys)

    def policy(self, model: Any, env: gym.Env, budget: Budget) -> Policy:
        if self.make_policy is not None:
            return self.make_policy(model, env, budget)
        trainer = self.model_trainer
        assert trainer is not None, f"method {self.name} has neither a model nor a policy"
        return trainer.policy(model, env)


_BASE_METHODS = (
    Method(
        "expert",
        "the set's expert, the reference (RRT*; highway: IDM / MOBIL)",
        make_policy=_expert,
        cost=2,
    ),
    Method(
        "expert-other-seed",
        "RRT* expert, planner seed 1 (each metric's noise floor)",
        make_policy=_expert_other_seed,
        cost=2,
    ),
    Method("straight", "straight to the goal through the mask", make_policy=_straight),
    Method("bc", "behavioural cloning, MLP", trainer="bc", cost=2),
    Method(
        "dagger",
        "DAgger: BC, then the expert labels the learner's states (needs the expert)",
        trainer="dagger",
        cost=9,
    ),
    Method("bc-lstm", "SeqGAIL pre-training only (MLE, LSTM)", trainer="bc-lstm", cost=3),
    Method("seqgail", "SeqGAIL", trainer="seqgail", needs="bc-lstm", cost=6),
    *(
        Method(kind, f"SeqGAIL, {title}", trainer=kind, needs="bc-lstm", cost=6)
        for kind, (title, _) in SEQGAIL_ABLATIONS.items()
    ),
    Method("gail", "GAIL, MaskablePPO generator", trainer="gail", cost=8),
    Method("maskable-ppo", "MaskablePPO on the env reward", trainer="maskable-ppo", cost=7),
    Method("ppo", "PPO on the env reward (unmasked)", trainer="ppo", cost=7),
    Method("fcn", "FCN path map, greedy following", trainer="fcn", cost=5),
    Method(
        "fcn-rrtstar",
        "FCN-RRT* (RRT* sampling from the FCN map)",
        needs="fcn",
        make_policy=_fcn_rrtstar,
        extra_keys=("fcn_bias",),
        cost=4,
    ),
)


def _acting_with(
    base: Method,
    suffix: str,
    how: str,
    make_policy: Callable[[Any, gym.Env, Budget], Policy],
    keys: tuple[str, ...],
    cost: int,
) -> Method:
    """The row ``BASE+suffix``: ``base``'s model acting through ``make_policy``."""
    name = f"{base.name}+{suffix}"
    return Method(
        name,
        f"{base.title}, {how}",
        needs=base.name,
        make_policy=make_policy,
        extra_keys=keys,
        cost=cost,
    )


def _with_shield_and_plan_rows(methods: tuple[Method, ...]) -> dict[str, Method]:
    """The methods in order, each of :data:`SHIELDED` followed by its ``+shield`` row and
    each of :data:`PLANNED` then by its ``+plan`` rows."""
    rows: list[Method] = []
    for m in methods:
        rows.append(m)
        if m.name in SHIELDED:
            layer = _shielded(m.name)
            rows.append(_acting_with(m, "shield", "behind the safety layer", layer, SHIELD_KEYS, 1))
        if m.name in PLANNED:
            how = "as a receding-horizon planner on the predicted crowd"
            rows.append(_acting_with(m, "plan", how, _planned(m.name), PLAN_KEYS, 3))
            how_rrt = (
                f"{how}, its candidates seeding an RRT* ({PLAN_RRT_SETTINGS['rrt_samples']} "
                f"samples, {PLAN_RRT_SETTINGS['rrt_bias']:.0%} near the candidates)"
            )
            planner = _planned(m.name, **PLAN_RRT_SETTINGS)
            rows.append(_acting_with(m, "plan-rrt", how_rrt, planner, PLAN_KEYS, 4))
            for selection, by in PLAN_SELECTIONS.items():
                planner = _planned_by(m.name, selection)
                rows.append(
                    _acting_with(
                        m, f"plan-{selection}", f"as the planner {by}", planner, PLAN_KEYS, 4
                    )
                )
    return {r.name: r for r in rows}


METHODS: dict[str, Method] = _with_shield_and_plan_rows(_BASE_METHODS)


def is_ablation(name: str) -> bool:
    """Whether method ``name`` is a SeqGAIL ablation row (or its ``+shield`` row) or one of
    the planner's other selections (``METHOD+plan-NAME``, :data:`PLAN_SELECTIONS`)."""
    base, _, selection = name.partition("+plan-")
    if selection:
        return base in PLANNED and selection in PLAN_SELECTIONS
    return name.removesuffix("+shield") in SEQGAIL_ABLATIONS


def get_methods(names: list[str] | None, ablations: bool = True) -> list[Method]:
    """The methods ``names`` in registry order (when None: all, the SeqGAIL ablation rows
    only with ``ablations``); unknown names raise."""
    if names is None:
        return [m for m in METHODS.values() if ablations or not is_ablation(m.name)]
    unknown = sorted(set(names) - set(METHODS))
    if unknown:
        raise ValueError(f"unknown method(s) {unknown}; valid: {list(METHODS)}")
    return [m for m in METHODS.values() if m.name in names]
