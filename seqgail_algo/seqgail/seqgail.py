"""SeqGAIL: Sequence Generative Adversarial Imitation Learning (METHOD.md, Algorithm 1).

``learn()`` is made of public steps that can also be driven one by one (benchmarks, custom
schedules): :meth:`SeqGAIL.prepare` returns the :class:`TrainingData` (demonstrations and
rollout engine) that :meth:`SeqGAIL.pretrain_generator`,
:meth:`SeqGAIL.pretrain_discriminator` and :meth:`SeqGAIL.train_round` take.
"""

from __future__ import annotations

import copy
import io
import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, NamedTuple, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import configure_logger
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm.auto import tqdm

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.datasets import load_demonstrations
from crowdnav_env.detection import crowdnav_of
from crowdnav_env.env import CrowdNavEnv, mask_slice_of
from crowdnav_env.metrics import directed_distance, distance_metric
from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.config import Configured
from seqgail_algo.common.demonstrations import (
    Demonstration,
    SequenceBatch,
    load_episodes,
    pad_episodes,
    split_episodes,
)
from seqgail_algo.common.legacy import moved_modules
from seqgail_algo.common.observations import (
    as_observed,
    is_dict_space,
    packed_layout,
)
from seqgail_algo.common.saving import (
    SafeLoadingAlgorithm,
    attach_spec,
    register_safe_class,
    spec_names,
)
from seqgail_algo.seqgail import updates
from seqgail_algo.seqgail.config import SeqGAILConfig
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILMlpPolicy, SeqGAILPolicy
from seqgail_algo.seqgail.rewards import RewardConfig
from seqgail_algo.seqgail.rollouts import CopyRollouts, GeneratedPaths, RolloutEngine, TapeRollouts

SelfSeqGAIL = TypeVar("SelfSeqGAIL", bound="SeqGAIL")
register_safe_class(SeqGAILConfig)  # saved models hold it as plain data


class TrainingData(NamedTuple):
    """What SeqGAIL trains on, from :meth:`SeqGAIL.prepare`."""

    train: list[Demonstration]  # MLE pre-training set; the engine's scenarios
    val: list[Demonstration]  # held out for early stopping and the choice of a round
    engine: RolloutEngine  # generates paths in the train scenarios and scores their steps
    #: generates paths in the held-out scenarios (None: no held-out demonstrations with
    #: robot paths, so ``val_selection`` has nothing to measure)
    val_engine: RolloutEngine | None = None


class RoundStats(NamedTuple):
    """One adversarial round (:meth:`SeqGAIL.train_round`)."""

    round: int  # its number (1 for the first round of this model)
    generated_steps: int  # env steps of the generated paths (added to num_timesteps)
    mc_steps: int  # Monte-Carlo completion steps (added to mc_timesteps)
    generator: list[dict[str, float]]  # per g-step: the values it logged (train/, rollout/,
    # time/generate_s, time/mc_s, time/g_update_s)
    discriminator: list[dict[str, float]]  # per d-step: its logged values (discriminator/...)
    stopped: bool  # a callback asked to stop (the remaining g-steps were skipped)


def _crowdnav_of(env: Any) -> tuple[CrowdNavConfig, int] | None:
    """(config, horizon) when ``env`` (a VecEnv) is CrowdNav, else None."""
    base = crowdnav_of(env)
    return None if base is None else (base.config, int(base.horizon))


def _check_world(demonstrations: Any, config: CrowdNavConfig) -> None:
    """Raise ``ValueError`` when a CrowdNav dataset (a ``MinariDataset``; other forms carry no
    world options) was made with other world options."""
    from crowdnav_env.datasets import dataset_info

    if not hasattr(demonstrations, "storage"):
        return
    theirs = dataset_info(demonstrations).get("env_config")
    if not isinstance(theirs, dict):
        raise ValueError(
            "the demonstrations record no CrowdNav world (their metadata.json has no "
            "crowdnav.env_config), so nothing says they were recorded in the env's world; "
            "regenerate them with `crowdnav demos generate`"
        )
    diff = config.world_differences(theirs)
    if diff:
        lines = ", ".join(f"{k}: dataset {a!r} vs env {b!r}" for k, (a, b) in diff.items())
        raise ValueError(
            "the demonstrations were recorded in a different world than the env ("
            + lines
            + "); SeqGAIL resets the env to each demonstration's scenario seed, so they must "
            "agree: make the env with the dataset's env_kwargs"
        )


class SeqGAIL(Configured, SafeLoadingAlgorithm):
    """Sequence Generative Adversarial Imitation Learning for path-point generation.

    An LSTM generator G picks the next path point among the env's candidate points; it is
    pre-trained by maximum likelihood on the demonstrations, then trained by policy gradient
    on R_t = mean over ``n_rollouts`` Monte-Carlo completions of
    ``lambda_ * (D - baseline) + (1 - lambda_) * Q`` (``invalid_penalty`` for completions
    that fail refinement), where D is an LSTM sequence discriminator (weights clamped to
    ``[-clip_value, clip_value]``) and Q the feature-count agreement with the
    demonstration of the same scenario. On CrowdNav the completions are batched on the crowd
    tape; other Discrete envs use env copies (exact, slower).

    :param policy: ``"MlpLstmPolicy"`` (the thesis's LSTM generator, or the
        :class:`SeqGAILPolicy` class) or ``"MlpPolicy"`` (a memoryless MLP generator).
    :param env: the env (a CrowdNav id made with the dataset's options, or any env with a flat
        Box observation and a Discrete action space), or its id.
    :param demonstrations: a Minari id, a dataset path, a ``MinariDataset`` or a sequence of
        episodes (see :mod:`seqgail_algo.common.demonstrations`). Optional only when loading a
        saved model.
    :param config: every SeqGAIL setting (:class:`~seqgail_algo.seqgail.config.SeqGAILConfig`,
        the README's table); None: the defaults.
    :param learning_rate: Adam step size of maximum-likelihood pre-training (SB3's argument;
        a float or a schedule).
    :param policy_kwargs: ``lstm_hidden_size`` (64), ``n_lstm_layers`` (2), optimiser.
    :param settings: settings replacing ``config``'s, by name (``n_rollouts=4``); an unknown
        name or a bad value raises ``ValueError`` with every error and the valid names.
    :param tensorboard_log: tensorboard log folder (None: none).
    :param verbose: 0 silent, 1 progress messages and logs.
    :param seed: seed of torch, numpy and the env.
    :param device: torch device ("auto" picks the GPU when there is one).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpLstmPolicy": SeqGAILPolicy,
        "MlpPolicy": SeqGAILMlpPolicy,
        # SB3's names for dict observations (CrowdNav's observation="dict": a CNN reads the
        # costmap); the classes are the same, they read the space.
        "MultiInputLstmPolicy": SeqGAILPolicy,
        "MultiInputPolicy": SeqGAILMlpPolicy,
    }
    config_class = SeqGAILConfig
    config: SeqGAILConfig
    policy: SeqGAILPolicy
    policy_class: type[SeqGAILPolicy]
    observation_space: spaces.Box | spaces.Dict  # flat, or CrowdNav's dict (_validate)
    action_space: spaces.Discrete  # supported_action_spaces (or the saved model's)

    def __init__(
        self,
        policy: str | type[SeqGAILPolicy],
        env: GymEnv | str | None,
        demonstrations: Any = None,
        config: SeqGAILConfig | None = None,
        learning_rate: float | Callable[[float], float] = 1e-3,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        **settings: Any,
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Discrete,),
        )
        self.demonstrations = demonstrations
        if config is not None and not isinstance(config, SeqGAILConfig):
            raise ValueError(f"config must be a SeqGAILConfig, got {type(config).__name__}")
        self.config = (config or SeqGAILConfig()).replace(**settings)
        self.selected_round: int | None = None
        self._crowdnav = _crowdnav_of(self.env)
        self._pretrained = False
        self._d_pretrained = False
        self._rounds = 0
        self.mc_timesteps = 0
        self._train_demos: list[Demonstration] | None = None
        self._val_demos: list[Demonstration] | None = None
        self._engine: RolloutEngine | None = None
        self._val_engine: RolloutEngine | None = None
        self._validate()
        if (
            isinstance(policy, str)
            and policy.startswith("Mlp")
            and is_dict_space(self.observation_space)
        ):
            raise ValueError(
                f"dict observations take 'MultiInputLstmPolicy' or 'MultiInputPolicy' (a CNN "
                f"reads the costmap), not {policy!r}"
            )
        if _init_setup_model:
            if demonstrations is None:
                raise ValueError(
                    "SeqGAIL needs demonstrations= (a Minari id such as "
                    "'crowdnav/room/rrtstar-v0', a path, a MinariDataset or episodes)"
                )
            self._setup_model()

    # --------------------------------------------------------------------- validation
    def _validate(self) -> None:
        """What the config cannot check alone: the settings against the env and the policy's
        keywords (the config validated itself)."""

        def need(ok: bool, message: str) -> None:
            if not ok:
                raise ValueError(message)

        lr = self.learning_rate
        need(callable(lr) or (_finite(lr) and lr > 0), f"learning_rate must be > 0, got {lr!r}")
        need(
            not self.path_coef or self.env is None or self._crowdnav is not None,
            "path_coef > 0 needs a CrowdNav env (the path term compares robot paths)",
        )
        space = getattr(self, "observation_space", None)
        if space is not None:
            try:
                packed_layout(space)
            except ValueError as e:
                raise ValueError(f"SeqGAIL: {e}") from None
            if is_dict_space(space) and self.env is not None and self._crowdnav is None:
                raise ValueError(
                    "SeqGAIL takes dict observations on CrowdNav only (it renders the "
                    "demonstrations' costmaps in their scenarios)"
                )
            if is_dict_space(space) and self._crowdnav is not None:
                need(
                    not self._crowdnav[0].robot_visible,
                    "SeqGAIL's dict observations need robot_visible=False (the crowd tape)",
                )
        known = {
            "lstm_hidden_size",
            "n_lstm_layers",
            "head",
            "obs_skip",
            "optimizer_class",
            "optimizer_kwargs",
            "image_features",
        }
        unknown = sorted(set(self.policy_kwargs) - known)
        need(not unknown, f"unknown policy_kwargs {unknown}; valid: {sorted(known)}")

    #: Settings :meth:`configure` may change on a built (or loaded) model.
    CONFIGURABLE: ClassVar[frozenset[str]] = SeqGAILConfig.configurable()

    def configure(self: SelfSeqGAIL, **settings: Any) -> SelfSeqGAIL:
        """Change adversarial-phase settings of this model (e.g. a loaded pre-training
        continued as an ablation), validated as in the constructor; the reward settings take
        effect in the rollout engine built next by :meth:`prepare`.

        :raises ValueError: an unknown or unchangeable name, or a bad value (the model is
            then left unchanged).
        """
        before, reward = self.config, self.reward_config
        super().configure(**settings)
        try:
            self._validate()
        except ValueError:
            self.config = before
            raise
        if self._engine is not None and (
            self.reward_config != reward or "rollout_workers" in settings
        ):
            self._engine = None  # rebuilt with the new reward by the next prepare()
            self._val_engine = None
        return self

    @property
    def reward_config(self) -> RewardConfig:
        """How completed paths are scored (from the hyperparameters)."""
        return RewardConfig(
            lambda_=float(self.lambda_),
            baseline=float(self.baseline),
            invalid_penalty=float(self.invalid_penalty),
            refinement=bool(self.refinement),
            q_scale=float(self.q_scale),
            max_turn=math.radians(self.max_turn_deg),
            goal_tolerance=float(self.goal_tolerance),
            path_coef=float(self.path_coef),
            path_scale=float(self.path_scale),
        )

    @property
    def safety_shield(self) -> SafetyShield | None:
        """The safety layer of shielded generation and completions (None off CrowdNav)."""
        if self._crowdnav is None:
            return None
        return SafetyShield(
            self._crowdnav[0], float(self.shield_margin), int(self.shield_lookahead)
        )

    def _shields(self) -> tuple[SafetyShield | None, SafetyShield | None]:
        """The layer of generation and of the completions (None where switched off)."""
        shield = self.safety_shield
        return (
            shield if self.shield_generation else None,
            shield if self.shield_rollouts else None,
        )

    @classmethod
    def load(
        cls: type[SelfSeqGAIL],
        path: str | os.PathLike | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        trusted: bool = False,
        allow_other_world: bool = False,
        **kwargs: Any,
    ) -> SelfSeqGAIL:
        """SB3's ``load``, without running code from the file: the zip's pickled entries
        (spaces, policy class, CrowdNav config, schedule) are rebuilt from the plain data
        :meth:`save` also writes (:mod:`seqgail_algo.common.saving`), never unpickled.

        :param allow_other_world: accept an ``env`` whose CrowdNav world (the config's
            :data:`~crowdnav_env.config.WORLD_FIELDS`: scenario, crowd, robot, lattice)
            differs from the one the model was trained in (default: ``ValueError``).
        :param trusted: unpickle the zip's pickled entries, as SB3 does: needed for zips saved
            by earlier versions of this package (their classes' old module paths are
            mapped) or by other code. Unpickling can run any code: only for files you trust.
        :raises ValueError: (unless ``trusted``) the zip holds a pickled entry that its plain
            data does not describe; another world (see ``allow_other_world``).
        """
        with moved_modules():  # the old module paths, for trusted zips of the flat layout
            model = super().load(
                path,
                env,
                device,
                custom_objects,
                print_system_info,
                force_reset,
                trusted=trusted,
                allow_other_world=allow_other_world,
                **kwargs,
            )
        now = _crowdnav_of(model.env) if env is not None else None
        if now is not None:
            model._crowdnav = now
        return model

    def _world_trained_in(self) -> CrowdNavConfig | None:
        # _crowdnav also holds the world in zips saved before the shared record (WORLD).
        return None if self._crowdnav is None else self._crowdnav[0]

    # -------------------------------------------------------------------------- setup
    def _setup_model(self) -> None:
        self._adopt_config()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        n = int(self.action_space.n)
        dim, image = packed_layout(self.observation_space)
        mask = mask_slice_of(self._crowdnav[0]) if self._crowdnav is not None else None
        obs_mask = (mask.start, mask.stop) if mask is not None else None
        self.policy = self.policy_class(
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            obs_mask=obs_mask,
            **self.policy_kwargs,
        ).to(self.device)
        self.rollout_policy = copy.deepcopy(self.policy)
        self.discriminator = SequenceDiscriminator(
            dim,
            n,
            self.d_hidden_size,
            self.d_layers,
            image=image,
            image_features=self.policy.image_features,
        ).to(self.device)
        self.d_optimizer = th.optim.Adam(self.discriminator.parameters(), lr=self.d_learning_rate)
        self._sampler = th.Generator().manual_seed(0 if self.seed is None else int(self.seed))
        self._rng = np.random.default_rng(self.seed)

    def _excluded_save_params(self) -> list[str]:
        excluded = [
            *super()._excluded_save_params(),
            "rollout_policy",
            "discriminator",
            "d_optimizer",
            "_train_demos",
            "_val_demos",
            "_engine",
            "_val_engine",
            "_sampler",
            "_rng",
        ]
        if not isinstance(self.demonstrations, str | os.PathLike | type(None)):
            excluded.append("demonstrations")
        attach_spec(self, excluded)  # the plain data load() rebuilds pickled entries from
        return excluded

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return (
            [
                "policy",
                "policy.optimizer",
                "rollout_policy",
                "discriminator",
                "d_optimizer",
                *spec_names(self),
            ],
            [],
        )

    def prepare(self) -> TrainingData:
        """Load the demonstrations, split off the validation set and build the rollout
        engine; before pre-training, also fix the networks' input normalisation. Done once:
        later calls return the same data. ``learn()`` calls it.

        :raises ValueError: no demonstrations or no env, or a CrowdNav dataset recorded in
            another world than the env.
        """
        if self._engine is not None:
            assert self._train_demos is not None and self._val_demos is not None
            return TrainingData(self._train_demos, self._val_demos, self._engine, self._val_engine)
        if self.demonstrations is None:
            raise ValueError(
                "this model has no demonstrations to learn from: pass demonstrations= to "
                "SeqGAIL(...) or to SeqGAIL.load(path, env=..., demonstrations=...)"
            )
        if self.env is None:
            raise ValueError("learn() needs an env: SeqGAIL.load(path, env=...)")
        demos = self.demonstrations
        if isinstance(demos, str | os.PathLike):  # open the dataset once
            demos = load_demonstrations(demos)
        if self._crowdnav is not None:
            _check_world(demos, self._crowdnav[0])
        episodes = load_episodes(demos, max_episodes=self.max_demos)
        episodes = as_observed(
            episodes, self.observation_space, self.action_space, self.env, "SeqGAIL"
        )
        train, val = split_episodes(episodes, self.val_fraction, seed=0)
        if not self._pretrained:
            obs = np.concatenate([e.observations[:-1] for e in train])
            mean, std = obs.mean(0), obs.std(0)
            mask = self.policy.mask_slice
            if mask is not None:  # leave the 0/1 mask slots as they are
                mean[mask], std[mask] = 0.0, 1.0
            for core in (self.policy.core, self.rollout_policy.core):
                core.set_normalization(mean, std)
            self.discriminator.core.set_normalization(
                np.concatenate([mean, np.zeros(self.action_space.n)]),
                np.concatenate([std, np.ones(self.action_space.n)]),
            )
        engine = self._rollout_engine(train)
        val_engine = None
        if self._crowdnav is not None and val and all(d.positions is not None for d in val):
            val_engine = self._rollout_engine(val)
        self._train_demos, self._val_demos = train, val
        self._engine, self._val_engine = engine, val_engine
        return TrainingData(train, val, engine, val_engine)

    def _rollout_engine(self, demos: list[Demonstration]) -> RolloutEngine:
        """The engine that generates and completes paths in ``demos``' scenarios."""
        reward = self.reward_config
        if self._crowdnav is not None and not self._crowdnav[0].robot_visible:
            return TapeRollouts(*self._crowdnav, demos, reward)
        workers = getattr(self, "rollout_workers", 1)  # models saved before it existed: 1
        return CopyRollouts(self._single_env(), demos, reward, seed=self.seed or 0, workers=workers)

    def val_scores(self, data: TrainingData | None = None) -> dict[str, float]:
        """The generator's deterministic paths in the held-out demonstrations' scenarios
        (behind the layer when ``shield_generation``) against the demonstrated paths: mean
        distance metric (m) and success rate. What ``val_selection`` ranks rounds by.

        :raises ValueError: no held-out demonstrations with robot paths.
        """
        if data is None:
            data = self.prepare()
        if data.val_engine is None:
            raise ValueError(
                "val_scores needs held-out demonstrations with robot paths (a CrowdNav "
                "dataset and val_fraction > 0)"
            )
        self.policy.set_training_mode(False)
        paths = data.val_engine.generate(
            self.policy,
            self.discriminator,
            np.arange(len(data.val)),
            deterministic=True,
            shield=self._shields()[0],
            trace=False,
        )
        demos = [data.val[int(i)] for i in paths.demo_index]
        dist = [
            distance_metric(p, d.positions)
            for p, d in zip(paths.positions, demos, strict=True)
            if d.positions is not None
        ]
        return {
            "distance_metric": float(np.mean(dist)),
            "success_rate": float(np.mean(paths.success)),
        }

    def _ensure_logger(self) -> None:
        """SB3's default logger when a step runs before ``learn()`` configured one."""
        if not hasattr(self, "_logger"):
            self._logger = configure_logger(self.verbose, self.tensorboard_log, "SeqGAIL")

    def _single_env(self) -> gym.Env:
        """A single env to copy for exact rollouts."""
        if self._crowdnav is not None:
            config, horizon = self._crowdnav
            env = CrowdNavEnv(config=config)
            env.set_horizon(horizon)
            return gym.wrappers.TimeLimit(env, horizon)
        if isinstance(self.env, DummyVecEnv):
            return self.env.envs[0]
        raise ValueError(
            "on non-CrowdNav envs SeqGAIL copies the env for its rollouts: pass a gym.Env or a "
            f"DummyVecEnv, not a {type(self.env).__name__}"
        )

    # ----------------------------------------------------------------------- learning
    def learn(
        self: SelfSeqGAIL,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "SeqGAIL",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfSeqGAIL:
        """Pre-train G (MLE) and D (first call only), then run adversarial rounds until
        ``total_timesteps`` generated env steps (Monte-Carlo completions are counted apart,
        in ``mc_timesteps``): :meth:`prepare`, :meth:`pretrain_generator`,
        :meth:`pretrain_discriminator`, then :meth:`train_round` repeatedly. With
        ``val_selection`` the generator ends as it was after the round of this call with
        the best :meth:`val_scores` (``selected_round``; the call's starting point counts;
        an earlier round's generator is copied into the rollout network too), and the
        scores are logged under ``val/``.

        :param total_timesteps: generated env steps to train for (0: pre-training only).
        :param callback: SB3 callback(s); ``on_step`` runs once per generated env step.
        :param log_interval: dump the logs every this many adversarial rounds.
        :param tb_log_name: the tensorboard run name.
        :param reset_num_timesteps: restart the step counter.
        :param progress_bar: show tqdm bars for pre-training and the adversarial rounds.
        """
        if not isinstance(total_timesteps, int | np.integer) or total_timesteps < 0:
            raise ValueError(f"total_timesteps must be an int >= 0, got {total_timesteps!r}")
        total_timesteps, callback = self._setup_learn(
            int(total_timesteps), callback, reset_num_timesteps, tb_log_name, False
        )
        callback.on_training_start(locals(), globals())
        data = self.prepare()
        if not self._pretrained:
            self.pretrain_generator(data.train, data.val, progress_bar)
        if not self._d_pretrained:
            self.pretrain_discriminator(data)
        bar = tqdm(
            total=total_timesteps,
            initial=self.num_timesteps,
            desc="SeqGAIL adversarial",
            disable=not progress_bar or total_timesteps <= self.num_timesteps,
            unit="step",
        )
        select = (
            bool(self.val_selection)
            and data.val_engine is not None
            and self.num_timesteps < total_timesteps
        )
        best: tuple[float, int, dict[str, th.Tensor]] | None = None
        if select:
            best = (self.val_scores(data)["distance_metric"], self._rounds, self._generator_copy())
        while self.num_timesteps < total_timesteps:
            stats = self.train_round(data, callback, progress=bar.update)
            if best is not None:
                scores = self.val_scores(data)
                if scores["distance_metric"] < best[0]:
                    best = (scores["distance_metric"], stats.round, self._generator_copy())
                self.logger.record("val/distance_metric", scores["distance_metric"])
                self.logger.record("val/success_rate", scores["success_rate"])
                self.logger.record("val/best_distance_metric", best[0])
                self.logger.record("val/best_round", best[1])
            if log_interval and stats.round % log_interval == 0:
                self.logger.dump(self.num_timesteps)
            if stats.stopped:
                break
        bar.close()
        if best is not None:
            self.selected_round = best[1]
            if best[1] != self._rounds:
                self.policy.load_state_dict(best[2])
                self.rollout_policy.load_state_dict(best[2])
        callback.on_training_end()
        return self

    def _generator_copy(self) -> dict[str, th.Tensor]:
        """A detached copy of the generator's parameters and buffers."""
        return {k: v.detach().clone() for k, v in self.policy.state_dict().items()}

    def train_round(
        self,
        data: TrainingData | None = None,
        callback: BaseCallback | None = None,
        progress: Callable[[int], object] | None = None,
    ) -> RoundStats:
        """One adversarial round: ``g_steps`` generator updates (each generates
        ``batch_size`` paths, scores every step by ``n_rollouts`` Monte-Carlo completions
        and takes a policy-gradient step), then ``d_steps`` discriminator phases (each
        ``d_epochs`` epochs against fresh generated paths).

        Advances ``num_timesteps`` (generated steps) and ``mc_timesteps`` (completion steps)
        and records the round's values in the logger without dumping them (``learn`` dumps
        every ``log_interval`` rounds). ``learn`` runs the pre-training first; a round on a
        model that was not pre-trained starts the adversarial phase from scratch.

        :param data: from :meth:`prepare` (None: ``self.prepare()``).
        :param callback: an initialised SB3 callback (``learn`` passes its own):
            ``on_rollout_start``/``on_rollout_end`` around the g-steps, ``on_step`` once
            per generated step; ``on_step`` returning False skips the remaining g-steps
            (the d-steps still run) and sets ``stopped``.
        :param progress: called after each g-step with the steps it added (e.g. a tqdm
            bar's ``update``).
        :return: the round's :class:`RoundStats`.
        """
        if data is None:
            data = self.prepare()
        self._ensure_logger()
        start = time.perf_counter()
        self._rounds += 1
        mc_before = self.mc_timesteps
        if callback is not None:
            callback.on_rollout_start()
        g_stats: list[dict[str, float]] = []
        generated, stopped = 0, False
        for _ in range(self.g_steps):
            before = self.num_timesteps
            paths, stats = self._generator_step(data)
            g_stats.append(stats)
            stopped = not self._count_steps(paths, callback)
            generated += self.num_timesteps - before
            if progress is not None:
                progress(self.num_timesteps - before)
            if stopped:
                break
        if callback is not None:
            callback.on_rollout_end()
        d_stats = [
            self._train_discriminator(data, self.d_epochs, "discriminator")
            for _ in range(self.d_steps)
        ]
        elapsed = time.perf_counter() - start
        self.logger.record("time/round_s", elapsed)
        if generated:
            self.logger.record("time/round_s_per_1k_steps", 1000 * elapsed / generated)
        self.logger.record("time/rounds", self._rounds)
        self.logger.record("time/total_timesteps", self.num_timesteps)
        self.logger.record("time/mc_timesteps", self.mc_timesteps)
        return RoundStats(
            self._rounds, generated, self.mc_timesteps - mc_before, g_stats, d_stats, stopped
        )

    def _count_steps(self, paths: GeneratedPaths, callback: BaseCallback | None) -> bool:
        """Advance num_timesteps by the generated steps, calling the callback per step."""
        if callback is None:
            self.num_timesteps += int(paths.lengths.sum())
            return True
        for _ in range(int(paths.lengths.sum())):
            self.num_timesteps += 1
            if not callback.on_step():
                return False
        return True

    def _demo_batch(self, demos: Sequence[Demonstration]) -> SequenceBatch:
        n = int(self.action_space.n)
        return pad_episodes(demos, n, self.policy.mask_slice, self.device)

    def pretrain_generator(
        self,
        train: Sequence[Demonstration] | None = None,
        val: Sequence[Demonstration] | None = None,
        progress_bar: bool = False,
    ) -> dict[str, float]:
        """Maximum-likelihood pre-training of G with early stopping on the validation NLL
        (keeps the best epoch). Returns the final ``train_nll``, ``val_nll``, ``val_accuracy``
        and ``epochs``. ``learn()`` calls it once, with :meth:`prepare`'s ``train`` and
        ``val`` (the defaults)."""
        if train is None or val is None:
            data = self.prepare()
            train, val = data.train, data.val
        self._ensure_logger()
        start = time.perf_counter()
        stats = updates.mle_pretraining(
            self.policy,
            train,
            val,
            n_actions=int(self.action_space.n),
            lr=self.lr_schedule(1.0),
            epochs=self.pretrain_epochs,
            batch_size=self.pretrain_batch_size,
            patience=self.pretrain_patience,
            max_grad_norm=self.max_grad_norm,
            rng=self._rng,
            device=self.device,
            record=self.logger.record,
            progress_bar=progress_bar,
        )
        self.rollout_policy.load_state_dict(self.policy.state_dict())
        self._pretrained = True
        self.logger.record("time/pretrain_s", time.perf_counter() - start)
        self.logger.dump(self.num_timesteps)
        return stats

    def pretrain_discriminator(self, data: TrainingData | None = None) -> dict[str, float]:
        """Pre-train D for ``d_pretrain_epochs`` against fresh generated paths, then dump
        the logs. Returns its logged ``d_pretrain/`` values (empty for 0 epochs). ``learn()``
        calls it once, after :meth:`pretrain_generator`.

        :param data: from :meth:`prepare` (None: ``self.prepare()``).
        """
        if data is None:
            data = self.prepare()
        self._ensure_logger()
        stats = self._train_discriminator(data, self.d_pretrain_epochs, "d_pretrain")
        self._d_pretrained = True
        self.logger.dump(self.num_timesteps)
        return stats

    def _generator_step(self, data: TrainingData) -> tuple[GeneratedPaths, dict[str, float]]:
        """One g-step: generate, score every step (MC), policy-gradient update. Returns the
        paths and the values it logged."""
        train, engine = data.train, data.engine
        t0 = time.perf_counter()
        idx = self._rng.integers(0, len(train), self.batch_size)
        self.policy.set_training_mode(False)
        gen_shield, roll_shield = self._shields()
        paths = engine.generate(
            self.policy, self.discriminator, idx, generator=self._sampler, shield=gen_shield
        )
        t1 = time.perf_counter()
        if self.monte_carlo:
            scored = engine.step_rewards(
                paths,
                self.rollout_policy,
                self.discriminator,
                self.n_rollouts,
                generator=self._sampler,
                shield=roll_shield,
                state_values=bool(self.state_baseline),
            )
        else:
            scored = engine.sequence_rewards(paths)
        t2 = time.perf_counter()
        self.mc_timesteps += scored.mc_steps
        valid = paths.valid.float()
        advantage = scored.rewards
        if scored.values is not None:
            advantage = scored.rewards - scored.values
        if self.normalize_rewards:
            r = advantage[paths.valid]
            advantage = (advantage - r.mean()) / (r.std() + 1e-8)
        loss, approx_kl = updates.policy_gradient(
            self.policy,
            paths,
            advantage,
            lr=self.pg_learning_rate,
            epochs=int(self.pg_epochs),
            clip=float(self.pg_clip),
            ent_coef=self.ent_coef,
            mle_coef=self.mle_coef,
            max_grad_norm=self.max_grad_norm,
            mle_batch=lambda: self._demo_batch(
                [train[i] for i in self._rng.integers(0, len(train), self.batch_size)]
            ),
        )
        updates.follow(self.rollout_policy, self.policy, self.rollout_update_rate)
        lengths = paths.lengths.float()
        path_len = [
            float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in paths.positions
        ]
        adv = advantage[paths.valid]
        demo_dist = [
            directed_distance(p, demo)
            for p, i in zip(paths.positions, paths.demo_index, strict=True)
            if len(p) and (demo := train[int(i)].positions) is not None
        ]
        stats = {
            "train/pg_loss": loss,
            "train/approx_kl": approx_kl,
            "train/mean_reward": float((scored.rewards * valid).sum() / valid.sum()),
            "train/advantage_std": float(adv.std()) if len(adv) > 1 else 0.0,
            "train/mean_q": scored.mean_q,
            "train/penalty_rate": scored.invalid_rate,
            "train/all_failed_rate": scored.all_failed_rate,
            "rollout/shield_restricted": _shield_restricted(self.policy, paths),
            "rollout/success_rate": float(paths.success.mean()),
            "rollout/collision_rate": float(paths.collision.mean()),
            "rollout/completion_success_rate": scored.success_rate,
            "rollout/mean_d": float(paths.d_prob.mean()),
            "rollout/ep_len_mean": float(lengths.mean()),
            "rollout/path_length_m": float(np.mean(path_len)) if path_len else float("nan"),
            # D(P, P_demo), m: the path term's distance (logged with or without the term)
            "rollout/demo_path_distance_m": (
                float(np.mean(demo_dist)) if demo_dist else float("nan")
            ),
            "time/generate_s": t1 - t0,
            "time/mc_s": t2 - t1,
            "time/g_update_s": time.perf_counter() - t2,
        }
        for key, value in stats.items():
            self.logger.record(key, value)
        return paths, stats

    def _train_discriminator(self, data: TrainingData, epochs: int, tag: str) -> dict[str, float]:
        """Train D for ``epochs`` on the demonstrations (label 1) against one fresh
        generated path per demonstration (label 0); clamp its weights after every update.
        Returns the values it logged under ``tag``."""
        if epochs == 0:
            return {}
        train, engine = data.train, data.engine
        t0 = time.perf_counter()
        n = int(self.action_space.n)
        obs_mask = self.policy.mask_slice
        self.policy.set_training_mode(False)
        neg = engine.generate(
            self.policy,
            self.discriminator,
            np.arange(len(train)),
            generator=self._sampler,
            shield=self._shields()[0],
            trace=False,  # no completions from D's paths
        )
        d = updates.discriminator_epochs(
            self.discriminator,
            self.d_optimizer,
            pad_episodes(train, n, obs_mask),
            neg,
            epochs=epochs,
            batch_size=self.batch_size,
            clip_value=self.clip_value,
            rng=self._rng,
        )
        stats = {f"{tag}/{k}": v for k, v in d.items()}
        stats[f"time/{tag}_s"] = time.perf_counter() - t0
        for key, value in stats.items():
            self.logger.record(key, value)
        return stats

    # --------------------------------------------------------------------- prediction
    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Actions and the next LSTM state (see :meth:`SeqGAILPolicy.predict`); works with
        SB3's ``evaluate_policy`` (masks come from CrowdNav's observation)."""
        return self.policy.predict(
            observation,
            state,  # type: ignore[arg-type]
            episode_start,
            deterministic,
            action_masks,
        )

    #: The :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag: the
    #: deterministic action is the argmax of :meth:`scored_step`'s logits.
    argmax_acts = True

    def scored_step(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """(n_envs, n) the masked logits ``predict`` chooses from and the next LSTM state, from
        one LSTM step (:meth:`SeqGAILPolicy.scored_step`; the
        :class:`~seqgail_algo.common.scoring.ActionScorer` protocol)."""
        return self.policy.scored_step(
            observation,
            state,  # type: ignore[arg-type]
            episode_start,
        )


def _shield_restricted(policy: SeqGAILPolicy, paths: GeneratedPaths) -> float:
    """Share of generated steps at which the safety layer ruled out the policy's own argmax
    (0 without shielded generation)."""
    if paths.masks is None:
        return 0.0
    with th.no_grad():
        best = policy.sequence_logits(paths.observations).argmax(-1)
    kept = paths.masks.gather(-1, best[..., None])[..., 0]
    return float((~kept & paths.valid).sum() / paths.valid.sum())


def _finite(v: Any) -> bool:
    return (
        isinstance(v, int | float | np.floating | np.integer)
        and not isinstance(v, bool)
        and (math.isfinite(float(v)))
    )
