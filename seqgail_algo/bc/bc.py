"""Behavioural cloning: an SB3 actor-critic policy fitted to demonstrations by masked NLL.

The policy is an sb3-contrib ``MaskableActorCriticPolicy``
(by default), so that GAIL / MaskablePPO can start from it. Training minimises the negative
log-likelihood of the demonstrated actions under the policy's distribution restricted to the
allowed actions (CrowdNav carries the action mask in the last ``n`` observation slots; other
envs allow every action), minus an entropy bonus, plus an L2 penalty on the weights; it runs
offline epochs and stops early when the validation NLL stops improving, keeping the best
weights.

>>> import gymnasium as gym, crowdnav_env
>>> from seqgail_algo import BC
>>> env = gym.make("CrowdNav-v0")
>>> model = BC("MlpPolicy", env, "crowdnav/room/rrtstar-v0", n_epochs=1).learn()
>>> obs, _ = env.reset(seed=0)
>>> action, _ = model.predict(obs)
>>> bool(env.unwrapped.action_masks()[action])
True
"""

from __future__ import annotations

import copy
import time
from typing import Any, ClassVar, NamedTuple, Protocol, TypeVar, cast

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import (
    MaskableActorCriticPolicy,
    MaskableMultiInputActorCriticPolicy,
)
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import configure_logger
from torch import nn
from torch.nn import functional as F

from crowdnav_env.detection import mask_slice, masks_in_observations
from seqgail_algo.bc.config import BCConfig
from seqgail_algo.common.config import Configured
from seqgail_algo.common.demonstrations import (
    load_episodes,
    split_episodes,
    transitions,
)
from seqgail_algo.common.extractors import CostmapExtractor
from seqgail_algo.common.masking import MASKED_LOGIT, masks_from_observations
from seqgail_algo.common.observations import (
    as_observed,
    is_dict_space,
    pack,
    unpack,
    vector_part,
)
from seqgail_algo.common.saving import (
    SafeLoadingAlgorithm,
    attach_spec,
    register_safe_class,
    spec_names,
)

SelfBC = TypeVar("SelfBC", bound="BC")

_POLICY_PARTS = ("pi_features_extractor", "mlp_extractor", "action_net")


class BCBatch(NamedTuple):
    """Demonstration pairs as tensors."""

    observations: th.Tensor  # (N, D) float32 (dict observations: packed, see common.observations)
    actions: th.Tensor  # (N,) int64
    masks: th.Tensor  # (N, n) bool allowed actions (the demonstrated one always allowed)


class BCMetrics(NamedTuple):
    """Mean masked NLL (nats), accuracy of the most likely action and entropy (nats)."""

    nll: float
    accuracy: float
    entropy: float


class _ActorPath(Protocol):
    """The actor parts (:data:`_POLICY_PARTS`) of ``ActorCriticPolicy`` and
    ``MaskableActorCriticPolicy``, which share no base class declaring them."""

    pi_features_extractor: BaseFeaturesExtractor
    mlp_extractor: MlpExtractor
    action_net: nn.Module


register_safe_class(BCConfig)  # saved models hold it as plain data


def policy_logits(policy: BasePolicy, observations: th.Tensor, masks: th.Tensor) -> th.Tensor:
    """(N, n) action logits of an SB3 actor-critic policy, :data:`MASKED_LOGIT` where masked.

    Works for ``ActorCriticPolicy`` and ``MaskableActorCriticPolicy`` (the actor path of both),
    and their multi-input forms, whose observations come packed
    (:mod:`seqgail_algo.common.observations`).
    """
    space = policy.observation_space
    raw: th.Tensor | dict[str, th.Tensor] = observations
    if isinstance(space, spaces.Dict):
        raw = unpack(observations, space)
    obs = preprocess_obs(raw, space, policy.normalize_images)
    actor = cast(_ActorPath, policy)  # BC checks the parts exist (BC._setup_model)
    latent = actor.mlp_extractor.forward_actor(actor.pi_features_extractor(obs))
    return actor.action_net(latent).masked_fill(~masks, MASKED_LOGIT)


def actor_scores(policy: Any, observation: np.ndarray | dict[str, np.ndarray]) -> np.ndarray:
    """(N, n) the unmasked actor logits of an SB3 actor-critic policy for numpy observations:
    the scores BC, GAIL's generator, PPO and MaskablePPO rank their moves by (their
    :meth:`~seqgail_algo.common.scoring.ActionScorer.scored_step`)."""
    raw, _ = policy.obs_to_tensor(observation)
    obs_t = pack(raw, policy.observation_space)  # dict observations as policy_logits takes them
    n = int(policy.action_space.n)
    everything = th.ones((len(obs_t), n), dtype=th.bool, device=policy.device)
    with th.inference_mode():
        return policy_logits(policy, obs_t, everything).cpu().numpy()


class BC(Configured, SafeLoadingAlgorithm):
    """Behavioural cloning with action masks (SB3 ``BaseAlgorithm``).

    :param policy: policy class or alias ("MlpPolicy": ``MaskableActorCriticPolicy``;
        "MultiInputPolicy": its multi-input form, for CrowdNav's ``observation="dict"``, with a
        small CNN over the costmap (:class:`~seqgail_algo.common.extractors.CostmapExtractor`)
        unless ``policy_kwargs`` name another extractor), or an existing actor-critic policy
        instance to train in place (GAIL's warm start does so).
    :param env: the env (Gymnasium env, id or VecEnv) whose spaces the demonstrations use; on
        CrowdNav the action mask is read from the observation's last ``n`` slots.
    :param demonstrations: a Minari id, a dataset path, a ``MinariDataset`` or a sequence of
        episodes (see :mod:`seqgail_algo.common.demonstrations`); optional only when loading a
        saved model.
    :param config: every BC setting (:class:`~seqgail_algo.bc.config.BCConfig`: batch size,
        epochs, patience, validation share, entropy and L2 weights); None: the defaults.
    :param learning_rate: Adam step size (SB3's argument).
    :param policy_kwargs: passed to the policy class (e.g. ``net_arch``).
    :param tensorboard_log: tensorboard log folder (None: none).
    :param verbose: 0 silent, 1 per-epoch logs to stdout.
    :param device: torch device ("auto", "cpu", "cuda").
    :param seed: seeds torch, numpy, the episode split and the minibatch order.
    :param _init_setup_model: build the policy now (False when loading).
    :param settings: settings replacing ``config``'s, by name (``n_epochs=20``); an unknown
        name or a bad value raises ``ValueError`` with every error and the valid names.

    ``save`` / ``load`` as in SB3; ``load`` runs no code from the file (it rebuilds the pickled
    entries of the zip from plain data, see :mod:`seqgail_algo.common.saving`), and
    ``load(path, trusted=True)`` opts in to unpickling, for older or foreign zips you trust.
    """

    config_class = BCConfig
    config: BCConfig
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MaskableActorCriticPolicy,
        "MultiInputPolicy": MaskableMultiInputActorCriticPolicy,
    }
    #: Any policy with the actor-critic parts :data:`_POLICY_PARTS` (``ActorCriticPolicy``,
    #: ``MaskableActorCriticPolicy``; checked by ``_setup_model``).
    policy: BasePolicy

    def __init__(
        self,
        policy: str | type[BasePolicy] | BasePolicy,
        env: GymEnv | str | None,
        demonstrations: Any = None,
        config: BCConfig | None = None,
        learning_rate: float = 1e-3,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        device: th.device | str = "auto",
        seed: int | None = None,
        _init_setup_model: bool = True,
        **settings: Any,
    ) -> None:
        given = policy if isinstance(policy, BasePolicy) else None
        super().__init__(
            type(policy) if isinstance(policy, BasePolicy) else policy,
            env,
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=given.device if given is not None else device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Discrete,),
        )
        self._given_policy = given
        self.demonstrations = demonstrations
        if config is not None and not isinstance(config, BCConfig):
            raise ValueError(f"config must be a BCConfig, got {type(config).__name__}")
        self.config = (config or BCConfig()).replace(**settings)
        self.obs_mask: slice | None = None
        self.best_val_nll = float("inf")
        self._train: BCBatch | None = None
        self._val: BCBatch | None = None
        if _init_setup_model:
            if self.env is None and given is None:
                raise ValueError("BC needs an env (or a policy instance) to know its spaces")
            self._setup_model()

    # ------------------------------------------------------------------ set-up
    def _check_hyperparameters(self) -> None:
        lr = self.learning_rate
        if not callable(lr) and not (isinstance(lr, float | int) and lr > 0):
            raise ValueError(f"learning_rate must be a number > 0, got {self.learning_rate!r}")

    def _setup_model(self) -> None:
        self._adopt_config()
        self._check_hyperparameters()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if self._given_policy is not None:
            self.policy = self._given_policy
            self.observation_space = self.policy.observation_space
            self.action_space = self.policy.action_space
        else:
            kwargs = dict(self.policy_kwargs)
            if is_dict_space(self.observation_space):
                kwargs.setdefault("features_extractor_class", CostmapExtractor)
            self.policy = self.policy_class(
                self.observation_space, self.action_space, self.lr_schedule, **kwargs
            ).to(self.device)
        missing = [p for p in _POLICY_PARTS if not hasattr(self.policy, p)]
        if missing:
            raise ValueError(
                f"BC trains actor-critic policies (ActorCriticPolicy, MaskableActorCriticPolicy); "
                f"{type(self.policy).__name__} has no {missing}"
            )
        if not isinstance(self.action_space, spaces.Discrete):
            raise ValueError(f"BC needs a Discrete action space, got {self.action_space}")
        obs_space = self.observation_space
        box = isinstance(obs_space, spaces.Box) and len(obs_space.shape) >= 1
        if not box and not is_dict_space(obs_space):
            raise ValueError(
                "BC needs a Box observation space or CrowdNav's dict one, got "
                f"{self.observation_space}"
            )
        if self.env is not None:
            self.obs_mask = mask_slice(self.env)
        # BC's own optimizer (a policy instance keeps its optimizer for its algorithm).
        self.optimizer = th.optim.Adam(self.policy.parameters(), lr=self.lr_schedule(1.0))
        if self.demonstrations is not None:
            self.set_demonstrations(self.demonstrations)

    def set_demonstrations(self, demonstrations: Any) -> None:
        """(Re)load the demonstrations and split them into training and validation pairs.

        :param demonstrations: see the class docstring.
        """
        episodes = load_episodes(demonstrations)
        episodes = as_observed(episodes, self.observation_space, self.action_space, self.env, "BC")
        train, val = split_episodes(episodes, self.val_fraction, seed=self.seed or 0)
        self.demonstrations = episodes
        self._train = self.make_batch(*transitions(train))
        self._val = self.make_batch(*transitions(val)) if val else None

    def make_batch(self, observations: np.ndarray, actions: np.ndarray) -> BCBatch:
        """Demonstration pairs as a :class:`BCBatch` (the demonstrated action always allowed).

        :param observations: (N, D) (packed) observations.
        :param actions: (N,) integer actions.
        """
        obs = th.as_tensor(observations, dtype=th.float32, device=self.device)
        act = th.as_tensor(actions, dtype=th.int64, device=self.device)
        assert isinstance(self.action_space, spaces.Discrete)  # checked by _setup_model
        masks = masks_from_observations(obs, int(self.action_space.n), self.obs_mask)
        masks = masks.to(self.device)
        masks[th.arange(len(act), device=self.device), act] = True
        return BCBatch(obs, act, masks)

    # ------------------------------------------------------------------ training
    def _loss(self, batch: BCBatch) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
        """(loss, nll, entropy, accuracy) of a batch, as tensors."""
        logits = policy_logits(self.policy, batch.observations, batch.masks)
        log_probs = F.log_softmax(logits, dim=-1)
        nll = F.nll_loss(log_probs, batch.actions)
        entropy = -(log_probs.exp() * log_probs).sum(-1).mean()
        accuracy = (logits.argmax(-1) == batch.actions).float().mean()
        loss = nll - self.ent_weight * entropy
        if self.l2_weight > 0:
            loss = loss + self.l2_weight * sum(p.square().sum() for p in self.policy.parameters())
        return loss, nll, entropy, accuracy

    def evaluate(self, batch: BCBatch | None = None, chunk: int = 8192) -> BCMetrics:
        """Masked NLL, accuracy and entropy on a batch (default: the validation pairs).

        :param batch: pairs to score (None: the validation split, else the training split).
        :param chunk: pairs per forward pass.
        """
        if batch is None:
            batch = self._val if self._val is not None else self._train
        if batch is None:
            raise ValueError("no demonstrations: pass them to BC(...) or set_demonstrations()")
        self.policy.set_training_mode(False)
        sums = np.zeros(3)
        n = len(batch.actions)
        with th.no_grad():
            for start in range(0, n, chunk):
                part = BCBatch(*(t[start : start + chunk] for t in batch))
                _, nll, ent, acc = self._loss(part)
                sums += np.array([nll.item(), acc.item(), ent.item()]) * len(part.actions)
        nll, acc, ent = sums / n
        return BCMetrics(float(nll), float(acc), float(ent))

    def learn(
        self: SelfBC,
        total_timesteps: int | None = None,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "BC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfBC:
        """Fit the policy offline.

        :param total_timesteps: demonstration pairs to process (gradient steps times batch
            size); None: ``n_epochs`` epochs. Either way early stopping may end it sooner.
        :param callback: called once per gradient step (``num_timesteps`` counts the pairs
            processed); returning False stops training.
        :param log_interval: epochs between logger dumps.
        :param tb_log_name: tensorboard run name.
        :param reset_num_timesteps: restart ``num_timesteps`` at 0.
        :param progress_bar: show a tqdm bar over epochs, with the epoch's training NLL and
            the best validation NLL so far.
        :return: self, with the best-validation weights.
        """
        if self._train is None:
            raise ValueError("no demonstrations: pass them to BC(...) or set_demonstrations()")
        if log_interval < 1:
            raise ValueError(f"log_interval must be >= 1, got {log_interval}")
        n = len(self._train.actions)
        epochs, budget = self._epochs_and_budget(total_timesteps, n)
        self._start_learning(budget, tb_log_name, reset_num_timesteps)
        cb: BaseCallback = self._init_callback(callback, progress_bar=False)
        cb.on_training_start(locals(), globals())
        rng = np.random.default_rng(self.seed)
        bar = None
        if progress_bar:
            from tqdm import tqdm

            bar = tqdm(total=epochs, desc="BC epochs")
        best_state, self.best_val_nll, stale = None, float("inf"), 0
        processed = 0
        for epoch in range(1, epochs + 1):
            sums, processed, go_on = self._fit_epoch(epoch, rng, budget, processed, cb)
            means = sums / max(1, min(n, processed - (epoch - 1) * n))
            self._record_epoch(epoch, means)
            if self._val is not None:
                best_state, stale = self._validate_epoch(best_state, stale)
                if stale >= self.patience:
                    go_on = False
            elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
            self.logger.record("time/time_elapsed", elapsed)
            self.logger.record("time/pairs_per_second", int(processed / elapsed))
            if epoch % log_interval == 0 or not go_on or epoch == epochs:
                self.logger.dump(step=self.num_timesteps)
            if bar is not None:
                loss = {"nll": f"{means[0]:.3f}"}
                if self._val is not None:
                    loss["val_nll"] = f"{self.best_val_nll:.3f}"  # the best so far
                bar.set_postfix(loss, refresh=False)
                bar.update(1)
            if not go_on:
                break
        if bar is not None:
            bar.close()
        if best_state is not None:
            self.policy.load_state_dict(best_state)
        self.policy.set_training_mode(False)
        cb.on_training_end()
        return self

    def _epochs_and_budget(self, total_timesteps: int | None, n: int) -> tuple[int, int]:
        """The epochs over the ``n`` training pairs and the pairs to process: ``n_epochs``
        epochs when ``total_timesteps`` is None, else enough epochs for that many pairs."""
        epochs = self.n_epochs
        if total_timesteps is not None:
            if total_timesteps < 1:
                raise ValueError(f"total_timesteps must be >= 1 or None, got {total_timesteps}")
            epochs = -(-int(total_timesteps) // n)
        return epochs, (epochs * n if total_timesteps is None else int(total_timesteps))

    def _start_learning(self, budget: int, tb_log_name: str, reset_num_timesteps: bool) -> None:
        """SB3's counters and timer for a ``learn`` of ``budget`` pairs, and its logger."""
        if reset_num_timesteps:
            self.num_timesteps = 0
        self._num_timesteps_at_start = self.num_timesteps
        self._total_timesteps = self.num_timesteps + budget
        self.start_time = time.time_ns()
        if not self._custom_logger:
            self._logger = configure_logger(
                self.verbose, self.tensorboard_log, tb_log_name, reset_num_timesteps
            )

    def _fit_epoch(
        self,
        epoch: int,
        rng: np.random.Generator,
        budget: int,
        processed: int,
        cb: BaseCallback,
    ) -> tuple[np.ndarray, int, bool]:
        """One epoch of gradient steps over the training pairs in ``rng``'s order, until
        ``budget`` pairs are processed in all (``processed`` before it) or ``cb`` stops.
        Returns the pair-weighted sums of (nll, accuracy, entropy), the pairs processed in all
        and whether to go on."""
        assert self._train is not None
        n = len(self._train.actions)
        self.policy.set_training_mode(True)
        order = th.as_tensor(rng.permutation(n), device=self.device)
        sums = np.zeros(3)
        for start in range(0, n, self.batch_size):
            idx = order[start : start + self.batch_size][: budget - processed]
            batch = BCBatch(*(t[idx] for t in self._train))
            loss, nll, ent, acc = self._loss(batch)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            self._n_updates += 1
            sums += np.array([nll.item(), acc.item(), ent.item()]) * len(idx)
            processed += len(idx)
            self.num_timesteps += len(idx)
            cb.update_locals(locals())
            if not cb.on_step() or processed >= budget:
                return sums, processed, False
        return sums, processed, True

    def _record_epoch(self, epoch: int, means: np.ndarray) -> None:
        """Log an epoch's mean training (nll, accuracy, entropy) and the updates so far."""
        train_nll, train_acc, train_ent = means
        self.logger.record("train/epoch", epoch)
        self.logger.record("train/nll", train_nll)
        self.logger.record("train/accuracy", train_acc)
        self.logger.record("train/entropy", train_ent)
        self.logger.record("train/n_updates", self._n_updates)

    def _validate_epoch(
        self, best_state: dict[str, Any] | None, stale: int
    ) -> tuple[dict[str, Any] | None, int]:
        """Score the held-out pairs and log it; a better NLL than ``best_val_nll`` becomes the
        best (its weights copied). Returns the best weights so far (None: none yet) and the
        epochs since the last improvement."""
        assert self._val is not None
        val = self.evaluate(self._val)
        self.logger.record("val/nll", val.nll)
        self.logger.record("val/accuracy", val.accuracy)
        if val.nll < self.best_val_nll - 1e-6:
            self.best_val_nll, stale = val.nll, 0
            best_state = copy.deepcopy(self.policy.state_dict())
        else:
            stale += 1
        self.logger.record("val/best_nll", self.best_val_nll)
        return best_state, stale

    # ------------------------------------------------------------------ inference
    def action_masks_of(self, observation: np.ndarray | dict[str, np.ndarray]) -> np.ndarray | None:
        """Allowed actions read from observations (CrowdNav), or None for other envs.

        :param observation: (D,) or (N, D) observations (or a dict of them).
        """
        return masks_in_observations(vector_part(observation), self.obs_mask)

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The most likely (or a sampled) allowed action for one observation or a batch.

        :param observation: (D,) or a VecEnv's (N, D) observations.
        :param state: unused (no recurrence); returned as is.
        :param episode_start: unused.
        :param deterministic: argmax (True) or sample from the masked distribution.
        :param action_masks: (n,) or (N, n) allowed actions; None: read from the observation
            on CrowdNav, all allowed elsewhere.
        :return: (actions, state): an int array, () for one observation, (N,) for a batch.
        """
        raw, vectorized = self.policy.obs_to_tensor(observation)
        obs_t = pack(raw, self.observation_space)
        assert isinstance(obs_t, th.Tensor)
        if action_masks is None:
            action_masks = self.action_masks_of(observation)
        assert isinstance(self.action_space, spaces.Discrete)  # checked by _setup_model
        n = int(self.action_space.n)
        if action_masks is None:
            masks = th.ones((len(obs_t), n), dtype=th.bool, device=self.device)
        else:
            masks = th.as_tensor(np.asarray(action_masks), device=self.device).reshape(-1, n)
            masks = masks.bool()
        self.policy.set_training_mode(False)
        with th.inference_mode():
            logits = policy_logits(self.policy, obs_t, masks)
            if deterministic:
                actions = logits.argmax(-1)
            else:
                actions = th.distributions.Categorical(logits=logits).sample()
        out = actions.cpu().numpy()
        return (out if vectorized else out.squeeze(0)), state

    #: The scores' argmax is not ``predict``'s action (that one is masked): the
    #: :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag.
    argmax_acts = False

    def scored_step(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """(N, n) the policy's unmasked action logits (its ranking of the moves, see
        :class:`~seqgail_algo.common.scoring.ActionScorer`) and ``state`` (no recurrence)."""
        return actor_scores(self.policy, observation), state

    # ------------------------------------------------------------------ saving
    def _excluded_save_params(self) -> list[str]:
        excluded = [
            *super()._excluded_save_params(),
            "demonstrations",
            "_given_policy",
            "_train",
            "_val",
        ]
        attach_spec(self, excluded)  # the plain data load() rebuilds pickled entries from
        return excluded

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "optimizer", *spec_names(self)], []
