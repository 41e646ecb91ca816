"""SeqGAIL: Sequence Generative Adversarial Imitation Learning (METHOD.md, Algorithm 1).

``learn()`` is made of public steps that can also be driven one by one (benchmarks, custom
schedules): :meth:`SeqGAIL.prepare` returns the :class:`TrainingData` (demonstrations and
rollout engine) that :meth:`SeqGAIL.pretrain_generator`,
:meth:`SeqGAIL.pretrain_discriminator` and :meth:`SeqGAIL.train_round` take. ``save`` and
``load`` come from the base class :class:`~seqgail_algo.seqgail.saved.SeqGAILSaving`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import configure_logger
from tqdm.auto import tqdm

from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.config import Configured
from seqgail_algo.common.demonstrations import Demonstration
from seqgail_algo.common.saving import register_safe_class
from seqgail_algo.seqgail import build, updates
from seqgail_algo.seqgail.config import SeqGAILConfig
from seqgail_algo.seqgail.data import TrainingData, crowdnav_world, held_out_scores, training_data
from seqgail_algo.seqgail.policies import SeqGAILMlpPolicy, SeqGAILPolicy
from seqgail_algo.seqgail.rewards import RewardConfig
from seqgail_algo.seqgail.rollouts import RolloutEngine
from seqgail_algo.seqgail.rounds import BestRound, RoundStats, generator_phase, round_times
from seqgail_algo.seqgail.saved import SeqGAILSaving
from seqgail_algo.seqgail.steps import GeneratorStep, discriminator_phase, generator_step

SelfSeqGAIL = TypeVar("SelfSeqGAIL", bound="SeqGAIL")
register_safe_class(SeqGAILConfig)  # saved models hold it as plain data


class SeqGAIL(Configured, SeqGAILSaving):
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
        the table of docs/seqgail.md); None: the defaults.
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
    # prepare()'s data (None before it and after a change of reward settings)
    _train_demos: list[Demonstration] | None
    _val_demos: list[Demonstration] | None
    _engine: RolloutEngine | None
    _val_engine: RolloutEngine | None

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
        self._crowdnav = crowdnav_world(self.env)
        self._pretrained = self._d_pretrained = False
        self._rounds = 0
        self.mc_timesteps = 0
        self._train_demos = self._val_demos = None
        self._engine = self._val_engine = None
        self._validate()
        build.check_policy_name(policy, getattr(self, "observation_space", None))
        if _init_setup_model:
            if demonstrations is None:
                raise ValueError(
                    "SeqGAIL needs demonstrations= (a Minari id such as "
                    "'crowdnav/room/rrtstar-v0', a path, a MinariDataset or episodes)"
                )
            self._setup_model()

    # --------------------------------------------------------------------- validation
    def _validate(self) -> None:
        """What the config cannot check alone (:func:`.build.check_settings`)."""
        build.check_settings(
            self.config,
            learning_rate=self.learning_rate,
            policy_kwargs=self.policy_kwargs,
            env=self.env,
            world=self._crowdnav,
            observation_space=getattr(self, "observation_space", None),
        )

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
        return build.reward_config(self.config)

    @property
    def safety_shield(self) -> SafetyShield | None:
        """The safety layer of shielded generation and completions (None off CrowdNav)."""
        return build.safety_shield(self.config, self._crowdnav)

    def _shields(self) -> tuple[SafetyShield | None, SafetyShield | None]:
        """The layer of generation and of the completions (None where switched off)."""
        shield = self.safety_shield
        return (
            shield if self.shield_generation else None,
            shield if self.shield_rollouts else None,
        )

    # -------------------------------------------------------------------------- setup
    def _setup_model(self) -> None:
        self._adopt_config()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        nets = build.build_networks(
            self.policy_class,
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            self.policy_kwargs,
            self.config,
            world=self._crowdnav,
            device=self.device,
        )
        self.policy, self.rollout_policy = nets.policy, nets.rollout_policy
        self.discriminator, self.d_optimizer = nets.discriminator, nets.d_optimizer
        self._sampler = th.Generator().manual_seed(0 if self.seed is None else int(self.seed))
        self._rng = np.random.default_rng(self.seed)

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
        data = training_data(
            self.demonstrations,
            self.reward_config,
            observation_space=self.observation_space,
            action_space=self.action_space,
            env=self.env,
            world=self._crowdnav,
            max_demos=self.max_demos,
            val_fraction=self.val_fraction,
            seed=self.seed or 0,
            workers=getattr(self, "rollout_workers", 1),  # models saved before it existed: 1
            normalize=None
            if self._pretrained
            else ((self.policy, self.rollout_policy), self.discriminator, self.policy.mask_slice),
        )
        self._train_demos, self._val_demos = data.train, data.val
        self._engine, self._val_engine = data.engine, data.val_engine
        return data

    def val_scores(self, data: TrainingData | None = None) -> dict[str, float]:
        """The generator's deterministic paths in the held-out demonstrations' scenarios
        (behind the layer when ``shield_generation``) against the demonstrated paths: mean
        distance metric (m) and success rate. What ``val_selection`` ranks rounds by.

        :raises ValueError: no held-out demonstrations with robot paths.
        """
        if data is None:
            data = self.prepare()
        return held_out_scores(self.policy, self.discriminator, data, self._shields()[0])

    def _ensure_logger(self) -> None:
        """SB3's default logger when a step runs before ``learn()`` configured one."""
        if not hasattr(self, "_logger"):
            self._logger = configure_logger(self.verbose, self.tensorboard_log, "SeqGAIL")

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
        best = BestRound(self.val_scores(data), self._rounds, self.policy) if select else None
        while self.num_timesteps < total_timesteps:
            stats = self.train_round(data, callback, progress=bar.update)
            if best is not None:
                self._record(best.offer(self.val_scores(data), stats.round, self.policy))
            if log_interval and stats.round % log_interval == 0:
                self.logger.dump(self.num_timesteps)
            if stats.stopped:
                break
        bar.close()
        if best is not None:
            self.selected_round = best.restore((self.policy, self.rollout_policy), self._rounds)
        callback.on_training_end()
        return self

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
        phase = generator_phase(
            self, partial(self._generator_step, data), self.g_steps, callback, progress
        )
        d_stats = [
            self._train_discriminator(data, self.d_epochs, "discriminator")
            for _ in range(self.d_steps)
        ]
        elapsed = time.perf_counter() - start
        self._record(
            round_times(
                elapsed, phase.generated, self._rounds, self.num_timesteps, self.mc_timesteps
            )
        )
        mc_steps = self.mc_timesteps - mc_before
        return RoundStats(
            self._rounds, phase.generated, mc_steps, phase.stats, d_stats, phase.stopped
        )

    def pretrain_generator(
        self,
        train: Sequence[Demonstration] | None = None,
        val: Sequence[Demonstration] | None = None,
        progress_bar: bool = False,
    ) -> dict[str, float]:
        """Maximum-likelihood pre-training of G with early stopping on the validation NLL
        (keeps the best epoch). Returns the final ``train_nll``, ``val_nll``, ``val_accuracy``
        and ``epochs``. Each epoch's values are logged (``pretrain/``) and dumped as one row,
        at step = the epoch (1, 2, ...), so that tensorboard draws them per epoch. ``learn()``
        calls it once, with :meth:`prepare`'s ``train`` and ``val`` (the defaults)."""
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
            dump=self.logger.dump,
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

    def _generator_step(self, data: TrainingData) -> GeneratorStep:
        """One g-step (:func:`.steps.generator_step`: generate, score every step (MC),
        policy-gradient update); counts its completion steps and records its values."""
        nets = (self.policy, self.rollout_policy, self.discriminator)
        step = generator_step(
            *nets, data, self.config, shields=self._shields(), device=self.device, **self._streams()
        )
        self.mc_timesteps += step.mc_steps
        self._record(step.stats)
        return step

    def _train_discriminator(self, data: TrainingData, epochs: int, tag: str) -> dict[str, float]:
        """One discriminator phase of ``epochs`` (:func:`.steps.discriminator_phase`);
        records and returns the values it logged under ``tag``."""
        nets = (self.policy, self.discriminator, self.d_optimizer)
        shield = self._shields()[0]
        stats = discriminator_phase(
            *nets, data, self.config, epochs=epochs, tag=tag, shield=shield, **self._streams()
        )
        self._record(stats)
        return stats

    def _streams(self) -> dict[str, Any]:
        """The random streams and the action count every phase of training takes."""
        return {"rng": self._rng, "sampler": self._sampler, "n_actions": int(self.action_space.n)}

    def _record(self, stats: dict[str, float]) -> None:
        for key, value in stats.items():
            self.logger.record(key, value)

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
