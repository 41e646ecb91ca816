"""SeqGAIL's generator G: the LSTM policy over candidate path points.

It reads observations through :class:`~seqgail_algo.common.recurrent.RecurrentCore` (a fixed
normalisation and a steppable LSTM); the discriminator is in
:mod:`seqgail_algo.seqgail.discriminator`.

Saved models name ``policy_class`` by module path (in their plain data, see
:mod:`seqgail_algo.common.saving`, and in SB3's pickle): :class:`SeqGAILPolicy` and
:class:`SeqGAILMlpPolicy` must stay in this module (zips of the flat layout, which named it
``seqgail_algo.networks``, are mapped here by :mod:`seqgail_algo.common.legacy` when loaded
with ``trusted=True``). Both classes register themselves for safe loads
(:func:`~seqgail_algo.common.saving.register_safe_class`) and the old path with
:func:`~seqgail_algo.common.legacy.register_moved_module`: shared code names no learner.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from seqgail_algo.common.legacy import register_moved_module
from seqgail_algo.common.masking import apply_mask, apply_mask_numpy
from seqgail_algo.common.observations import pack, packed_layout
from seqgail_algo.common.recurrent import LSTMState, RecurrentCore
from seqgail_algo.common.saving import register_safe_class


def sample_actions(
    logits: th.Tensor, deterministic: bool, generator: th.Generator | None = None
) -> th.Tensor:
    """Argmax, or a categorical sample by the Gumbel-max trick (reproducible with a
    ``generator``)."""
    if deterministic:
        return logits.argmax(-1)
    u = th.rand(logits.shape, generator=generator, device=logits.device).clamp_(1e-10, 1.0)
    return (logits - th.log(-th.log(u))).argmax(-1)


@register_safe_class
class SeqGAILPolicy(BasePolicy):
    """The generator G: an LSTM over observations with a softmax over candidate points.

    :param observation_space: a flat ``Box``, or CrowdNav's dict space (``"vector"`` and a
        ``"costmap"`` image, which a small CNN reads: the ``"MultiInputLstmPolicy"`` alias).
        Inside, a dict observation is packed into one vector
        (:mod:`seqgail_algo.common.observations`).
    :param action_space: ``Discrete(n)``.
    :param lr_schedule: learning-rate schedule of the optimiser.
    :param lstm_hidden_size: LSTM units per layer.
    :param n_lstm_layers: LSTM layers (the thesis uses 2); 0 makes the generator a
        memoryless MLP (two tanh layers of ``lstm_hidden_size``), the ``"MlpPolicy"`` alias.
    :param obs_mask: ``(start, stop)`` of the action mask inside the observation (CrowdNav's
        last n slots), or None when the observation carries no mask.
    :param head: hidden layer widths of an MLP (tanh) between the LSTM and the logits; ()
        is the thesis's linear softmax layer.
    :param obs_skip: also feed the current (normalised) observation to the head, beside the
        LSTM's output (the LSTM then only has to add memory to a per-step policy).
    :param optimizer_class: torch optimiser class.
    :param optimizer_kwargs: its extra keyword arguments.
    :param image_features: outputs of the CNN over the costmap (dict observations only).
    """

    def __init__(
        self,
        observation_space: spaces.Box | spaces.Dict,
        action_space: spaces.Discrete,
        lr_schedule: Schedule,
        lstm_hidden_size: int = 64,
        n_lstm_layers: int = 2,
        obs_mask: tuple[int, int] | None = None,
        head: tuple[int, ...] = (),
        obs_skip: bool = False,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        image_features: int = 32,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
        )
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(f"SeqGAILPolicy needs a Discrete action space, got {action_space}")
        try:
            dim, image = packed_layout(observation_space)
        except ValueError as e:
            raise ValueError(f"SeqGAILPolicy: {e}") from None
        self.lstm_hidden_size, self.n_lstm_layers = lstm_hidden_size, n_lstm_layers
        self.obs_mask = tuple(obs_mask) if obs_mask is not None else None
        self.n_actions = int(action_space.n)
        self.image_features = int(image_features)
        self.core = RecurrentCore(
            dim, lstm_hidden_size, n_lstm_layers, image=image, image_features=image_features
        )
        self.head, self.obs_skip = tuple(int(h) for h in head), bool(obs_skip)
        width = lstm_hidden_size + (self.core.features if obs_skip else 0)
        layers: list[nn.Module] = []
        for h in self.head:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        self.action_net = nn.Sequential(*layers, nn.Linear(width, self.n_actions))
        # torch's Optimizer base class takes no lr, the classes passed here do (as in SB3's
        # own policies).
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            lstm_hidden_size=self.lstm_hidden_size,
            n_lstm_layers=self.n_lstm_layers,
            obs_mask=self.obs_mask,
            head=self.head,
            obs_skip=self.obs_skip,
            image_features=self.image_features,
        )
        return data

    @property
    def device(self) -> th.device:
        """The parameters' device, read off one buffer (SB3's ``device`` walks every module:
        about a tenth of a one-row ``predict``)."""
        return self.core.in_mean.device

    @property
    def lstm_hidden_state_shape(self) -> tuple[int, int, int]:
        layers, size = self.core.state_size
        return (layers, 1, size)

    @property
    def mask_slice(self) -> slice | None:
        """Where the action mask lies in the observation, as a ``slice`` (None when the
        observation carries no mask); ``obs_mask`` is the same as the saved ``(start, stop)``."""
        return slice(*self.obs_mask) if self.obs_mask is not None else None

    def observation_masks(self, obs: th.Tensor) -> th.Tensor | None:
        """Allowed actions read from the (packed) observation (None when it carries no
        mask)."""
        mask = self.mask_slice
        if mask is None:
            return None
        return obs[..., mask] > 0.5

    def sequence_logits(self, obs: th.Tensor, masks: th.Tensor | None = None) -> th.Tensor:
        """Masked logits (B, L, n) of (packed) observation sequences (B, L, D) from a zero
        state."""
        if masks is None:
            masks = self.observation_masks(obs)
        return apply_mask(self._logits(self.core.sequence(obs), obs), masks)

    def _logits(self, lstm_out: th.Tensor, obs: th.Tensor) -> th.Tensor:
        if self.obs_skip:
            lstm_out = th.cat([lstm_out, self.core.encode(obs)], -1)
        return self.action_net(lstm_out)

    def step_logits(
        self, obs: th.Tensor, state: LSTMState, masks: th.Tensor | None = None
    ) -> tuple[th.Tensor, LSTMState]:
        """Masked logits (B, n) of one (packed) observation per row, and the new LSTM
        state."""
        if masks is None:
            masks = self.observation_masks(obs)
        out, state = self.core.step(obs, state)
        return apply_mask(self._logits(out, obs), masks), state

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        """Actions for a batch of first observations (a zero LSTM state)."""
        return self._predict(obs, deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        obs = pack(observation, self.observation_space)
        assert isinstance(obs, th.Tensor)
        logits, _ = self.step_logits(obs, self.core.initial_state(len(obs)))
        return sample_actions(logits, deterministic)

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, np.ndarray] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Actions and the next LSTM state, like sb3-contrib's ``RecurrentPPO``.

        :param observation: one observation (D,) or a VecEnv batch (n_envs, D) (dict
            observations: a dict of them).
        :param state: ``(h, c)``, each (n_layers, n_envs, hidden); None for zeros.
        :param episode_start: (n_envs,) bool, True where the state must be reset.
        :param deterministic: argmax instead of sampling.
        :param action_masks: (n,) or (n_envs, n) allowed actions; by default the mask in the
            observation (CrowdNav) or every action.
        """
        logits, new_state, vectorized = self._step(observation, state, episode_start, action_masks)
        with th.inference_mode():
            actions = sample_actions(th.from_numpy(logits), deterministic).numpy()
        if not vectorized:
            actions = actions.squeeze(axis=0)
        return actions, new_state

    def action_logits(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, np.ndarray] | None = None,
        episode_start: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
    ) -> np.ndarray:
        """(n_envs, n) the masked logits :meth:`predict` chooses from for the same arguments
        (a safety layer's ranking of the moves)."""
        return self._step(observation, state, episode_start, action_masks)[0]

    #: :meth:`predict`'s deterministic action is the argmax of :meth:`scored_step`'s logits
    #: (the :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag).
    argmax_acts = True

    def scored_step(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, np.ndarray] | None = None,
        episode_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """:meth:`action_logits` and :meth:`predict`'s next state from one LSTM step: the
        deterministic action is the logits' argmax (a safety layer's one-pass step, see
        :class:`crowdnav_env.safety.ShieldedPolicy`)."""
        logits, new_state, _ = self._step(observation, state, episode_start, None)
        return logits, new_state

    def _step(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, np.ndarray] | None,
        episode_start: np.ndarray | None,
        action_masks: np.ndarray | None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], bool]:
        """(masked logits (n_envs, n), next (h, c), whether the input was a batch), as numpy
        arrays (one LSTM step; the masks applied in numpy)."""
        if self.training:  # set_training_mode walks every module: most of a step's cost
            self.set_training_mode(False)
        raw, vectorized = self.obs_to_tensor(observation)
        obs_t = pack(raw, self.observation_space)
        assert isinstance(obs_t, th.Tensor)
        n_envs = obs_t.shape[0]
        layers, size = self.core.state_size
        shape = (layers, n_envs, size)
        if state is None:
            zeros = np.zeros(shape, dtype=np.float32)
            state = (zeros, zeros.copy())
        if tuple(np.shape(state[0])) != shape or tuple(np.shape(state[1])) != shape:
            raise ValueError(
                f"state must be (h, c), each of shape {shape}, got {np.shape(state[0])}"
            )
        device = obs_t.device
        h, c = np.asarray(state[0], dtype=np.float32), np.asarray(state[1], dtype=np.float32)
        if episode_start is not None:  # in numpy: a torch op costs ~10 us for one row
            keep = 1.0 - np.asarray(episode_start, dtype=np.float32).reshape(1, n_envs, 1)
            h, c = h * keep, c * keep
        # inference_mode, not no_grad: half the cost of an LSTM cell for one row (its
        # outputs leave as numpy arrays, never into autograd)
        with th.inference_mode():
            h_t = th.as_tensor(h, device=device)
            c_t = th.as_tensor(c, device=device)
            out, (h_t, c_t) = self.core.step(obs_t, (h_t, c_t))
            logits = self._logits(out, obs_t).cpu().numpy()
            packed = obs_t.cpu().numpy()
        masks: np.ndarray | None
        if action_masks is not None:
            masks = np.asarray(action_masks, dtype=bool).reshape(n_envs, self.n_actions)
        else:
            cut = self.mask_slice  # as observation_masks reads it
            masks = None if cut is None else packed[..., cut] > 0.5
        state_out = (h_t.cpu().numpy(), c_t.cpu().numpy())
        return apply_mask_numpy(logits, masks), state_out, vectorized


@register_safe_class
class SeqGAILMlpPolicy(SeqGAILPolicy):
    """A memoryless generator: :class:`SeqGAILPolicy` with ``n_lstm_layers=0`` (an MLP)."""

    def __init__(self, *args: Any, n_lstm_layers: int = 0, **kwargs: Any) -> None:
        kwargs["n_lstm_layers"] = n_lstm_layers
        super().__init__(*args, **kwargs)


# zips of the flat layout pickled these classes as seqgail_algo.networks.*
register_moved_module("seqgail_algo.networks", __name__)
