"""The FCN authors' own networks (robotics-upo/upo_fcn_learning) rebuilt in torch, with the
input encoding they were trained on, and a path through their heat map.

- :func:`load_upo_fcn` reads one of the four shipped Keras files (``"human_set1"``,
  ``"human_set2"``, ``"human_set3"``: trained on human trajectories with that set held out;
  ``"rrt_paths"``: trained on RRT* paths) with :mod:`~seqgail_algo.fcn.keras_import`.
- :func:`encode_scan` / :func:`encode_label`: a 200 x 200 grey scan to the network's input
  and a label to its target. Each network has the encoding it was trained on
  (:data:`TRAINED_ENCODING`): the human-set networks ``"four"`` (free 0, obstacle 0.25,
  person 0.5, goal 0.75, path 1), with which the rebuilt networks give their
  ``test_metrics.txt`` (loss, MAE, MSE) to 7 significant digits; the RRT* network ``"six"``
  (people's back 0.2 and front 0.4 apart, goal 0.6, obstacle 0.8), with which its test MSE
  is 2.6 times lower than with ``"four"``. The authors' published RRT* outputs were made with
  ``"four"``.
- :func:`heatmap_path`: the cheapest 8-connected pixel path through a predicted map from the
  robot to the goal; :func:`fcn_path` runs a network on a scan and returns that path in
  metres. Reading a scan, finding its goal disc and turning pixels into metres are the scene
  parser's (:mod:`crowdnav_env.scenarios.upo`: ``read_image``, ``goal_pixel``,
  ``pixel_centres``), so a path here and a label there share one pixel convention.
- :class:`UpoFCNRRTStar`: FCN-RRT* with the authors' network, the RRT* expert drawing a share
  of its samples from the heat map of the scene's scan.

>>> net = load_upo_fcn("human_set1")
>>> scans = load_scan_set("human_set1", TRAINED_ENCODING["human_set1"])
>>> metrics = evaluate(net, scans.inputs[:5], scans.targets[:5])
>>> heat = predict(net, scans.inputs[:1])[0]
>>> path = heatmap_path(heat, ROBOT_PX, upo.goal_pixel(upo.read_image(scans.files[0])))
>>> path[0].tolist(), path.shape[1]
([100, 100], 2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.geodesic import _heap_pop, _heap_push
from crowdnav_env.geometry_kernels import jit
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.scenarios import upo
from crowdnav_env.scenarios.upo import CENTRE, RESOLUTION, SIZE, UPO_DIR
from seqgail_algo.fcn.keras_import import KerasModel, load_keras_h5
from seqgail_algo.fcn.planner import fcn_resampler

__all__ = [
    "BANDS",
    "ENCODINGS",
    "NETWORKS",
    "RESOLUTION",
    "ROBOT_PX",
    "SCAN_SETS",
    "TRAINED_ENCODING",
    "UPO_DIR",
    "Metrics",
    "ScanSet",
    "UpoFCNRRTStar",
    "authors_metrics",
    "encode_label",
    "encode_scan",
    "evaluate",
    "fcn_path",
    "heatmap_path",
    "load_scan_set",
    "load_upo_fcn",
    "predict",
]

#: The shipped networks (``models/<name>/my_model.h5``).
NETWORKS = ("human_set1", "human_set2", "human_set3", "rrt_paths")
#: The shipped scan sets (``scans/<name>/input``, ``labels``).
SCAN_SETS = ("human_set1", "human_set2", "human_set3", "rrt_test_500")
#: The robot's pixel, (row, column). The shipped data's folder (``UPO_DIR``) and the metres
#: per pixel (``RESOLUTION``) are the scene parser's (:mod:`crowdnav_env.scenarios.upo`).
ROBOT_PX = (CENTRE, CENTRE)

#: Inclusive grey-level bands of the scan classes (the nominal level ± JPEG noise; the
#: thresholds of the authors' script).
BANDS = {
    "free": (0, 15),
    "goal": (43, 81),
    "person_back": (82, 132),
    "person_front": (133, 183),
    "obstacle": (184, 234),
    "path": (235, 255),
}
#: Class values of the authors' two normalised encodings (their script's ``norm=True`` with
#: ``six=False`` / ``True``). The published networks were trained on ``"four"``.
ENCODINGS = {
    "four": {"free": 0.0, "obstacle": 0.25, "person_back": 0.5, "person_front": 0.5,
             "goal": 0.75, "path": 1.0},
    "six": {"free": 0.0, "person_back": 0.2, "person_front": 0.4, "goal": 0.6,
            "obstacle": 0.8, "path": 1.0},
}  # fmt: skip
#: The encoding each network was trained on: ``"four"`` reproduces the human-set networks'
#: test metrics; the RRT* network's test error is lowest with ``"six"`` (MSE 0.0056 on
#: rrt_test_500, against 0.0147 with ``"four"`` and 0.0135 for an all-zero map).
TRAINED_ENCODING = {
    "human_set1": "four",
    "human_set2": "four",
    "human_set3": "four",
    "rrt_paths": "six",
}


def load_upo_fcn(name_or_path: str | Path) -> KerasModel:
    """One of the authors' networks as a torch module (eval mode, float32, NCHW input).

    :param name_or_path: a name of :data:`NETWORKS`, or the path of a Keras HDF5 file.
    """
    if str(name_or_path) in NETWORKS:
        return load_keras_h5(UPO_DIR / "models" / str(name_or_path) / "my_model.h5")
    path = Path(name_or_path)
    if not path.is_file():
        raise FileNotFoundError(f"{name_or_path!r} is neither one of {NETWORKS} nor a file")
    return load_keras_h5(path)


def encode_scan(image: np.ndarray, encoding: str) -> th.Tensor:
    """A grey scan (H, W) to the network's (1, H, W) float32 input.

    Each pixel takes its :data:`BANDS` class's value in ``ENCODINGS[encoding]``;
    ``"raw"`` is grey / 255. Grey levels between the bands (16-42, none in the shipped
    scans) count as free space (the authors' script would leave them unchanged).
    """
    grey = np.asarray(image)
    if grey.ndim != 2:
        raise ValueError(f"expected a (H, W) grey image, got shape {grey.shape}")
    if encoding == "raw":
        return th.from_numpy(grey.astype(np.float32) / 255.0)[None]
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown encoding {encoding!r}: one of {[*ENCODINGS, 'raw']}")
    lut = np.zeros(256, np.float32)
    for cls, (lo, hi) in BANDS.items():
        lut[lo : hi + 1] = ENCODINGS[encoding][cls]
    return th.from_numpy(lut[grey.astype(np.uint8)])[None]


def encode_label(image: np.ndarray) -> th.Tensor:
    """A grey label (H, W) to the (1, H, W) float32 target: 1 on the path band, else 0
    (what both of the authors' normalised encodings make of a label's 0 / 255 pixels)."""
    lo, hi = BANDS["path"]
    grey = np.asarray(image)
    return th.from_numpy(((grey >= lo) & (grey <= hi)).astype(np.float32))[None]


@dataclass
class ScanSet:
    """A scan set, encoded: ``inputs`` and ``targets`` (N, 1, H, W), ``files`` the inputs'
    paths (sorted by name; a label has its input's name)."""

    inputs: th.Tensor
    targets: th.Tensor
    files: list[Path]


def load_scan_set(name: str, encoding: str) -> ScanSet:
    """One of :data:`SCAN_SETS` (or a folder holding ``input/`` and ``labels/``), encoded."""
    root = UPO_DIR / "scans" / name if name in SCAN_SETS else Path(name)
    files = sorted((root / "input").glob("*.jpg"))
    if not files:
        raise FileNotFoundError(f"no input/*.jpg under {root}")
    inputs = th.stack([encode_scan(upo.read_image(f), encoding) for f in files])
    targets = th.stack([encode_label(upo.read_image(root / "labels" / f.name)) for f in files])
    return ScanSet(inputs, targets, files)


@dataclass(frozen=True)
class Metrics:
    """The authors' test metrics, in their ``test_metrics.txt`` order: the loss (MSE),
    the mean absolute error and the mean squared error, per pixel."""

    loss: float
    mae: float
    mse: float


def authors_metrics(name: str) -> Metrics:
    """A human-set network's ``test_metrics.txt`` (loss, MAE, MSE on its held-out set)."""
    values = np.loadtxt(UPO_DIR / "models" / name / "test_metrics.txt")
    return Metrics(*(float(v) for v in values))


def predict(net: th.nn.Module, inputs: th.Tensor, batch_size: int = 10) -> th.Tensor:
    """The network's (N, H, W) heat maps of (N, 1, H, W) inputs, in batches, no gradients."""
    with th.no_grad():
        out = [net(inputs[i : i + batch_size]) for i in range(0, len(inputs), batch_size)]
    return th.cat(out)[:, 0]


def evaluate(
    net: th.nn.Module, inputs: th.Tensor, targets: th.Tensor, batch_size: int = 10
) -> Metrics:
    """Per-pixel MSE loss, MAE and MSE over a set (Keras's ``evaluate`` of the authors'
    ``loss="mse", metrics=["mae", "mse"]``; its per-batch means weighted by batch size equal
    the mean over all pixels)."""
    diff = (predict(net, inputs, batch_size) - targets[:, 0]).double()
    mse = float((diff**2).mean())
    return Metrics(loss=mse, mae=float(diff.abs().mean()), mse=mse)


def _as_map(heat: np.ndarray | th.Tensor) -> np.ndarray:
    """A heat map (a tensor or an array, with any size-1 axes) as a numpy array without them."""
    h = heat.detach().cpu().numpy() if isinstance(heat, th.Tensor) else np.asarray(heat)
    return np.squeeze(h)


@jit
def _cheapest_path(cost, start, goal):  # pragma: no cover - compiled
    """Dijkstra over 8-connected pixels, a move costing its length times the entered pixel's
    cost; the (row, col) pixels from start to goal."""
    ny, nx = cost.shape
    dist = np.full(ny * nx, np.inf)
    prev = np.full(ny * nx, -1, np.int64)
    cap = 1 + 8 * ny * nx
    keys, items, size = np.empty(cap), np.empty(cap, np.int64), 0
    s, g = start[0] * nx + start[1], goal[0] * nx + goal[1]
    dist[s] = 0.0
    size = _heap_push(keys, items, size, 0.0, s)
    while size > 0:
        d, ij = keys[0], items[0]
        size = _heap_pop(keys, items, size)
        if ij == g:
            break
        if d > dist[ij]:
            continue
        i, j = ij // nx, ij % nx
        for di in range(-1, 2):
            for dj in range(-1, 2):
                a, b = i + di, j + dj
                if (di == 0 and dj == 0) or a < 0 or a >= ny or b < 0 or b >= nx:
                    continue
                nd = d + cost[a, b] * (math.sqrt(2.0) if di != 0 and dj != 0 else 1.0)
                if nd < dist[a * nx + b]:
                    dist[a * nx + b] = nd
                    prev[a * nx + b] = ij
                    size = _heap_push(keys, items, size, nd, a * nx + b)
    n, k = 0, g
    while k >= 0:
        n, k = n + 1, prev[k]
    path = np.empty((n, 2), np.int64)
    k = g
    for m in range(n - 1, -1, -1):
        path[m, 0], path[m, 1] = k // nx, k % nx
        k = prev[k]
    return path


def heatmap_path(
    heat: np.ndarray | th.Tensor,
    start_px: tuple[int, int],
    goal_px: tuple[int, int],
    epsilon: float = 1e-3,
) -> np.ndarray:
    """The cheapest 8-connected path through a heat map, as an (N, 2) (row, column) polyline
    from ``start_px`` to ``goal_px`` (both included; consecutive pixels are neighbours).

    A move costs its length (1 or √2 px) times ``(1 - heat) + epsilon`` at the pixel it
    enters, heat clipped to [0, 1]: the path follows the map's high values and, where the map
    is flat, the shortest way.
    """
    h = _as_map(heat)
    if h.ndim != 2:
        raise ValueError(f"expected a (H, W) heat map, got shape {np.shape(heat)}")
    if epsilon <= 0:
        raise ValueError("epsilon must be > 0")
    for p in (start_px, goal_px):
        if not (0 <= p[0] < h.shape[0] and 0 <= p[1] < h.shape[1]):
            raise ValueError(f"pixel {p} is outside the {h.shape} map")
    cost = (1.0 - np.clip(h.astype(np.float64), 0.0, 1.0)) + epsilon
    start = np.array(start_px, np.int64)
    return _cheapest_path(cost, start, np.array(goal_px, np.int64))


def fcn_path(net: th.nn.Module, scan: np.ndarray, encoding: str) -> np.ndarray:
    """The network's path for one grey scan: :func:`heatmap_path` through its heat map from
    the robot to the scan's goal disc, as (N, 2) (x, y) metres in the robot's frame, each
    pixel at its centre (as the labels' polylines are)."""
    heat = predict(net, encode_scan(scan, encoding)[None])[0]
    px = heatmap_path(heat, ROBOT_PX, upo.goal_pixel(scan))
    return upo.pixel_centres(px[:, 0], px[:, 1])


class UpoFCNRRTStar(RRTStarExpert):
    """FCN-RRT* on a UPO scene with the authors' network: the replanning RRT* expert (its
    plan following, safety rules and cost) whose samples come with probability
    ``fcn_bias`` from the network's heat map of the scene's scan (a pixel drawn in
    proportion to its heat clipped to [0, 1], a uniform point in it), as
    :class:`~seqgail_algo.fcn.planner.FCNRRTStarExpert` draws from our FCN's map. The scene is
    a snapshot, so one map, in the scan's frame (the robot's start at the origin), serves
    every replan of the episode.

    :param heat: the (200, 200) heat map (:func:`predict` of the scan's encoding).
    :param env: the upo env to act in, reset to the scan's scene.
    :param fcn_bias: the share of samples drawn from the map, in [0, 1].
    :param kwargs: :class:`~crowdnav_env.planning.RRTStarExpert` options (weights, seed, ...).
    """

    name = "upo_fcn_rrtstar"

    def __init__(
        self,
        heat: np.ndarray | th.Tensor,
        env: gym.Env | None = None,
        fcn_bias: float = 0.5,
        **kwargs: Any,
    ) -> None:
        h = _as_map(heat)
        if h.shape != (SIZE, SIZE):
            raise ValueError(f"expected a ({SIZE}, {SIZE}) heat map, got shape {np.shape(heat)}")
        if not 0 <= fcn_bias <= 1:
            raise ValueError(f"fcn_bias must be in [0, 1], got {fcn_bias}")
        super().__init__(env, **kwargs)
        # fcn_resampler's map: rows along x and columns along y from the corner (-5, -5) m,
        # i.e. the scan turned so that its column c is row c and its row r is column 199 - r
        self.map = np.clip(h[::-1].T.astype(np.float64), 0.0, 1.0)
        self.fcn_bias = float(fcn_bias)
        self.metadata.update(algorithm=self.name, fcn_bias=self.fcn_bias)

    def _resample(self, u: Any, snapshot: CrowdSnapshot, pos: np.ndarray) -> Any:
        origin, frame = np.zeros(2), (1.0, 0.0)
        return fcn_resampler(self.map, origin, frame, RESOLUTION, self.fcn_bias, snapshot.bounds)
