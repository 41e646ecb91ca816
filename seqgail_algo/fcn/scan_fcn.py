"""Our FCN on the UPO scans: the project's U-Net (:class:`~seqgail_algo.fcn.network.FCNet`)
trained from scratch on a fold's scan / label pairs, to set beside the FCN authors' network
(:mod:`seqgail_algo.fcn.upo`), which trained on 10,500 RRT* pairs or on their archive of
human trajectories.

- **Input** (:func:`scan_planes`): the scan's classes as the scene parser reads them
  (:func:`crowdnav_env.scenarios.upo.classify`) in one plane each (obstacle, person, the
  person's orientation triangle, goal), the distance of each pixel to the goal disc's centre
  and the pixel's two coordinates, both in metres / 5 (the image's half side).
- **Target**: the label's path pixels (:func:`seqgail_algo.fcn.upo.encode_label`).
- **Training** (:func:`train_scan_fcn`): per-pixel BCE with the path pixels weighted by the
  square root of the training labels' negative / positive ratio (as our costmap FCN), Adam,
  each scan mirrored top to bottom with probability 1/2 (the scene mirrored about the
  robot's x axis, its label with it), a share ``val_share`` of the images held out, and the
  epoch with the lowest held-out loss kept.
- **Path**: as the authors' network's, the cheapest pixel path through the predicted map
  (:func:`~seqgail_algo.fcn.upo.heatmap_path`), in metres (:meth:`ScanFCN.path`).

>>> from crowdnav_env.scenarios import upo, upo_labels
>>> images = [("human_set1", f) for f in upo.set_images("human_set1")[:6]]
>>> net = train_scan_fcn(images, seed=0, n_epochs=1)
>>> path = net.path(upo.read_image(upo_labels.image_path(*images[0])))
>>> path.shape[1], bool(np.allclose(path[0], upo.pixel_centres(100, 100)))
(2, True)
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
from torch import nn
from torch.nn import functional as F

from crowdnav_env.scenarios import upo
from seqgail_algo.fcn.config import ScanFCNConfig
from seqgail_algo.fcn.network import FCNet
from seqgail_algo.fcn.upo import ROBOT_PX, encode_label, heatmap_path

__all__ = ["SCAN_CLASSES", "ScanFCN", "ScanFCNConfig", "scan_planes", "train_scan_fcn"]

#: The scan classes that get an input plane each (:mod:`crowdnav_env.scenarios.upo`).
SCAN_CLASSES = (upo.OBSTACLE, upo.PERSON, upo.TRIANGLE, upo.GOAL)
_HALF_SIDE = upo.SIZE * upo.RESOLUTION / 2  # m
_AXIS = (np.arange(upo.SIZE) + 0.5 - upo.CENTRE) * upo.RESOLUTION  # pixel centres, m


def scan_planes(scan: np.ndarray, goal_px: tuple[int, int] | None = None) -> th.Tensor:
    """A grey (200, 200) scan's (7, 200, 200) float32 input planes (module docstring):
    the four class planes of :data:`SCAN_CLASSES`, the goal distance, then the pixels' x
    (along columns) and y (against rows). ``goal_px``: the scan's goal disc
    (:func:`crowdnav_env.scenarios.upo.goal_pixel`, found when None; ``ValueError`` for a
    scan without one)."""
    cls = upo.classify(scan)
    goal = upo.pixel_centres(*(upo.goal_pixel(scan) if goal_px is None else goal_px))
    x, y = np.meshgrid(_AXIS, -_AXIS)  # x along columns, y up the rows
    dist = np.hypot(x - goal[0], y - goal[1])
    planes = [cls == k for k in SCAN_CLASSES] + [dist / _HALF_SIDE, x / _HALF_SIDE, y / _HALF_SIDE]
    return th.from_numpy(np.stack(planes).astype(np.float32))


class ScanFCN(nn.Module):
    """The trained network: :class:`~seqgail_algo.fcn.network.FCNet` on :func:`scan_planes`.

    :param config: what it was trained with (its ``width`` sizes the network).
    :param history: how it was trained, for reports: ``epochs`` (per epoch, the training
        and held-out losses, NaN without held-out scans), ``kept_epoch``, ``n_train``,
        ``n_val``.
    """

    def __init__(self, config: ScanFCNConfig, history: dict[str, Any] | None = None) -> None:
        super().__init__()
        self.config = config
        self.history = dict(history or {})
        n_in = len(SCAN_CLASSES) + 3
        width = config.training.width
        self.body = FCNet(upo.SIZE, upo.RESOLUTION, width, in_channels=n_in)

    def forward(self, planes: th.Tensor) -> th.Tensor:
        """(B, 200, 200) path logits of (B, 7, 200, 200) :func:`scan_planes`."""
        return self.body.logits(planes)

    @th.no_grad()
    def heat(self, scan: np.ndarray, goal_px: tuple[int, int] | None = None) -> th.Tensor:
        """The (200, 200) predicted path probabilities of one grey scan (``goal_px`` as in
        :func:`scan_planes`)."""
        self.eval()
        return th.sigmoid(self(scan_planes(scan, goal_px)[None]))[0]

    def path(self, scan: np.ndarray) -> np.ndarray:
        """The path through the predicted map from the robot to the scan's goal, (N, 2) (x, y)
        metres of pixel centres (as :func:`seqgail_algo.fcn.upo.fcn_path`)."""
        goal = upo.goal_pixel(scan)
        px = heatmap_path(self.heat(scan, goal), ROBOT_PX, goal)
        return upo.pixel_centres(px[:, 0], px[:, 1])

    def save(self, path: str | os.PathLike[str]) -> None:
        """Config, history and weights in one torch file (:meth:`load` reads it)."""
        th.save({"config": self.config.to_dict(), "history": self.history,
                 "state": self.state_dict()}, path)  # fmt: skip

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ScanFCN:
        saved = th.load(path, weights_only=True)
        net = cls(ScanFCNConfig.from_dict(saved["config"]), saved["history"])
        net.load_state_dict(saved["state"])
        return net.eval()


def _pairs(images: Sequence[tuple[str, str]]) -> tuple[th.Tensor, th.Tensor]:
    """The planes (N, 2, 7, H, W) and targets (N, 2, H, W) of each image (index 0) and of
    its top-to-bottom mirror (index 1: the class and goal-distance planes flipped, the
    coordinate planes kept, which equals :func:`scan_planes` of the mirrored scan)."""
    from crowdnav_env.scenarios import upo_labels

    planes, targets = [], []
    for image in images:
        scan = upo.read_image(upo_labels.image_path(*image))
        label = upo.read_image(upo_labels.image_path(*image, kind="labels"))
        p = scan_planes(scan)
        mirrored = p.clone()
        mirrored[: len(SCAN_CLASSES) + 1] = p[: len(SCAN_CLASSES) + 1].flip(1)
        planes.append(th.stack([p, mirrored]))
        lab = encode_label(label)[0]
        targets.append(th.stack([lab, lab.flip(0)]))
    return th.stack(planes), th.stack(targets)


def train_scan_fcn(
    images: Sequence[tuple[str, str]],
    seed: int,
    config: ScanFCNConfig | None = None,
    progress: Callable[[int, float, float], None] | None = None,
    **settings: Any,
) -> ScanFCN:
    """Our FCN trained on the (set, file) ``images`` (module docstring), seeded by ``seed``
    (weights, held-out images, batches, mirrors); ``settings`` (flat names) override
    ``config``'s.

    :param progress: called after each epoch with (epoch, training loss, held-out loss).
    """
    cfg = (config or ScanFCNConfig()).replace(**settings)
    t = cfg.training
    if len(images) < 2:
        raise ValueError(f"need at least 2 training images, got {len(images)}")
    planes, targets = _pairs(images)
    rng = np.random.default_rng(seed)
    n_val = min(round(t.val_share * len(images)), len(images) - 1)
    order = rng.permutation(len(images))
    val, train = order[:n_val], order[n_val:]
    pos = float(targets[train].mean())
    pos_weight = th.tensor(math.sqrt((1 - pos) / max(pos, 1e-6)))
    with th.random.fork_rng(devices=[]):
        th.manual_seed(seed)
        net = ScanFCN(cfg)
    opt = th.optim.Adam(net.parameters(), lr=t.learning_rate)
    best: tuple[float, int, dict[str, th.Tensor]] | None = None
    history: list[tuple[float, float]] = []
    for epoch in range(t.n_epochs):
        net.train()
        total = 0.0
        for batch in np.array_split(rng.permutation(train), math.ceil(len(train) / t.batch_size)):
            flip = th.from_numpy(rng.random(len(batch)) < 0.5).long()
            idx = th.from_numpy(batch)
            x, y = planes[idx, flip], targets[idx, flip]
            loss = F.binary_cross_entropy_with_logits(net(x), y, pos_weight=pos_weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(batch)
        held = (
            _held_out_loss(net, planes[val, 0], targets[val, 0], pos_weight) if n_val else math.nan
        )
        history.append((total / len(train), held))
        if progress is not None:
            progress(epoch, *history[-1])
        if n_val and (best is None or held < best[0]):
            best = (held, epoch, {k: v.clone() for k, v in net.state_dict().items()})
    kept = t.n_epochs - 1
    if best is not None:
        kept = best[1]
        net.load_state_dict(best[2])
    net.history = {"epochs": history, "kept_epoch": kept, "n_train": len(train), "n_val": n_val}
    return net.eval()


@th.no_grad()
def _held_out_loss(
    net: ScanFCN, planes: th.Tensor, targets: th.Tensor, pos_weight: th.Tensor
) -> float:
    net.eval()
    logits = th.cat([net(planes[k : k + 16]) for k in range(0, len(planes), 16)])
    return float(F.binary_cross_entropy_with_logits(logits, targets, pos_weight=pos_weight))
