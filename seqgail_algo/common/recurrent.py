"""The recurrent core shared by SeqGAIL's generator and discriminator.

A fixed input normalisation (mean and std of the demonstrations, stored as buffers so that
``save``/``load`` keep them) and a multi-layer LSTM that can be stepped one input at a time
(generation, Monte-Carlo completions, ``predict``) or run over whole padded sequences
(maximum-likelihood and policy-gradient updates, discriminator training). Stepping and the
sequence pass give the same numbers.
"""

from __future__ import annotations

import numpy as np
import torch as th
from torch import nn

LSTMState = tuple[th.Tensor, th.Tensor]  # (h, c), each (n_layers, B, hidden)


class RecurrentCore(nn.Module):
    """Observation normalisation + a multi-layer LSTM, steppable and batch-first.

    With ``n_layers=0`` the core is feed-forward instead (two tanh layers of
    ``hidden_size``) and its "state" is a dummy (1, B, 1) pair: the same interface for a
    memoryless generator.

    :param input_dim: size of one input vector.
    :param hidden_size: LSTM units per layer.
    :param n_layers: LSTM layers (0: feed-forward).
    """

    in_mean: th.Tensor  # (input_dim,) buffer
    in_std: th.Tensor  # (input_dim,) buffer

    def __init__(self, input_dim: int, hidden_size: int, n_layers: int) -> None:
        super().__init__()
        self.hidden_size, self.n_layers = hidden_size, n_layers
        if n_layers:
            self.lstm = nn.LSTM(input_dim, hidden_size, num_layers=n_layers, batch_first=True)
        else:
            self.mlp = nn.Sequential(
                nn.Linear(input_dim, hidden_size),
                nn.Tanh(),
                nn.Linear(hidden_size, hidden_size),
                nn.Tanh(),
            )
        #: (layers, size) of each of h and c per row.
        self.state_size = (n_layers, hidden_size) if n_layers else (1, 1)
        self.register_buffer("in_mean", th.zeros(input_dim))
        self.register_buffer("in_std", th.ones(input_dim))

    def set_normalization(self, mean: np.ndarray, std: np.ndarray) -> None:
        """Fix the input normalisation (std floored at 1e-3)."""
        self.in_mean.copy_(th.as_tensor(mean, dtype=th.float32))
        self.in_std.copy_(th.as_tensor(np.maximum(std, 1e-3), dtype=th.float32))

    def normalize(self, x: th.Tensor) -> th.Tensor:
        """Inputs scaled by the fixed normalisation."""
        return (x - self.in_mean) / self.in_std

    def initial_state(self, batch: int) -> LSTMState:
        layers, size = self.state_size
        z = th.zeros(layers, batch, size, device=self.in_mean.device)
        return z, z.clone()

    def sequence(self, x: th.Tensor, state: LSTMState | None = None) -> th.Tensor:
        """Top-layer outputs (B, L, hidden) of inputs (B, L, input_dim)."""
        if not self.n_layers:
            return self.mlp(self.normalize(x))
        out, _ = self.lstm(self.normalize(x), state)
        return out

    def step(self, x: th.Tensor, state: LSTMState) -> tuple[th.Tensor, LSTMState]:
        """One step for inputs (B, input_dim): (top-layer output (B, hidden), new state)."""
        if not self.n_layers:
            return self.mlp(self.normalize(x)), state
        out, new = self.lstm(self.normalize(x)[:, None], state)
        return out[:, 0], new

    def states_along(self, x: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Every intermediate state of a pass over x (B, L, input_dim): h, c each
        (L, n_layers, B, hidden); entry t is the state after input t."""
        state = self.initial_state(x.shape[0])
        hs, cs = [], []
        for t in range(x.shape[1]):
            _, state = self.step(x[:, t], state)
            hs.append(state[0])
            cs.append(state[1])
        return th.stack(hs), th.stack(cs)
