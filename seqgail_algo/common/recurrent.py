"""The recurrent core shared by SeqGAIL's generator and discriminator.

A fixed input normalisation (mean and std of the demonstrations, stored as buffers so that
``save``/``load`` keep them) and a multi-layer LSTM that can be stepped one input at a time
(generation, Monte-Carlo completions, ``predict``) or run over whole padded sequences
(maximum-likelihood and policy-gradient updates, discriminator training). Stepping and the
sequence pass give the same numbers.

An input may carry an image (CrowdNav's ``observation="dict"`` costmap, packed flat into the
input vector by :mod:`seqgail_algo.common.observations`): a small CNN (:class:`ImageEncoder`)
turns those slots into features beside the other, normalised, slots.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import torch as th
from torch import nn

LSTMState = tuple[th.Tensor, th.Tensor]  # (h, c), each (n_layers, B, hidden)

#: Where an image lies in a flat input: (offset, channels, height, width); it fills the
#: slots ``offset .. offset + channels * height * width``.
ImageSlots = tuple[int, int, int, int]


#: Batches of at most this many rows take :meth:`RecurrentCore.step` through one
#: ``th.lstm_cell`` per layer instead of the fused ``nn.LSTM`` (faster below ~256-512 rows on
#: one CPU thread: 70 against 220 us for one row, 170 against 300 us for 64).
CELL_STEP_ROWS = 256
_LSTM_WEIGHTS = ("weight_ih", "weight_hh", "bias_ih", "bias_hh")


def image_slice(image: ImageSlots) -> slice:
    """The input slots an image fills."""
    offset, c, h, w = image
    return slice(offset, offset + c * h * w)


def encode_image_slots(x: th.Tensor, image: ImageSlots, encoder: nn.Module) -> th.Tensor:
    """Inputs (..., D) with the image slots replaced by ``encoder``'s features of them."""
    _, c, h, w = image
    cut = image_slice(image)
    images = x[..., cut].reshape(*x.shape[:-1], c, h, w)
    return th.cat([x[..., : cut.start], encoder(images), x[..., cut.stop :]], -1)


class ImageEncoder(nn.Module):
    """A small CNN over (C, H, W) images: two stride-2 3x3 convolutions (16 and 32 maps,
    ReLU), a 2 x 2 average pool and a linear layer to ``features`` (ReLU).

    :param channels: image channels.
    :param features: output size.
    """

    def __init__(self, channels: int, features: int = 32) -> None:
        super().__init__()
        self.features = features
        self.net = nn.Sequential(
            nn.Conv2d(channels, 16, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.AdaptiveAvgPool2d(2),
            nn.Flatten(),
            nn.Linear(32 * 4, features),
            nn.ReLU(),
        )

    def forward(self, images: th.Tensor) -> th.Tensor:
        """Features (..., features) of images (..., C, H, W)."""
        lead = images.shape[:-3]
        out = self.net(images.reshape(-1, *images.shape[-3:]))
        return out.reshape(*lead, self.features)


class RecurrentCore(nn.Module):
    """Observation normalisation + a multi-layer LSTM, steppable and batch-first.

    With ``n_layers=0`` the core is feed-forward instead (two tanh layers of
    ``hidden_size``) and its "state" is a dummy (1, B, 1) pair: the same interface for a
    memoryless generator.

    :param input_dim: size of one input vector.
    :param hidden_size: LSTM units per layer.
    :param n_layers: LSTM layers (0: feed-forward).
    :param image: where an image lies in the input (:data:`ImageSlots`), encoded by an
        :class:`ImageEncoder` of ``image_features`` outputs; None: no image.
    :param image_features: the encoder's output size.
    """

    in_mean: th.Tensor  # (input_dim,) buffer
    in_std: th.Tensor  # (input_dim,) buffer

    def __init__(
        self,
        input_dim: int,
        hidden_size: int,
        n_layers: int,
        image: ImageSlots | None = None,
        image_features: int = 32,
    ) -> None:
        super().__init__()
        self.hidden_size, self.n_layers = hidden_size, n_layers
        self.input_dim = input_dim
        self.image: ImageSlots | None = None
        if image is not None:
            offset, c, h, w = (int(v) for v in image)
            self.image = (offset, c, h, w)
        width = input_dim
        if self.image is not None:
            if offset < 0 or c < 1 or h < 1 or w < 1 or offset + c * h * w > input_dim:
                raise ValueError(f"image slots {image} do not fit an input of {input_dim}")
            self.encoder = ImageEncoder(c, image_features)
            width = input_dim - c * h * w + image_features
        #: Size of :meth:`encode`'s output (what the LSTM reads).
        self.features = width
        if n_layers:
            self.lstm = nn.LSTM(width, hidden_size, num_layers=n_layers, batch_first=True)
            names = [f"{w}_l{k}" for k in range(n_layers) for w in _LSTM_WEIGHTS]
            if self.lstm._flat_weights_names != names:  # what step() reads
                raise RuntimeError(f"unexpected nn.LSTM weights {self.lstm._flat_weights_names}")
        else:
            self.mlp = nn.Sequential(
                nn.Linear(width, hidden_size),
                nn.Tanh(),
                nn.Linear(hidden_size, hidden_size),
                nn.Tanh(),
            )
        #: (layers, size) of each of h and c per row.
        self.state_size = (n_layers, hidden_size) if n_layers else (1, 1)
        self.register_buffer("in_mean", th.zeros(input_dim))
        self.register_buffer("in_std", th.ones(input_dim))

    def set_normalization(self, mean: np.ndarray, std: np.ndarray) -> None:
        """Fix the input normalisation (std floored at 1e-3); image slots stay unscaled (a
        pixel the demonstrations never set must not blow up when it is set)."""
        mean = np.array(mean, dtype=np.float64)
        std = np.maximum(np.array(std, dtype=np.float64), 1e-3)
        if self.image is not None:
            cut = image_slice(self.image)
            mean[cut], std[cut] = 0.0, 1.0
        self.in_mean.copy_(th.as_tensor(mean, dtype=th.float32))
        self.in_std.copy_(th.as_tensor(std, dtype=th.float32))

    def normalize(self, x: th.Tensor) -> th.Tensor:
        """Inputs scaled by the fixed normalisation."""
        return (x - self.in_mean) / self.in_std

    def encode(self, x: th.Tensor) -> th.Tensor:
        """What the LSTM reads (..., :attr:`features`): the normalised inputs, with the image
        slots (if any) replaced by the CNN's features."""
        x = self.normalize(x)
        return x if self.image is None else encode_image_slots(x, self.image, self.encoder)

    def initial_state(self, batch: int) -> LSTMState:
        layers, size = self.state_size
        z = th.zeros(layers, batch, size, device=self.in_mean.device)
        return z, z.clone()

    def sequence(self, x: th.Tensor, state: LSTMState | None = None) -> th.Tensor:
        """Top-layer outputs (B, L, hidden) of inputs (B, L, input_dim)."""
        if not self.n_layers:
            return self.mlp(self.encode(x))
        out, _ = self.lstm(self.encode(x), state)
        return out

    def step(self, x: th.Tensor, state: LSTMState) -> tuple[th.Tensor, LSTMState]:
        """One step for inputs (B, input_dim): (top-layer output (B, hidden), new state).

        Up to :data:`CELL_STEP_ROWS` rows step through ``th.lstm_cell`` layer by layer (the
        same weights and equations as ``nn.LSTM``, equal to float rounding, ~1e-7): for one
        row it costs a third of the fused ``nn.LSTM`` call, which is faster for large
        batches (the Monte-Carlo completions)."""
        if not self.n_layers:
            return self.mlp(self.encode(x)), state
        inp = self.encode(x)
        if len(inp) > CELL_STEP_ROWS:
            out, new = self.lstm(inp[:, None], state)
            return out[:, 0], new
        h, c = state
        hs, cs = [], []
        # nn.LSTM's own list of its parameters, layer by layer in _LSTM_WEIGHTS' order
        # (checked at construction); a getattr per weight cost a tenth of a one-row step.
        flat = cast(list[th.Tensor], self.lstm._flat_weights)
        for k in range(self.n_layers):
            hk, ck = th.lstm_cell(inp, (h[k], c[k]), *flat[4 * k : 4 * k + 4])
            hs.append(hk)
            cs.append(ck)
            inp = hk
        return inp, (th.stack(hs), th.stack(cs))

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
