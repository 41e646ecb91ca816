"""SeqGAIL's discriminator D: an LSTM over (observation, chosen point) sequences."""

from __future__ import annotations

import torch as th
from torch import nn

from seqgail_algo.common.recurrent import ImageSlots, LSTMState, RecurrentCore


class SequenceDiscriminator(nn.Module):
    """D: an LSTM over (observation, one-hot chosen point) pairs; a logit per sequence
    (sigmoid = probability that the path is a demonstration).

    :param obs_dim: (packed) observation size.
    :param n_actions: number of candidate points.
    :param hidden_size: LSTM units per layer.
    :param n_layers: LSTM layers.
    :param image: the image slots of the observation (dict observations), read by a CNN.
    :param image_features: that CNN's outputs.
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        hidden_size: int,
        n_layers: int,
        image: ImageSlots | None = None,
        image_features: int = 32,
    ) -> None:
        super().__init__()
        self.obs_dim, self.n_actions = obs_dim, n_actions
        self.core = RecurrentCore(
            obs_dim + n_actions, hidden_size, n_layers, image=image, image_features=image_features
        )
        self.head = nn.Linear(hidden_size, 1)

    def inputs(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Concatenate observations (..., D) and one-hot actions (...,)."""
        onehot = nn.functional.one_hot(actions, self.n_actions).to(obs.dtype)
        return th.cat([obs, onehot], -1)

    def forward(self, obs: th.Tensor, actions: th.Tensor, lengths: th.Tensor) -> th.Tensor:
        """Logits (B,) of padded sequences obs (B, L, D), actions (B, L) of ``lengths``."""
        out = self.core.sequence(self.inputs(obs, actions))
        last = out[th.arange(len(out)), lengths.long() - 1]
        return self.head(last)[:, 0]

    def step(self, obs: th.Tensor, actions: th.Tensor, state: LSTMState) -> LSTMState:
        """Advance the state by one (observation, action) pair per row."""
        _, state = self.core.step(self.inputs(obs, actions), state)
        return state

    def logit(self, state: LSTMState) -> th.Tensor:
        """Logits (B,) of sequences whose final state is ``state``."""
        return self.head(state[0][-1])[:, 0]

    def clamp_(self, clip_value: float | None) -> None:
        """Clamp every weight to [-clip_value, clip_value] (no-op for None)."""
        if clip_value is None:
            return
        with th.no_grad():
            for p in self.parameters():
                p.clamp_(-clip_value, clip_value)
