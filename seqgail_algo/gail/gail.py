"""GAIL (Ho & Ermon 2016): a PPO / MaskablePPO generator trained on a discriminator's reward.

A per-transition discriminator D(s, a) = sigmoid(f(s, a)) (an MLP on the observation,
standardised by the expert's statistics, and the one-hot action) learns by binary
cross-entropy to tell demonstrated pairs (label 1) from the generator's latest rollout
(label 0), with a zero-centred gradient penalty on interpolated inputs. It is trained between
PPO rollouts by a callback's ``_on_rollout_end`` reading the rollout buffer; the generator,
an unmodified SB3 ``PPO`` or sb3-contrib ``MaskablePPO``, sees the discriminator reward
through :class:`DiscriminatorRewardVecEnv`, which only replaces the rewards (dones, infos
and so SB3's ``TimeLimit.truncated`` bootstrapping stay as they are).

Rewards (``reward=``), with f the discriminator's logit:

* ``"airl"`` (default): log D - log(1 - D) = f. Neither always positive (a survival bonus
  that would make the agent avoid reaching the goal, which terminates the episode) nor always
  negative (which would reward colliding early).
* ``"gail"``: -log(1 - D) = softplus(f) >= 0 (Ho & Ermon's form).
* ``"log_d"``: log D = -softplus(-f) <= 0.

>>> import gymnasium as gym, crowdnav_env
>>> from seqgail_algo.common.demonstrations import load_episodes
>>> from seqgail_algo import GAIL
>>> env = gym.make("CrowdNav-v0")
>>> demos = load_episodes("crowdnav/room/rrtstar-v0", env, max_episodes=5)
>>> model = GAIL("MlpPolicy", env, demos, generator_kwargs={"n_steps": 64, "batch_size": 64})
>>> model = model.learn(64)
>>> obs, _ = env.reset(seed=0)
>>> action, _ = model.predict(obs)
>>> bool(env.unwrapped.action_masks()[action])
True
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from sb3_contrib.common.maskable.utils import is_masking_supported
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from torch import nn
from torch.nn import functional as F

from crowdnav_env.detection import mask_slice, masks_in_observations
from seqgail_algo.bc.bc import BC, actor_scores
from seqgail_algo.common.config import Configured
from seqgail_algo.common.demonstrations import load_episodes, transitions
from seqgail_algo.common.distributions import unvalidated_distributions
from seqgail_algo.common.extractors import CostmapExtractor
from seqgail_algo.common.observations import (
    as_observed,
    is_dict_space,
    pack,
    packed_layout,
    vector_part,
)
from seqgail_algo.common.recurrent import (
    ImageEncoder,
    ImageSlots,
    encode_image_slots,
    image_slice,
)
from seqgail_algo.common.saving import (
    SafeLoadingAlgorithm,
    attach_spec,
    register_safe_class,
    spec_names,
)
from seqgail_algo.gail.config import REWARD_NAMES, GAILConfig

SelfGAIL = TypeVar("SelfGAIL", bound="GAIL")

#: Generator algorithms by name.
GENERATORS: dict[str, type[OnPolicyAlgorithm]] = {"maskable-ppo": MaskablePPO, "ppo": PPO}

#: Rewards as functions of the discriminator logit f = log D - log(1 - D).
REWARDS: dict[str, Callable[[th.Tensor], th.Tensor]] = {
    "airl": lambda logit: logit,
    "gail": F.softplus,
    "log_d": lambda logit: -F.softplus(-logit),
}
assert tuple(REWARDS) == REWARD_NAMES  # the config's choices
register_safe_class(GAILConfig)  # saved models hold it as plain data


class DiscriminatorStats(NamedTuple):
    """One round of discriminator updates (means over its minibatches)."""

    loss: float  # BCE + gradient penalty
    bce: float  # binary cross-entropy, nats
    gradient_penalty: float  # mean squared input-gradient norm of the logit
    expert_accuracy: float  # fraction of expert pairs with D > 0.5
    generated_accuracy: float  # fraction of generated pairs with D < 0.5
    reward_mean: float  # mean reward of the generated pairs before the updates


class Discriminator(nn.Module):
    """D(s, a) logit: an MLP on standardised observations and one-hot actions (dict
    observations: packed, the costmap read by a small CNN).

    :param observation_dim: D, the flat (packed) observation size.
    :param n_actions: n, the number of discrete actions.
    :param hidden: hidden layer widths.
    :param image: the image slots of packed dict observations (None: flat).
    :param image_features: the CNN's outputs.
    """

    obs_mean: th.Tensor  # (D,) buffer
    obs_scale: th.Tensor  # (D,) buffer

    def __init__(
        self,
        observation_dim: int,
        n_actions: int,
        hidden: Sequence[int],
        image: ImageSlots | None = None,
        image_features: int = 32,
    ) -> None:
        super().__init__()
        self.n_actions = n_actions
        self.register_buffer("obs_mean", th.zeros(observation_dim))
        self.register_buffer("obs_scale", th.ones(observation_dim))
        self.image = image
        width = observation_dim + n_actions
        if image is not None:
            _, c, h, w = image
            self.encoder = ImageEncoder(c, image_features)
            width += image_features - c * h * w
        layers: list[nn.Module] = []
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def set_normalization(self, observations: th.Tensor, min_scale: float = 0.1) -> None:
        """Standardise inputs by these (expert) observations' mean and std (floored).

        :param observations: (N, D) observations.
        :param min_scale: smallest divisor, so that near-constant slots do not blow up.
        """
        mean, scale = observations.mean(0), observations.std(0).clamp_min(min_scale)
        if self.image is not None:  # image slots stay unscaled
            cut = image_slice(self.image)
            mean[cut], scale[cut] = 0.0, 1.0
        self.obs_mean.copy_(mean)
        self.obs_scale.copy_(scale)

    def inputs(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """(N, D + n) network inputs from (N, D) observations and (N,) integer actions."""
        obs = (observations - self.obs_mean) / self.obs_scale
        return th.cat([obs, F.one_hot(actions.long(), self.n_actions).float()], dim=-1)

    def logits_of_inputs(self, x: th.Tensor) -> th.Tensor:
        """(N,) logits of (N, D + n) inputs."""
        if self.image is not None:
            x = encode_image_slots(x, self.image, self.encoder)
        return self.net(x).squeeze(-1)

    def forward(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """(N,) logits f(s, a) = log D - log(1 - D)."""
        return self.logits_of_inputs(self.inputs(observations, actions))


class DiscriminatorRewardVecEnv(VecEnvWrapper):
    """Replaces each step's reward by ``reward_fn(observations, actions)`` of the transition.

    Observations, dones and infos pass through unchanged (so ``terminal_observation`` and
    ``TimeLimit.truncated`` still drive SB3's bootstrapping); the env's own reward is kept in
    ``info["env_reward"]``.

    :param venv: the vectorised env.
    :param reward_fn: maps (N, D) observations and (N,) actions to (N,) rewards.
    """

    def __init__(
        self, venv: VecEnv, reward_fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    ) -> None:
        super().__init__(venv)
        self.reward_fn = reward_fn
        self._obs: Any = None  # flat arrays, or a dict of them
        self._actions: np.ndarray | None = None

    def reset(self) -> Any:
        obs = self.venv.reset()
        self._obs = obs
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._obs is None or self._actions is None:
            raise RuntimeError("reset() the env before stepping it")
        obs, env_rewards, dones, infos = self.venv.step_wait()
        rewards = np.asarray(self.reward_fn(self._obs, self._actions), dtype=np.float32)
        for info, r in zip(infos, env_rewards, strict=True):
            info["env_reward"] = float(r)
        self._obs = obs  # after an auto-reset: the next episode's first observation
        return obs, rewards.reshape(self.num_envs), dones, infos


class DiscriminatorCallback(BaseCallback):
    """Trains the GAIL discriminator on each finished rollout and logs it (``disc/``)."""

    model: OnPolicyAlgorithm  # the GAIL generator, whose learn() runs this callback

    def __init__(self, gail: GAIL) -> None:
        super().__init__()
        self.gail = gail

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        raw = buffer.observations  # a dict of arrays for dict observations
        n = buffer.buffer_size * buffer.n_envs
        if isinstance(raw, dict):
            obs = pack({k: v.reshape(n, *v.shape[2:]) for k, v in raw.items()})
        else:
            obs = raw.reshape(n, -1)  # a Box of any shape, flattened
        actions = buffer.actions.reshape(-1)
        stats = self.gail.train_discriminator(obs, actions)
        for name, value in stats._asdict().items():
            self.logger.record(f"disc/{name}", value)
        self.logger.record("disc/n_updates", self.gail.disc_n_updates)


class GAIL(Configured, SafeLoadingAlgorithm):
    """Generative adversarial imitation learning with an SB3 on-policy generator.

    :param policy: the generator's policy class or alias ("MlpPolicy").
    :param env: the env (Gymnasium env, id or VecEnv); on CrowdNav, ``predict`` reads the
        action mask from the observation's last ``n`` slots.
    :param demonstrations: a Minari id, a dataset path, a ``MinariDataset`` or a sequence of
        episodes (see :mod:`seqgail_algo.common.demonstrations`); optional only when loading a
        saved model.
    :param generator: "maskable-ppo" (sb3-contrib ``MaskablePPO``, uses ``action_masks()``)
        or "ppo" (SB3 ``PPO``, may step masked actions).
    :param config: every GAIL setting (:class:`~seqgail_algo.gail.config.GAILConfig`: the
        discriminator's batch, updates, step size, widths and gradient penalty, the reward, the
        BC warm start's epochs); None: the defaults.
    :param bc_kwargs: other :class:`~seqgail_algo.bc.BC` arguments for the warm start.
    :param generator_kwargs: passed to the generator (n_steps, batch_size, n_epochs,
        learning_rate, ent_coef, gamma, ...).
    :param policy_kwargs: passed to the generator's policy (and the warm start's).
    :param tensorboard_log: tensorboard log folder (None: none).
    :param verbose: 0 silent, 1 SB3's logs (with ``disc/`` keys) to stdout.
    :param device: torch device ("auto", "cpu", "cuda").
    :param seed: seeds torch, numpy, the env and the discriminator's sampling.
    :param _init_setup_model: build the models now (False when loading).
    :param settings: settings replacing ``config``'s, by name (``reward="gail"``).

    ``save`` / ``load`` as in SB3; ``load`` runs no code from the file (it rebuilds the pickled
    entries of the zip from plain data, see :mod:`seqgail_algo.common.saving`), and
    ``load(path, trusted=True)`` opts in to unpickling, for older or foreign zips you trust.
    """

    config_class = GAILConfig
    config: GAILConfig
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MaskableActorCriticPolicy,
    }
    #: The policies of a saved GAIL: its MaskablePPO or its PPO generator's.
    loadable_policies: ClassVar[tuple[type[BasePolicy], ...]] = (
        MaskableActorCriticPolicy,
        ActorCriticPolicy,
    )
    policy: MaskableActorCriticPolicy | ActorCriticPolicy
    action_space: spaces.Discrete  # supported_action_spaces (or the saved model's)

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str | None,
        demonstrations: Any = None,
        generator: str = "maskable-ppo",
        config: GAILConfig | None = None,
        bc_kwargs: dict[str, Any] | None = None,
        generator_kwargs: dict[str, Any] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        device: th.device | str = "auto",
        seed: int | None = None,
        _init_setup_model: bool = True,
        **settings: Any,
    ) -> None:
        if config is not None and not isinstance(config, GAILConfig):
            raise ValueError(f"config must be a GAILConfig, got {type(config).__name__}")
        config = (config or GAILConfig()).replace(**settings)
        if generator not in GENERATORS:
            raise ValueError(f"generator must be one of {sorted(GENERATORS)}, got {generator!r}")
        alias = policy if isinstance(policy, str) else None
        if isinstance(policy, str):
            aliases = GENERATORS[generator].policy_aliases
            if policy not in aliases:
                raise ValueError(
                    f"policy {policy!r} is not a {generator} policy; valid: {sorted(aliases)}"
                )
            policy = aliases[policy]
        super().__init__(
            policy,
            env,
            learning_rate=config.discriminator.disc_learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Discrete,),
        )
        if (
            alias is not None
            and alias != "MultiInputPolicy"
            and is_dict_space(self.observation_space)
        ):
            raise ValueError(
                f"dict observations take 'MultiInputPolicy' (a CNN reads the costmap), not "
                f"{alias!r}"
            )
        self.demonstrations = demonstrations
        self.generator_name = generator
        self.config = config
        self.bc_kwargs = dict(bc_kwargs or {})
        self.generator_kwargs = dict(generator_kwargs or {})
        self.obs_mask: slice | None = None
        self.disc_n_updates = 0
        self.warm_started = False
        self._expert_obs: th.Tensor | None = None
        self._expert_actions: th.Tensor | None = None
        if _init_setup_model:
            if self.env is None:
                raise ValueError("GAIL needs an env to train its generator on")
            self._setup_model()

    # ------------------------------------------------------------------ set-up
    def _check_hyperparameters(self) -> None:
        reserved = {"policy", "env", "policy_kwargs", "seed", "device", "verbose"}
        clash = sorted(
            (reserved | {"tensorboard_log", "_init_setup_model"}) & set(self.generator_kwargs)
        )
        if clash:
            raise ValueError(f"generator_kwargs must not set {clash}: pass them to GAIL itself")
        bad_bc = sorted({"policy", "env", "demonstrations", "n_epochs"} & set(self.bc_kwargs))
        if bad_bc:
            raise ValueError(f"bc_kwargs must not set {bad_bc} (GAIL sets them)")

    def _setup_model(self) -> None:
        self._adopt_config()
        self._check_hyperparameters()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        generator_cls = GENERATORS[self.generator_name]
        reward_env = None
        if self.env is not None:
            if self.generator_name == "maskable-ppo" and not is_masking_supported(self.env):
                raise ValueError(
                    "generator='maskable-ppo' needs an env with action_masks() (CrowdNav "
                    "has it); this env has none: use generator='ppo'"
                )
            reward_env = DiscriminatorRewardVecEnv(self.env, self.reward_of)
            self.obs_mask = mask_slice(self.env)
        try:
            self.generator = generator_cls(
                # OnPolicyAlgorithm's annotations want an ActorCriticPolicy class (MaskablePPO
                # takes a MaskableActorCriticPolicy one) and an env (None works: SB3's load).
                self.policy_class,  # type: ignore[arg-type]
                reward_env,  # type: ignore[arg-type]
                policy_kwargs=self._generator_policy_kwargs(),
                tensorboard_log=self.tensorboard_log,
                verbose=self.verbose,
                device=self.device,
                seed=self.seed,
                _init_setup_model=reward_env is not None,
                **self.generator_kwargs,
            )
        except TypeError as e:
            raise ValueError(f"bad generator_kwargs for {generator_cls.__name__}: {e}") from e
        if reward_env is None:  # loading for prediction only: the saved spaces
            self.generator.observation_space = self.observation_space
            self.generator.action_space = self.action_space
            self.generator.n_envs = self.n_envs
            self.generator._setup_model()
        self.policy = self.generator.policy
        obs_dim, image = packed_layout(self.observation_space)
        self.discriminator = Discriminator(
            obs_dim, int(self.action_space.n), self.disc_hidden, image=image
        )
        self.discriminator.to(self.device)
        self.disc_optimizer = th.optim.Adam(
            self.discriminator.parameters(), lr=self.lr_schedule(1.0)
        )
        self._rng = np.random.default_rng(self.seed)
        if self.demonstrations is not None:
            self.set_demonstrations(self.demonstrations)

    def _generator_policy_kwargs(self) -> dict[str, Any]:
        """``policy_kwargs``, with the costmap CNN as the extractor of dict observations."""
        kwargs = dict(self.policy_kwargs)
        if is_dict_space(self.observation_space):
            kwargs.setdefault("features_extractor_class", CostmapExtractor)
        return kwargs

    def set_demonstrations(self, demonstrations: Any) -> None:
        """(Re)load the expert pairs D trains on (and the warm start fits).

        :param demonstrations: see the class docstring.
        """
        episodes = load_episodes(demonstrations)
        self.demonstrations = episodes  # the warm start renders its own costmaps
        episodes = as_observed(
            episodes, self.observation_space, self.action_space, self.env, "GAIL"
        )
        obs, actions = transitions(episodes)
        self._expert_obs = th.as_tensor(obs, device=self.device)
        self._expert_actions = th.as_tensor(actions, device=self.device)
        if self.disc_n_updates == 0:
            self.discriminator.set_normalization(self._expert_obs)

    # ------------------------------------------------------------------ discriminator
    def discriminator_logits(self, observations: Any, actions: np.ndarray) -> np.ndarray:
        """(N,) logits log D - log(1 - D) of (N, D) observations (or a dict of them) and
        (N,) actions."""
        with th.no_grad():
            obs = th.as_tensor(
                pack(observations, self.observation_space), dtype=th.float32, device=self.device
            )
            act = th.as_tensor(np.asarray(actions).reshape(-1), device=self.device).long()
            return self.discriminator(obs, act).cpu().numpy()

    def reward_of(self, observations: Any, actions: np.ndarray) -> np.ndarray:
        """(N,) discriminator rewards (``reward=`` form) of (N, D) obs and (N,) actions."""
        with th.no_grad():
            logits = th.as_tensor(self.discriminator_logits(observations, actions))
            return REWARDS[self.reward](logits).numpy()

    def train_discriminator(
        self, observations: np.ndarray, actions: np.ndarray
    ) -> DiscriminatorStats:
        """``n_disc_updates_per_round`` BCE updates: expert pairs vs these generated ones.

        :param observations: (N, D) generated observations (e.g. the latest rollout).
        :param actions: (N,) or (N, 1) generated actions.
        :return: the round's mean statistics.
        """
        if self._expert_obs is None or self._expert_actions is None:
            raise ValueError("no demonstrations: pass them to GAIL(...) or set_demonstrations()")
        gen_obs = th.as_tensor(observations, dtype=th.float32, device=self.device)
        gen_act = th.as_tensor(np.asarray(actions).reshape(-1), device=self.device).long()
        reward_mean = float(self.reward_of(observations, actions).mean())
        d, b = self.discriminator, self.demo_batch_size
        sums = np.zeros(5)
        for _ in range(self.n_disc_updates_per_round):
            ei = th.as_tensor(self._rng.integers(len(self._expert_actions), size=b))
            gi = th.as_tensor(self._rng.integers(len(gen_act), size=b))
            x_exp = d.inputs(self._expert_obs[ei], self._expert_actions[ei])
            x_gen = d.inputs(gen_obs[gi], gen_act[gi])
            logits_exp, logits_gen = d.logits_of_inputs(x_exp), d.logits_of_inputs(x_gen)
            bce = 0.5 * (
                F.binary_cross_entropy_with_logits(logits_exp, th.ones_like(logits_exp))
                + F.binary_cross_entropy_with_logits(logits_gen, th.zeros_like(logits_gen))
            )
            gp = th.zeros((), device=self.device)
            if self.gradient_penalty > 0:
                alpha = th.rand(b, 1, device=self.device)
                x_mix = (alpha * x_exp + (1 - alpha) * x_gen).requires_grad_(True)
                (grad,) = th.autograd.grad(
                    d.logits_of_inputs(x_mix).sum(), x_mix, create_graph=True
                )
                gp = grad.square().sum(-1).mean()
            loss = bce + self.gradient_penalty * gp
            self.disc_optimizer.zero_grad()
            loss.backward()
            self.disc_optimizer.step()
            self.disc_n_updates += 1
            sums += [
                loss.item(),
                bce.item(),
                gp.item(),
                (logits_exp > 0).float().mean().item(),
                (logits_gen < 0).float().mean().item(),
            ]
        mean = sums / self.n_disc_updates_per_round
        return DiscriminatorStats(mean[0], mean[1], mean[2], mean[3], mean[4], reward_mean)

    # ------------------------------------------------------------------ training
    def warm_start(self) -> BC:
        """Fit the generator's policy to the demonstrations by BC (``bc_warm_start_epochs``)."""
        if self.demonstrations is None:
            raise ValueError("no demonstrations: pass them to GAIL(...) or set_demonstrations()")
        bc = BC(
            self.policy,
            self.env,
            self.demonstrations,
            n_epochs=self.bc_warm_start_epochs,
            seed=self.seed,
            verbose=self.verbose,
            **self.bc_kwargs,
        )
        if self._custom_logger:
            bc.set_logger(self.logger)
        bc.learn()
        self.warm_started = True
        return bc

    def learn(
        self: SelfGAIL,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "GAIL",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfGAIL:
        """Alternate generator rollouts + PPO updates with discriminator rounds.

        :param total_timesteps: generator env steps.
        :param callback: the generator's callback(s), run after the discriminator's.
        :param log_interval: PPO iterations between logger dumps.
        :param tb_log_name: tensorboard run name.
        :param reset_num_timesteps: restart ``num_timesteps`` at 0.
        :param progress_bar: show SB3's progress bar.
        :return: self.
        """
        if self._expert_obs is None:
            raise ValueError("no demonstrations: pass them to GAIL(...) or set_demonstrations()")
        if self.generator.env is None:
            raise ValueError("GAIL was loaded without an env: GAIL.load(path, env=...)")
        if self.bc_warm_start_epochs > 0 and not self.warm_started:
            self.warm_start()
        self.generator.num_timesteps = self.num_timesteps  # e.g. after load()
        callbacks: list[BaseCallback] = [DiscriminatorCallback(self)]
        if isinstance(callback, list):
            callbacks.append(CallbackList(callback))
        elif isinstance(callback, BaseCallback):
            callbacks.append(callback)
        elif callback is not None:
            callbacks.append(ConvertCallback(callback))
        with unvalidated_distributions():  # the same numbers, 10-20% faster
            self.generator.learn(
                total_timesteps,
                callback=CallbackList(callbacks),
                log_interval=log_interval,
                tb_log_name=tb_log_name,
                reset_num_timesteps=reset_num_timesteps,
                progress_bar=progress_bar,
            )
        self.num_timesteps = self.generator.num_timesteps
        self._logger = self.generator.logger
        return self

    def set_logger(self, logger: Logger) -> None:
        """Use this SB3 logger for the generator and the discriminator."""
        super().set_logger(logger)
        self.generator.set_logger(logger)

    # ------------------------------------------------------------------ inference
    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The generator's action(s), as ``MaskablePPO.predict``.

        :param observation: (D,) or a VecEnv's (N, D) observations.
        :param state: unused (no recurrence).
        :param episode_start: unused.
        :param deterministic: most likely action (True) or a sample.
        :param action_masks: allowed actions; None: read from the observation on CrowdNav
            (ignored by a "ppo" generator, which cannot mask).
        :return: (actions, state).
        """
        if not isinstance(self.generator, MaskablePPO):
            return self.generator.predict(observation, state, episode_start, deterministic)
        if action_masks is None:
            action_masks = masks_in_observations(vector_part(observation), self.obs_mask)
        return self.generator.predict(
            observation, state, episode_start, deterministic, action_masks=action_masks
        )

    #: The :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag: ``predict``'s
    #: action is not the unmasked logits' argmax wherever a mask applies.
    argmax_acts = False

    def scored_step(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """(N, n) the generator's unmasked actor logits (the ranking of the moves, see
        :class:`~seqgail_algo.common.scoring.ActionScorer`) and ``state`` (no recurrence)."""
        return actor_scores(self.generator.policy, observation), state

    # ------------------------------------------------------------------ saving
    def _excluded_save_params(self) -> list[str]:
        excluded = [
            *super()._excluded_save_params(),
            "demonstrations",
            "generator",
            "_expert_obs",
            "_expert_actions",
            "_rng",
        ]
        attach_spec(self, excluded)  # the plain data load() rebuilds pickled entries from
        return excluded

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return [
            "policy",
            "policy.optimizer",
            "discriminator",
            "disc_optimizer",
            *spec_names(self),
        ], []
