"""The benchmark's trainers: how each kind of model is learned with a :class:`Budget`
(:class:`TrainContext`, one ``fit`` per learner), saved and loaded, in the dict registry
:data:`TRAINERS` (``crowdnav train KIND``). The methods that act with their models are in
:mod:`~seqgail_algo.benchmark.methods`, the saved models' files in
:mod:`~seqgail_algo.benchmark.models`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

import crowdnav_env
from crowdnav_env.detection import masks_in_observations
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import Policy
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.sets import make_env
from seqgail_algo.seqgail.config import SeqGAILConfig

#: Generator / PPO rollout settings that worked on CrowdNav (benchmarks/ppo_shaping.py).
PPO_SETTINGS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "gamma": 0.99}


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
    :param slims: its models have a slim save (``save(path, slim=True)``: SeqGAIL's, the
        generator's weights only; ``crowdnav train --slim``).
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
    slims: bool = False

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
            slims=True,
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
            slims=True,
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
                slims=True,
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
