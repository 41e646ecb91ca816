"""What the benchmark compares: trainers (how a model is learned, saved and loaded) and
methods (a policy to evaluate, maybe built from a trainer's model), both dict registries.

A saved model is ``<dir>/model.zip`` (``model.pt`` for the FCN) with ``<dir>/model.json``
beside it: its kind, the env id and options it was trained in, the demonstrations, the seed,
the budget and the measured training time and env steps (:func:`save_model`,
:func:`load_model`).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import crowdnav_env
from crowdnav_env.detection import masks_in_observations
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import Policy
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.sets import ensure_registered, make_env
from seqgail_algo.seqgail.config import SeqGAILConfig

#: Generator / PPO rollout settings that worked on CrowdNav (benchmarks/ppo_shaping.py).
PPO_SETTINGS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "gamma": 0.99}

#: The methods that apply to an env other than CrowdNav (the ``highway`` set): the rest
#: plan with CrowdNav's RRT* or its geometry (DAgger's labels, FCN, the safety layer).
GENERIC_METHODS = ("expert", "bc", "bc-lstm", "seqgail", "gail", "ppo")


def is_crowdnav_id(env_id: str) -> bool:
    """Whether ``env_id`` is one of CrowdNav's registered ids."""
    return env_id in crowdnav_env.ENV_IDS


@dataclass(frozen=True)
class TrainContext:
    """Everything a trainer needs.

    :param env_id: the registered env to train in.
    :param env_kwargs: its options (a dataset's ``env_kwargs``).
    :param demos: Minari id of the demonstrations (None for reward learners).
    :param seed: training seed.
    :param budget: the training budget.
    :param log_dir: folder for SB3's csv logger (``progress.csv``), or None.
    :param init: a saved model to continue from (SeqGAIL from its BC-LSTM pre-training).
    :param progress_bar: show the learner's own progress bars.
    """

    env_id: str
    env_kwargs: dict[str, Any]
    demos: str | None
    seed: int
    budget: Budget
    log_dir: Path | None = None
    init: Path | None = None
    progress_bar: bool = False

    @property
    def crowdnav(self) -> bool:
        return is_crowdnav_id(self.env_id)

    def make_env(self, **extra: Any) -> gym.Env:
        return make_env(self.env_id, **{**self.env_kwargs, **extra})

    def make_vec_env(self) -> Any:
        """``n_envs`` envs stepped in one batched call (:class:`CrowdNavVecEnv`, the same
        episodes as SB3's ``make_vec_env`` of single envs), with SB3's episode statistics;
        another env than CrowdNav in SB3's ``DummyVecEnv``."""
        from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

        from seqgail_algo.common.vec_env import CrowdNavVecEnv

        env: Any
        if self.crowdnav:
            env = CrowdNavVecEnv(self.env_id, self.budget.n_envs, **self.env_kwargs)
        else:
            env = DummyVecEnv([self.make_env] * self.budget.n_envs)
        env.seed(self.seed)
        return VecMonitor(env)


def _with_logger(model: Any, ctx: TrainContext) -> Any:
    if ctx.log_dir is not None:
        from stable_baselines3.common.logger import configure

        model.set_logger(configure(str(ctx.log_dir), ["csv"]))
    return model


def _fit_bc(ctx: TrainContext) -> Any:
    from seqgail_algo.bc.bc import BC

    b = ctx.budget
    settings = b.learner_settings("bc")
    model = BC("MlpPolicy", ctx.make_env(), ctx.demos, seed=ctx.seed, **settings)
    return _with_logger(model, ctx).learn(b.bc_pairs, progress_bar=ctx.progress_bar)


def seqgail_arguments(crowdnav: bool, settings: dict[str, Any]) -> dict[str, Any]:
    """SeqGAIL's hyperparameters ``settings`` in ``crowdnav`` or another env: off CrowdNav
    ``lambda_`` defaults to 1 (no feature-count objective: the discriminator alone), and an
    explicit value is kept, so that SeqGAIL's own clear error rejects one below 1 there."""
    return dict(settings) if crowdnav else {"lambda_": 1.0, **settings}


def _seqgail(ctx: TrainContext, pretraining: bool = False, **settings: Any) -> Any:
    """SeqGAIL with the budget's SeqGAIL settings (only those of its pre-training when
    ``pretraining``) and ``settings`` (an ablation's), continued from ``ctx.init`` (its
    BC-LSTM pre-training, then configured with the adversarial phase's) when given."""
    from seqgail_algo.seqgail.seqgail import SeqGAIL

    env = ctx.make_env()
    given = ctx.budget.learner_settings("seqgail")
    if ctx.init is not None:
        model = SeqGAIL.load(ctx.init, env=env, demonstrations=ctx.demos, device="cpu")
        given = {k: v for k, v in given.items() if k in SeqGAIL.CONFIGURABLE}
        model.configure(**seqgail_arguments(ctx.crowdnav, {**given, **settings}))
        return _with_logger(model, ctx)
    if pretraining:
        given = {k: v for k, v in given.items() if k in PRETRAINING_SETTINGS}
    model = SeqGAIL(
        "MlpLstmPolicy",
        env,
        demonstrations=ctx.demos,
        seed=ctx.seed,
        device="cpu",
        **seqgail_arguments(ctx.crowdnav, {**given, **settings}),
    )
    return _with_logger(model, ctx)


def _fit_bc_lstm(ctx: TrainContext) -> Any:
    return _seqgail(ctx, pretraining=True).learn(0, progress_bar=ctx.progress_bar)


def _fit_seqgail(**settings: Any) -> Callable[[TrainContext], Any]:
    def fit(ctx: TrainContext) -> Any:
        # An ablation row's own setting wins over the budget's.
        return _seqgail(ctx, **settings).learn(
            ctx.budget.seqgail_timesteps, progress_bar=ctx.progress_bar
        )

    return fit


#: SeqGAIL's ablations: each switches off one part of the method (a trainer and a method
#: of the same name, continuing from the same BC-LSTM pre-training as ``seqgail``).
SEQGAIL_ABLATIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "seqgail-no-mc": (
        "no Monte-Carlo completions: every step the path's reward",
        {"monte_carlo": False},
    ),
    "seqgail-no-fc": ("no feature-count objective (lambda = 1)", {"lambda_": 1.0}),
    "seqgail-no-refine": ("no refinement penalty", {"refinement": False}),
    "seqgail-no-clamp": ("no discriminator weight clamp", {"clip_value": None}),
    "seqgail-no-baseline": ("raw R_t, no per-state baseline", {"state_baseline": False}),
    "seqgail-no-normalize": (
        "the advantage not standardised per batch",
        {"normalize_rewards": False},
    ),
    "seqgail-no-shielded-rollouts": (
        "no safety layer in generation and completions",
        {"shield_generation": False, "shield_rollouts": False},
    ),
    "seqgail-no-selection": (
        "the last round kept (no choice of a round on held-out demonstrations)",
        {"val_selection": False},
    ),
}


def _fit_gail(ctx: TrainContext) -> Any:
    from seqgail_algo.gail.gail import GAIL

    b = ctx.budget
    model = GAIL(
        "MlpPolicy",
        ctx.make_vec_env(),
        ctx.demos,
        generator="maskable-ppo" if ctx.crowdnav else "ppo",  # masks are CrowdNav's
        generator_kwargs=dict(PPO_SETTINGS),
        seed=ctx.seed,
        device="cpu",
        **b.learner_settings("gail"),
    )
    return _with_logger(model, ctx).learn(b.gail_timesteps, progress_bar=ctx.progress_bar)


def _fit_dagger(ctx: TrainContext) -> Any:
    from seqgail_algo.dagger.dagger import DAgger

    b = ctx.budget
    dagger = DAgger(
        ctx.make_env(),
        ctx.demos,
        bc_kwargs=b.learner_settings("bc"),
        seed=ctx.seed,
        **b.learner_settings("dagger"),
    )
    return dagger.learn(progress_bar=ctx.progress_bar)


def _fit_ppo(masked: bool) -> Callable[[TrainContext], Any]:
    def fit(ctx: TrainContext) -> Any:
        cls = _ppo_class(masked)
        from seqgail_algo.common.distributions import unvalidated_distributions

        model = cls("MlpPolicy", ctx.make_vec_env(), seed=ctx.seed, device="cpu", **PPO_SETTINGS)
        model = _with_logger(model, ctx)
        with unvalidated_distributions():
            return model.learn(ctx.budget.ppo_timesteps, progress_bar=ctx.progress_bar)

    return fit


def _ppo_class(masked: bool) -> Any:
    """This package's PPO / MaskablePPO (SB3's, with a load that runs no code from the file)."""
    from seqgail_algo.ppo import PPO, MaskablePPO

    return MaskablePPO if masked else PPO


def _fit_fcn(ctx: TrainContext) -> Any:
    from seqgail_algo.fcn import FCN

    b = ctx.budget
    model = FCN(
        ctx.make_env(observation="dict"),
        demonstrations=ctx.demos,
        seed=ctx.seed,
        device="cpu",
        **b.learner_settings("fcn"),
    )
    return model.learn(b.fcn_images, progress_bar=ctx.progress_bar)


def _loader(name: str) -> Callable[..., Any]:
    def load(path: Path, env: gym.Env | None, trusted: bool = False) -> Any:
        if name == "fcn":
            from seqgail_algo.fcn import FCN

            return FCN.load(path, env=env, device="cpu", trusted=trusted)
        cls: Any
        if name in ("bc", "dagger"):  # DAgger's output is a BC model
            from seqgail_algo.bc.bc import BC as cls
        elif name == "seqgail":
            from seqgail_algo.seqgail.seqgail import SeqGAIL as cls
        elif name == "gail":
            from seqgail_algo.gail.gail import GAIL as cls
        else:
            cls = _ppo_class(name == "maskable-ppo")
        return cls.load(path, env=env, device="cpu", trusted=trusted)

    return load


class MaskedPredictor:
    """Passes CrowdNav's action mask (read from the observation at the env's
    :func:`~crowdnav_env.detection.mask_slice`) to a model's ``predict`` (MaskablePPO does not
    read it from the observation by itself)."""

    def __init__(self, model: Any, mask: slice) -> None:
        self.model, self.mask = model, mask

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic=True
    ) -> tuple[Any, Any]:
        mask = masks_in_observations(observation, self.mask)
        return self.model.predict(
            observation, state, episode_start, deterministic, action_masks=mask
        )


@dataclass(frozen=True)
class Trainer:
    """How one kind of model is trained (with a :class:`Budget`), saved and loaded.

    :param kind: the name (``crowdnav train KIND``).
    :param learns_from: what it learns from, for the report.
    :param budget_keys: the :class:`Budget` fields its result depends on.
    :param fit: trains a model from a :class:`TrainContext`.
    :param load: loads a saved model (path, env or None, ``trusted``: unpickle what the file's
        plain data does not describe, which can run code from the file).
    :param timesteps_key: the budget field ``crowdnav train --timesteps`` sets (None: none).
    :param steps_help: what ``--timesteps`` counts.
    :param observation: the env observation the model reads ("flat" or "dict").
    :param needs_demos: False for learners of the env reward.
    :param suffix: the model file's suffix.
    :param online: it steps the env while training (False: offline, demonstrations only).
    """

    kind: str
    learns_from: str
    budget_keys: tuple[str, ...]
    fit: Callable[[TrainContext], Any]
    load: Callable[..., Any]
    timesteps_key: str | None
    steps_help: str
    observation: str = "flat"
    needs_demos: bool = True
    suffix: str = ".zip"
    online: bool = False

    def policy(self, model: Any, env: gym.Env) -> Policy:
        """The model as a policy for ``run_episode`` (masks passed where needed)."""
        if self.kind == "maskable-ppo":
            return MaskedPredictor(model, unwrapped_crowdnav(env).mask_slice)
        return model


#: Learners of demonstrations depend on which ones (the shipped 200 or a cached dataset).
_DEMO = "demo_episodes"
#: Every learner depends on what it observes.
_VIEW = ("candidate_slots", "gap_lookahead")
#: The SeqGAIL settings BC-LSTM (SeqGAIL's pre-training) is built with, and depends on: those
#: ``configure()`` cannot change, and ``batch_size`` (the discriminator's pre-training).
PRETRAINING_SETTINGS = frozenset(SeqGAILConfig.names()) - SeqGAILConfig.configurable() | {
    "batch_size"
}
_SEQ_KEYS = (*(f"seqgail.{k}" for k in sorted(PRETRAINING_SETTINGS)), _DEMO, *_VIEW)
_SEQGAIL_KEYS = (*_SEQ_KEYS, "seqgail_timesteps", "seqgail.*")
_PPO_KEYS = ("ppo_timesteps", "n_envs", *_VIEW)

TRAINERS: dict[str, Trainer] = {
    t.kind: t
    for t in (
        Trainer(
            "bc",
            "demonstrations (masked NLL, MLP)",
            ("bc.*", "bc_pairs", _DEMO, *_VIEW),
            _fit_bc,
            _loader("bc"),
            "bc_pairs",
            "demonstration pairs to train on (default: BC's n_epochs epochs)",
        ),
        Trainer(
            "dagger",
            "demonstrations + the expert labelling the learner's states (interactive)",
            ("bc.*", "dagger.*", _DEMO, *_VIEW),
            _fit_dagger,
            _loader("dagger"),
            "dagger.episodes_per_round",
            "learner episodes the expert labels per round",
            online=True,
        ),
        Trainer(
            "bc-lstm",
            "demonstrations (SeqGAIL's MLE pre-training, LSTM)",
            _SEQ_KEYS,
            _fit_bc_lstm,
            _loader("seqgail"),
            None,
            "must be 0 (pre-training only)",
        ),
        Trainer(
            "seqgail",
            "demonstrations (MLE pre-training + sequence-adversarial rounds)",
            _SEQGAIL_KEYS,
            _fit_seqgail(),
            _loader("seqgail"),
            "seqgail_timesteps",
            "generated env steps of adversarial training",
            online=True,
        ),
        *(
            Trainer(
                kind,
                f"SeqGAIL ablation: {title}",
                _SEQGAIL_KEYS,
                _fit_seqgail(**settings),
                _loader("seqgail"),
                "seqgail_timesteps",
                "generated env steps of adversarial training",
                online=True,
            )
            for kind, (title, settings) in SEQGAIL_ABLATIONS.items()
        ),
        Trainer(
            "gail",
            "demonstrations (discriminator reward, MaskablePPO generator)",
            ("gail_timesteps", "gail.*", "n_envs", _DEMO, *_VIEW),
            _fit_gail,
            _loader("gail"),
            "gail_timesteps",
            "generator env steps",
            online=True,
        ),
        Trainer(
            "maskable-ppo",
            "env reward (no demonstrations)",
            _PPO_KEYS,
            _fit_ppo(True),
            _loader("maskable-ppo"),
            "ppo_timesteps",
            "env steps",
            needs_demos=False,
            online=True,
        ),
        Trainer(
            "ppo",
            "env reward (no demonstrations, no action masks)",
            _PPO_KEYS,
            _fit_ppo(False),
            _loader("ppo"),
            "ppo_timesteps",
            "env steps",
            needs_demos=False,
            online=True,
        ),
        Trainer(
            "fcn",
            "demonstrations (costmap -> path map, supervised)",
            ("fcn.*", "fcn_images", _DEMO, *_VIEW),
            _fit_fcn,
            _loader("fcn"),
            "fcn_images",
            "training images (default: the FCN's n_epochs epochs)",
            observation="dict",
            suffix=".pt",
        ),
    )
}


def get_trainer(kind: str) -> Trainer:
    if kind not in TRAINERS:
        raise ValueError(f"unknown model kind {kind!r}; valid: {sorted(TRAINERS)}")
    return TRAINERS[kind]


def _expert(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.detection import crowdnav_of

    if crowdnav_of(env) is None:  # the highway set's demonstrator
        from crowdnav_env.highway import IDMExpert

        return IDMExpert(env)
    from crowdnav_env.planning import RRTStarExpert

    return RRTStarExpert(env)


def _straight(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.agents.policies import GoalSeekingPolicy

    return GoalSeekingPolicy(unwrapped_crowdnav(env).config, avoid_people=False)


def _expert_other_seed(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from crowdnav_env.planning import RRTStarExpert

    return RRTStarExpert(env, seed=1)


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


def _fcn_rrtstar(model: Any, env: gym.Env, budget: Budget) -> Policy:
    from seqgail_algo.fcn import FCNRRTStarExpert

    return FCNRRTStarExpert(model, env, fcn_bias=budget.fcn_bias)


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


def _with_shield_rows(methods: tuple[Method, ...]) -> dict[str, Method]:
    """The methods in order, each of :data:`SHIELDED` followed by its ``+shield`` row."""
    out: dict[str, Method] = {}
    for m in methods:
        out[m.name] = m
        if m.name in SHIELDED:
            name = f"{m.name}+shield"
            out[name] = Method(
                name,
                f"{m.title}, behind the safety layer",
                needs=m.name,
                make_policy=_shielded(m.name),
                extra_keys=SHIELD_KEYS,
                cost=1,
            )
    return out


METHODS: dict[str, Method] = _with_shield_rows(_BASE_METHODS)


def is_ablation(name: str) -> bool:
    """Whether method ``name`` is a SeqGAIL ablation row (or its ``+shield`` row)."""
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


# ------------------------------------------------------------------ saved models
@dataclass
class ModelInfo:
    """The json saved next to a model."""

    kind: str
    env_id: str
    env_kwargs: dict[str, Any]
    demos: str | None
    seed: int
    budget: dict[str, Any]
    train_wall_s: float
    env_steps: int
    mc_steps: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def info_path(model_path: Path) -> Path:
    return Path(model_path).with_suffix(".json")


def learner_world(
    demos: str | None, env_id: str | None, budget: Budget
) -> tuple[str, dict[str, Any]]:
    """:func:`training_world` with what the budget's learners observe
    (:meth:`Budget.env_options`, CrowdNav's; none for another env)."""
    world_id, kwargs = training_world(demos, env_id)
    return world_id, {**kwargs, **learner_options(world_id, budget)}


def learner_options(env_id: str, budget: Budget) -> dict[str, Any]:
    """The env options of what the learned methods observe in ``env_id`` (the budget's
    candidate slots in CrowdNav; none in another env)."""
    return budget.env_options() if is_crowdnav_id(env_id) else {}


def training_world(demos: str | None, env_id: str | None) -> tuple[str, dict[str, Any]]:
    """The env id and options to train in: the dataset's when ``demos`` is given (checked
    against ``env_id`` if that is given too), else ``env_id``'s registered ones."""
    if demos is not None:
        from crowdnav_env.datasets import dataset_info, load_demonstrations

        info = dataset_info(load_demonstrations(demos, verify="none"))
        did, kwargs = info["env_id"], dict(info["env_kwargs"])
        if env_id is not None and env_id != did:
            world = {**crowdnav_env.ENV_IDS.get(env_id, {})}
            if any(kwargs.get(k) != v for k, v in world.items()):
                raise ValueError(f"{demos} was recorded in {did} {kwargs}, not in {env_id} {world}")
        return did, kwargs
    if env_id is None:
        raise ValueError("give the demonstrations (--demos) or an env id (--env)")
    if env_id not in crowdnav_env.ENV_IDS:
        ensure_registered(env_id)
        try:
            gym.spec(env_id)
        except gym.error.Error:
            raise ValueError(
                f"unknown env id {env_id!r}; valid: {sorted(crowdnav_env.ENV_IDS)} or another "
                "registered Gymnasium id (highway-env's with the highway extra)"
            ) from None
    return env_id, {}


def train_model(trainer: Trainer, ctx: TrainContext, path: Path) -> tuple[Any, ModelInfo]:
    """Train with ``trainer`` and save the model to ``path`` (+ its json, both atomically)."""
    if trainer.needs_demos and ctx.demos is None:
        raise ValueError(f"{trainer.kind} learns from demonstrations: give their id (--demos)")
    t0 = time.perf_counter()
    model = trainer.fit(ctx)
    wall = time.perf_counter() - t0
    info = ModelInfo(
        kind=trainer.kind,
        env_id=ctx.env_id,
        env_kwargs=ctx.env_kwargs,
        demos=ctx.demos,
        seed=ctx.seed,
        budget=ctx.budget.subset(trainer.budget_keys),
        train_wall_s=wall,
        env_steps=int(getattr(model, "num_timesteps", 0) or 0),
        mc_steps=int(getattr(model, "mc_timesteps", 0) or 0),
        extra={"init": str(ctx.init) if ctx.init else None},
    )
    save_model(model, info, path)
    if ctx.log_dir is not None:  # close progress.csv now, not whenever the model is collected
        _close_logger(model)
    return model, info


def _close_logger(model: Any) -> None:
    """Close an SB3 model's logger (its csv file); models without one (the FCN) have none."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    if isinstance(model, BaseAlgorithm) and getattr(model, "_logger", None) is not None:
        model.logger.close()


def save_model(model: Any, info: ModelInfo, path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    model.save(tmp)
    os.replace(tmp, path)
    tmp_info = path.with_name(f".tmp-{path.stem}.json")
    tmp_info.write_text(json.dumps(info.__dict__, indent=2))
    os.replace(tmp_info, info_path(path))


def read_info(model_path: Path) -> ModelInfo:
    """The json next to a saved model (``ValueError`` when there is none)."""
    p = info_path(model_path)
    if not Path(model_path).is_file():
        raise ValueError(f"no model file {model_path}")
    if not p.is_file():
        raise ValueError(
            f"{model_path} has no {p.name} beside it: save models with `crowdnav train` "
            "or `crowdnav benchmark`"
        )
    try:
        data = json.loads(p.read_text())
        info = ModelInfo(**data)
    except (TypeError, RecursionError, json.JSONDecodeError) as e:
        raise ValueError(f"{p} is not a model description: {type(e).__name__}: {e}") from None
    wrong = [
        f"{name} must be {kind.__name__}, got {type(getattr(info, name)).__name__}"
        for name, kind in (("kind", str), ("env_id", str), ("env_kwargs", dict))
        if not isinstance(getattr(info, name), kind)
    ]
    if wrong:
        raise ValueError(f"{p} is not a model description: {'; '.join(wrong)}")
    get_trainer(info.kind)  # a known kind
    return info


def load_model(
    model_path: Path, env: gym.Env | None = None, trusted: bool = False
) -> tuple[Any, ModelInfo]:
    """A saved model and its :class:`ModelInfo` (``env``: the env to act in; ``trusted``: see
    :attr:`Trainer.load`)."""
    info = read_info(model_path)
    return get_trainer(info.kind).load(Path(model_path), env, trusted=trusted), info
