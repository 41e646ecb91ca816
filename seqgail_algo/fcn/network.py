"""The FCN's network: a tiny U-Net from the costmap (plus computed planes) to path logits."""

from __future__ import annotations

import torch as th
from torch import nn
from torch.nn import functional as F

#: Input planes added to the env's five costmap channels.
EXTRA_CHANNELS = ("goal_distance_field", "x", "y")
#: Scale of the goal-distance plane (m): the field is divided by it.
GOAL_FIELD_SCALE = 8.0


def _conv(c_in: int, c_out: int, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=dilation, dilation=dilation), nn.ReLU(inplace=True)
    )


class FCNet(nn.Module):
    """Tiny U-Net: two convolutions at full resolution, a dilated (1, 2, 4) stack at half
    resolution upsampled and added to the full-resolution features, one logit per cell.

    :param size: costmap side, cells.
    :param resolution: cell size, m.
    :param width: channels at full resolution (twice that at half resolution).
    :param in_channels: input planes of :meth:`logits` (default: the env's five costmap
        channels plus :data:`EXTRA_CHANNELS`, what :meth:`forward` builds).
    """

    grid: th.Tensor  # (2, S, S) buffer: cell-centre coordinates, m

    def __init__(
        self, size: int, resolution: float, width: int = 16, in_channels: int | None = None
    ) -> None:
        super().__init__()
        n_in = 5 + len(EXTRA_CHANNELS) if in_channels is None else in_channels
        self.enc = nn.Sequential(_conv(n_in, width), _conv(width, width))
        self.mid = nn.Sequential(
            _conv(width, 2 * width), _conv(2 * width, 2 * width, 2), _conv(2 * width, 2 * width, 4)
        )
        self.up = nn.Conv2d(2 * width, width, 1)
        self.dec = _conv(width, width)
        self.head = nn.Conv2d(width, 1, 1)
        ax = (th.arange(size, dtype=th.float32) - (size - 1) / 2) * resolution
        gx, gy = th.meshgrid(ax, ax, indexing="ij")
        self.register_buffer("grid", th.stack([gx, gy]), persistent=False)  # (2, S, S) m

    def inputs(self, costmaps: th.Tensor, goal_distances: th.Tensor) -> th.Tensor:
        """(B, 8, S, S): the costmaps plus the goal-distance field and coordinate planes."""
        gx, gy = self.grid[0], self.grid[1]
        d = goal_distances.float()[:, None, None]
        field = th.sqrt((gx - d) ** 2 + gy**2) / GOAL_FIELD_SCALE
        half = float(gx.max()) + 1e-6
        coords = th.stack([gx, gy]).expand(len(costmaps), 2, *gx.shape) / half
        return th.cat([costmaps.float(), field[:, None], coords], 1)

    def forward(self, costmaps: th.Tensor, goal_distances: th.Tensor) -> th.Tensor:
        """(B, S, S) logits of the costmaps (:meth:`inputs`)."""
        return self.logits(self.inputs(costmaps, goal_distances))

    def logits(self, planes: th.Tensor) -> th.Tensor:
        """(B, S, S) logits of (B, in_channels, S, S) input planes."""
        x = self.enc(planes.contiguous(memory_format=th.channels_last))
        m = self.mid(F.max_pool2d(x, 2, ceil_mode=True))
        m = F.interpolate(self.up(m), size=x.shape[-2:], mode="nearest")
        return self.head(self.dec(x + m))[:, 0]
