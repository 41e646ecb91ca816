"""FCN path-prediction baseline (Perez-Higueras et al., ICRA 2018), followed greedily.

A small fully convolutional network reads the robot's local goal-aligned costmap (the env's
``observation="dict"`` image: obstacles, people, people vx / vy, goal) plus three planes
computed from the vector part (per-cell distance to the goal, and the cell's x and y
coordinates) and predicts, per cell, the probability that the demonstrated path passes
through it.

- **Labels**: the demonstration's *executed* future path (positions ``t..T``) rasterised as
  a polyline in the robot's frame at step ``t``. Unlike the expert's plan at ``t`` it is what
  the expert actually did (plans are replanned every few steps and their tails are never
  driven), it needs only :class:`~seqgail_algo.common.demonstrations.Demonstration` and it ends
  at the goal.
- **Loss**: per-pixel binary cross-entropy with a positive-class weight (path cells are
  ~1.4 % of the image); by default the square root of the training set's negative/positive
  ratio (~8 on the room dataset), a middle ground between plain BCE and the full ratio
  (~69), not tuned by a sweep: the policy only needs the ranking of directions, not
  calibrated probabilities. Mirror images (y -> -y) double the data.
- **Policy**: greedy following (:meth:`FCN.predict`). Each allowed move is scored by the
  predicted probability averaged along a ray of ``lookahead`` metres in its heading
  (the lattice end points, 0.125-0.25 m from the centre, fall in the cells next to the
  robot, too close to tell directions apart); ties (the two step lengths of one heading) go
  to the larger progress towards the goal; "stay" is taken only when no move is left.
  The FCN sees one instant, so pure greedy following walks into people;
  ``safety_margin`` adds a one-step clearance check against the costmap's people moved
  along their velocities (measured on 100 room test seeds: success 40 % -> 82 %, see
  ``benchmarks/fcn_quality.py``).
- **FCN-RRT*** (the paper's planner): :class:`FCNRRTStarExpert`, the repository's RRT*
  expert whose samples are drawn partly from the predicted map (:func:`fcn_biased_plan`);
  :mod:`crowdnav_env.planning.rrtstar` itself is not changed.

Torch runs with its global thread settings; on a loaded machine ``torch.set_num_threads(1)``
makes single-observation :meth:`FCN.predict` far faster (4 ms instead of > 100 ms measured
on the shared 2-core box).

>>> import gymnasium as gym
>>> from seqgail_algo.fcn.fcn import FCN
>>> env = gym.make("CrowdNav-v0", observation="dict")
>>> model = FCN(env, demonstrations="crowdnav/room/rrtstar-v0", max_episodes=4, n_epochs=1)
>>> model = model.learn()
>>> obs, _ = env.reset(seed=2_000_000, options={"scenario_seed": 2_000_000})
>>> action, _ = model.predict(obs)
>>> env.action_space.contains(int(action))
True
"""

from __future__ import annotations

import copy
import inspect
import math
import os
import time
from collections.abc import Sequence
from typing import Any, NamedTuple, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from torch import nn
from torch.nn import functional as F

from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot, FeatureParams
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, plan
from seqgail_algo.common.demonstrations import Demonstration, load_episodes

SelfFCN = TypeVar("SelfFCN", bound="FCN")

#: Input planes added to the env's five costmap channels.
EXTRA_CHANNELS = ("goal_distance_field", "x", "y")
#: Scale of the goal-distance plane (m): the field is divided by it.
GOAL_FIELD_SCALE = 8.0
SAVE_FORMAT = 1


# ------------------------------------------------------------------------ geometry
def to_local_frame(points: np.ndarray, origin: np.ndarray, cos: float, sin: float) -> np.ndarray:
    """World points (N, 2) in the goal-aligned frame at ``origin`` whose +x has direction
    (``cos``, ``sin``) in the world.

    :param points: world coordinates, m.
    :param origin: the frame's origin (the robot), m.
    :param cos: cosine of the robot-to-goal direction.
    :param sin: its sine.
    """
    rel = np.asarray(points, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    return np.stack([cos * rel[:, 0] + sin * rel[:, 1], -sin * rel[:, 0] + cos * rel[:, 1]], -1)


def cell_indices(points: np.ndarray, size: int, resolution: float) -> np.ndarray:
    """(N, 2) int (row, column) of local points in the env's costmap: row along +x, column
    along +y, the robot at the centre (cell ``i`` spans ``[(i - size / 2) * resolution,
    (i - size / 2 + 1) * resolution)``); may fall outside ``[0, size)``.

    :param points: local coordinates (N, 2), m.
    :param size: costmap side, cells.
    :param resolution: cell size, m.
    """
    return np.floor(np.asarray(points) / resolution + size / 2).astype(np.int64)


def rasterize_path(points: np.ndarray, size: int, resolution: float, radius: int = 0) -> np.ndarray:
    """The cells (size, size) bool that the polyline ``points`` (N, 2, local m) crosses.

    Segments are sampled every quarter cell; the parts outside the window are dropped.

    :param points: polyline vertices in the local frame, m (one point marks one cell).
    :param size: costmap side, cells.
    :param resolution: cell size, m.
    :param radius: thicken the line by this many cells (Chebyshev), 0 = one cell wide.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.zeros((size, size), dtype=bool)
    if not len(p):
        return out
    seg = np.diff(p, axis=0)
    n = np.maximum(np.ceil(np.linalg.norm(seg, axis=1) / (resolution / 4)), 1).astype(np.int64)
    owner = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    samples = np.concatenate([p[owner] + frac[:, None] * seg[owner], p[-1:]])
    idx = cell_indices(samples, size, resolution)
    inside = np.all((idx >= 0) & (idx < size), axis=1)
    out[idx[inside, 0], idx[inside, 1]] = True
    if radius > 0:
        t = th.as_tensor(out, dtype=th.float32)[None, None]
        out = F.max_pool2d(t, 2 * radius + 1, stride=1, padding=radius)[0, 0].numpy() > 0
    return out


# --------------------------------------------------------------------------- data
class FCNData(NamedTuple):
    """Training images and labels replayed from demonstrations."""

    costmaps: np.ndarray  # (N, 5, S, S) float16, the env's costmap at each step
    goal_distances: np.ndarray  # (N,) float32, slot 0 of the vector observation, m
    labels: np.ndarray  # (N, S, S) bool, the rasterised future path
    episodes: np.ndarray  # (N,) int64, index of the demonstration of each sample


def replay_demonstrations(
    episodes: Sequence[Demonstration], env: gym.Env, label_radius: int = 0
) -> FCNData:
    """Replay each demonstration (seed and actions) in ``env`` (``observation="dict"``) and
    label every step's costmap with the rasterised executed future path.

    :param episodes: demonstrations with ``seed`` and ``positions``.
    :param env: a CrowdNav env with the demonstrations' options and ``observation="dict"``.
    :param label_radius: thickness of the labels (see :func:`rasterize_path`).
    :raises ValueError: an episode without a seed or positions, or one that does not replay.
    """
    u = env.unwrapped
    s, res = u.config.costmap_size, u.config.costmap_resolution
    maps, dists, labels, owner = [], [], [], []
    for i, e in enumerate(episodes):
        if e.seed is None or e.positions is None:
            raise ValueError(
                f"demonstration {i} has no scenario seed or robot positions: the FCN replays "
                "CrowdNav datasets (Minari ids or folders recorded by `crowdnav demos`)"
            )
        obs, _ = env.reset(seed=e.seed, options={"scenario_seed": e.seed})
        for t, a in enumerate(e.actions):
            cos, sin, _ = u.world.goal_frame(u.robot_position[None])
            local = to_local_frame(e.positions[t:], e.positions[t], cos[0], sin[0])
            maps.append(obs["costmap"].astype(np.float16))
            dists.append(obs["vector"][0])
            labels.append(rasterize_path(local, s, res, label_radius))
            obs, *_ = env.step(int(a))
        owner.append(np.full(len(e.actions), i))
        if not np.allclose(u.robot_path, e.positions, atol=1e-6):
            raise ValueError(
                f"demonstration {i} (scenario seed {e.seed}) does not replay in this env: make "
                "it with the dataset's options (dataset_info(dataset)['env_kwargs'])"
            )
    return FCNData(
        np.stack(maps),
        np.asarray(dists, dtype=np.float32),
        np.stack(labels),
        np.concatenate(owner).astype(np.int64),
    )


# ------------------------------------------------------------------------ network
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
    """

    def __init__(self, size: int, resolution: float, width: int = 16) -> None:
        super().__init__()
        n_in = 5 + len(EXTRA_CHANNELS)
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
        """(B, S, S) logits."""
        x = self.inputs(costmaps, goal_distances).contiguous(memory_format=th.channels_last)
        x = self.enc(x)
        m = self.mid(F.max_pool2d(x, 2, ceil_mode=True))
        m = F.interpolate(self.up(m), size=x.shape[-2:], mode="nearest")
        return self.head(self.dec(x + m))[:, 0]


# ---------------------------------------------------------------------- algorithm
class Geometry(NamedTuple):
    """What the model needs of the env: the action lattice, the costmap grid, the step."""

    lattice: np.ndarray  # (n, 2) action end points in the goal-aligned frame, m
    costmap_size: int  # cells
    costmap_resolution: float  # m per cell
    dt: float  # s per step
    robot_radius: float  # m

    @classmethod
    def of(cls, config: Any) -> Geometry:
        """The geometry of a :class:`~crowdnav_env.config.CrowdNavConfig`."""
        from crowdnav_env.sim.world import action_lattice

        return cls(
            action_lattice(config),
            int(config.costmap_size),
            float(config.costmap_resolution),
            float(config.dt),
            float(config.robot_radius),
        )

    def matches(self, other: Geometry) -> bool:
        """Same lattice, grid, step and robot radius."""
        return (
            self.lattice.shape == other.lattice.shape
            and np.allclose(self.lattice, other.lattice)
            and self[1:] == other[1:]
        )


def _env_config(env: Any) -> Any:
    """The CrowdNavConfig of a (wrapped, or vectorised) CrowdNav env."""
    from crowdnav_env.env import CrowdNavEnv

    if hasattr(env, "get_attr"):  # SB3 VecEnv or Gymnasium VectorEnv
        return env.get_attr("config")[0]
    if isinstance(getattr(env, "unwrapped", None), CrowdNavEnv):
        return env.unwrapped.config
    raise ValueError(f"env must be a CrowdNav env (or a vector of them), got {env!r}")


def _is_episode_list(demonstrations: Any) -> bool:
    """A sequence of episodes (not an id, a path or a dataset)."""
    return isinstance(demonstrations, Sequence) and not isinstance(demonstrations, str | bytes)


def _check_dict_space(space: gym.Space) -> None:
    if not (isinstance(space, gym.spaces.Dict) and {"vector", "costmap"} <= set(space.spaces)):
        raise ValueError(
            "the FCN reads the costmap: make the env with observation='dict' "
            f"(gym.make('CrowdNav-v0', observation='dict')); its observation space is {space}"
        )


class FCN:
    """The FCN baseline with a Stable-Baselines3-style interface (offline, supervised).

    :param env: the CrowdNav env (``observation="dict"``; a ``VecEnv`` or Gymnasium vector
        env works too) whose lattice and costmap the model uses. May be None when
        ``demonstrations`` is a dataset (its options are used).
    :param demonstrations: a Minari id, dataset folder or ``MinariDataset`` of CrowdNav
        demonstrations, or a sequence of
        :class:`~seqgail_algo.common.demonstrations.Demonstration` (replayed in ``env``'s options).
        Needed by :meth:`learn`.
    :param learning_rate: Adam step size.
    :param batch_size: images per gradient step.
    :param n_epochs: maximum passes over the training images.
    :param val_fraction: fraction of the episodes held out for early stopping (0: none).
    :param patience: epochs without a lower validation loss before stopping.
    :param width: network channels at full resolution (twice that at half resolution).
    :param label_radius: thickness of the path labels in cells (0 = a one-cell line).
    :param pos_weight: BCE weight of path cells; None = sqrt(negative / positive) of the
        training labels.
    :param lookahead: length of the ray along which each action is scored, m.
    :param progress_weight: weight of the goal-distance decrease (m) added to the scores,
        a tie-breaker.
    :param safety_margin: None (default): pure greedy following. A number (m): also skip the
        moves whose end or mid point comes closer than robot radius + margin to a person
        cell of the costmap moved along its velocity (the collision check an FCN-RRT*
        planner has); when every move is skipped, take the one with the most clearance.
    :param flip_augment: also train on the mirror images (y -> -y), the frame's symmetry.
    :param max_episodes: use only the first demonstrations (None: all).
    :param device: torch device ("auto": CUDA when available).
    :param seed: seed of the initial weights, the split and the batch order.
    :param verbose: 1 prints the losses of each epoch.
    """

    def __init__(
        self,
        env: Any = None,
        demonstrations: Any = None,
        learning_rate: float = 1e-3,
        batch_size: int = 64,
        n_epochs: int = 10,
        val_fraction: float = 0.1,
        patience: int = 3,
        width: int = 16,
        label_radius: int = 0,
        pos_weight: float | None = None,
        lookahead: float = 1.5,
        progress_weight: float = 1e-3,
        safety_margin: float | None = None,
        flip_augment: bool = True,
        max_episodes: int | None = None,
        device: th.device | str = "auto",
        seed: int | None = None,
        verbose: int = 0,
    ) -> None:
        self._configure(
            learning_rate=learning_rate,
            batch_size=batch_size,
            n_epochs=n_epochs,
            val_fraction=val_fraction,
            patience=patience,
            width=width,
            label_radius=label_radius,
            pos_weight=pos_weight,
            lookahead=lookahead,
            progress_weight=progress_weight,
            safety_margin=safety_margin,
            flip_augment=flip_augment,
            max_episodes=max_episodes,
            device=device,
            seed=seed,
            verbose=verbose,
        )
        self.env = env
        self.demonstrations = demonstrations
        if env is not None:
            _check_dict_space(getattr(env, "single_observation_space", env.observation_space))
            config = _env_config(env)
        elif demonstrations is not None and not _is_episode_list(demonstrations):
            from crowdnav_env.config import CrowdNavConfig

            config = CrowdNavConfig.from_kwargs(self._dataset_env_kwargs())
        else:
            raise ValueError(
                "FCN needs env (a CrowdNav env with observation='dict') or a demonstration "
                "dataset to take the lattice and costmap from"
            )
        self._set_geometry(Geometry.of(config))
        self._setup_model()

    # ---------------------------------------------------------------------- set-up
    def _configure(
        self,
        learning_rate: float,
        batch_size: int,
        n_epochs: int,
        val_fraction: float,
        patience: int,
        width: int,
        label_radius: int,
        pos_weight: float | None,
        lookahead: float,
        progress_weight: float,
        safety_margin: float | None,
        flip_augment: bool,
        max_episodes: int | None,
        device: th.device | str,
        seed: int | None,
        verbose: int,
    ) -> None:
        """Validate and store the hyperparameters (see the class docstring)."""
        checks = [
            (learning_rate > 0, f"learning_rate must be > 0, got {learning_rate}"),
            (batch_size >= 1, f"batch_size must be >= 1, got {batch_size}"),
            (n_epochs >= 1, f"n_epochs must be >= 1, got {n_epochs}"),
            (0 <= val_fraction < 1, f"val_fraction must be in [0, 1), got {val_fraction}"),
            (patience >= 1, f"patience must be >= 1, got {patience}"),
            (width >= 1, f"width must be >= 1, got {width}"),
            (label_radius >= 0, f"label_radius must be >= 0 cells, got {label_radius}"),
            (pos_weight is None or pos_weight > 0, f"pos_weight must be > 0, got {pos_weight}"),
            (lookahead > 0, f"lookahead must be > 0 m, got {lookahead}"),
            (progress_weight >= 0, f"progress_weight must be >= 0, got {progress_weight}"),
            (
                safety_margin is None or safety_margin >= 0,
                f"safety_margin must be >= 0 m or None, got {safety_margin}",
            ),
            (
                max_episodes is None or max_episodes >= 1,
                f"max_episodes must be >= 1 or None, got {max_episodes}",
            ),
            (verbose >= 0, f"verbose must be >= 0, got {verbose}"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)
        from stable_baselines3.common.utils import get_device

        self.learning_rate = float(learning_rate)
        self.batch_size = int(batch_size)
        self.n_epochs = int(n_epochs)
        self.val_fraction = float(val_fraction)
        self.patience = int(patience)
        self.width = int(width)
        self.label_radius = int(label_radius)
        self.pos_weight = None if pos_weight is None else float(pos_weight)
        self.lookahead = float(lookahead)
        self.progress_weight = float(progress_weight)
        self.safety_margin = None if safety_margin is None else float(safety_margin)
        self.flip_augment = bool(flip_augment)
        self.max_episodes = max_episodes
        self.device = get_device(device)
        self.seed = seed
        self.verbose = int(verbose)
        self.history: list[dict[str, float]] = []
        self.train_time = 0.0
        self._data: FCNData | None = None

    def _set_geometry(self, geometry: Geometry) -> None:
        size, resolution = geometry.costmap_size, geometry.costmap_resolution
        half = size * resolution / 2
        if self.lookahead >= half:
            raise ValueError(
                f"lookahead must be shorter than half the costmap ({half:g} m), got "
                f"{self.lookahead:g}"
            )
        self.geometry = geometry
        self.lattice = geometry.lattice
        self.costmap_size, self.costmap_resolution = size, resolution
        moves = np.linalg.norm(self.lattice, axis=1) > 0
        self._moves = np.flatnonzero(moves)
        u = self.lattice[moves] / np.linalg.norm(self.lattice[moves], axis=1, keepdims=True)
        r = np.arange(1, math.floor(self.lookahead / (resolution / 2)) + 1) * (resolution / 2)
        ray = u[:, None, :] * r[None, :, None]  # (moves, K, 2) local m
        self._ray_cells = cell_indices(ray.reshape(-1, 2), size, resolution).reshape(
            *ray.shape[:2], 2
        )

    def _setup_model(self) -> None:
        with th.random.fork_rng(devices=[]):
            if self.seed is not None:
                th.manual_seed(self.seed)
            self.net = FCNet(self.costmap_size, self.costmap_resolution, self.width)
        # channels-last convolutions are ~1.6x faster on CPU for these small images.
        self.net.to(self.device, memory_format=th.channels_last)

    def _dataset(self) -> Any:
        from crowdnav_env.datasets.datasets import load_demonstrations

        d = self.demonstrations
        return load_demonstrations(d) if isinstance(d, str | os.PathLike) else d

    def _dataset_env_kwargs(self) -> dict[str, Any]:
        from crowdnav_env.datasets.datasets import dataset_info

        info = dataset_info(self._dataset())
        if "env_kwargs" not in info:
            raise ValueError("the demonstration dataset has no crowdnav env_kwargs metadata")
        return {**info["env_kwargs"], "observation": "dict"}

    def _replay_data(self) -> FCNData:
        if self.demonstrations is None:
            raise ValueError("learn() needs demonstrations: FCN(env, demonstrations=<id>)")
        from crowdnav_env.env import CrowdNavEnv

        if _is_episode_list(self.demonstrations):
            import dataclasses

            episodes = load_episodes(self.demonstrations, max_episodes=self.max_episodes)
            config = dataclasses.replace(_env_config(self.env), observation="dict")
            env = CrowdNavEnv(config=config)
        else:
            dataset = self._dataset()
            items = dataset
            if self.max_episodes is not None:  # decode only the episodes used
                stop = min(self.max_episodes, dataset.total_episodes)
                items = list(dataset.iterate_episodes(episode_indices=range(stop)))
            episodes = load_episodes(items)
            env = gym.make("CrowdNav-v0", **self._dataset_env_kwargs())
        if not Geometry.of(env.unwrapped.config).matches(self.geometry):
            raise ValueError(
                "the demonstrations' env has a different action lattice, costmap, dt or robot "
                "radius than the model's env: make the env with the dataset's options"
            )
        try:
            return replay_demonstrations(episodes, env, self.label_radius)
        finally:
            env.close()

    # ----------------------------------------------------------------------- learn
    def learn(
        self: SelfFCN,
        total_timesteps: int | None = None,
        callback: None = None,
        log_interval: int = 1,
        progress_bar: bool = False,
    ) -> SelfFCN:
        """Train on the demonstrations (offline): up to ``n_epochs`` passes with early
        stopping on the validation loss (held-out episodes); the best weights are kept.
        The replayed images are cached: calling again continues from the current weights
        (with a fresh optimizer).

        :param total_timesteps: if given, stop after this many training images (summed over
            epochs; the FCN never steps an env); None: ``n_epochs`` full passes.
        :param callback: not supported (SB3 signature compatibility); must be None.
        :param log_interval: with ``verbose``, print every this many epochs.
        :param progress_bar: show a tqdm bar over the epochs.
        """
        if callback is not None:
            raise ValueError("FCN.learn does not take callbacks (it trains offline)")
        if total_timesteps is not None and total_timesteps < 1:
            raise ValueError(f"total_timesteps must be >= 1 or None, got {total_timesteps}")
        if log_interval < 1:
            raise ValueError(f"log_interval must be >= 1, got {log_interval}")
        t0 = time.perf_counter()
        if self._data is None:
            self._data = self._replay_data()
        data = self._data
        n_ep = int(data.episodes.max()) + 1
        n_val = min(round(self.val_fraction * n_ep), n_ep - 1)  # keep one to train on
        val_eps = np.random.default_rng(self.seed or 0).permutation(n_ep)[:n_val]
        is_val = np.isin(data.episodes, val_eps)
        train_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)
        pos = float(data.labels[train_idx].mean())
        pw = self.pos_weight or math.sqrt((1 - pos) / max(pos, 1e-6))
        pw_t = th.tensor(pw, device=self.device)
        rng = np.random.default_rng(self.seed)
        opt = th.optim.Adam(self.net.parameters(), lr=self.learning_rate)
        best, best_state, stale, seen = math.inf, None, 0, 0
        epochs: Any = range(self.n_epochs)
        if progress_bar:
            from tqdm.auto import tqdm

            epochs = tqdm(epochs, desc="FCN epochs")
        for epoch in epochs:
            self.net.train()
            order = rng.permutation(train_idx)
            if total_timesteps is not None:
                order = order[: max(total_timesteps - seen, 0)]
            total, count = 0.0, 0
            for k in range(0, len(order), self.batch_size):
                b = np.sort(order[k : k + self.batch_size])
                maps, dist, lab = self._batch(data, b)
                if self.flip_augment:
                    flip = th.as_tensor(rng.random(len(b)) < 0.5, device=self.device)
                    maps = th.where(flip[:, None, None, None], _mirror(maps), maps)
                    lab = th.where(flip[:, None, None], lab.flip(-1), lab)
                loss = F.binary_cross_entropy_with_logits(
                    self.net(maps, dist), lab, pos_weight=pw_t
                )
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += loss.item() * len(b)
                count += len(b)
            seen += count
            val = self._loss(data, val_idx, pw_t) if len(val_idx) else math.nan
            record = {"epoch": epoch, "train_loss": total / max(count, 1), "val_loss": val}
            self.history.append(record)
            if self.verbose and epoch % log_interval == 0:
                print(
                    f"FCN epoch {epoch}: train loss {record['train_loss']:.4f}, val loss {val:.4f}"
                )
            if len(val_idx):
                if val < best:
                    best, stale = val, 0
                    best_state = copy.deepcopy(self.net.state_dict())
                else:
                    stale += 1
                    if stale >= self.patience:
                        break
            if total_timesteps is not None and seen >= total_timesteps:
                break
        if best_state is not None:
            self.net.load_state_dict(best_state)
        self.net.eval()
        self.train_time += time.perf_counter() - t0
        return self

    def _batch(self, data: FCNData, idx: np.ndarray) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        dev = self.device
        return (
            th.as_tensor(data.costmaps[idx], device=dev).float(),
            th.as_tensor(data.goal_distances[idx], device=dev),
            th.as_tensor(data.labels[idx], device=dev).float(),
        )

    @th.no_grad()
    def _loss(self, data: FCNData, idx: np.ndarray, pos_weight: th.Tensor) -> float:
        self.net.eval()
        total = 0.0
        for k in range(0, len(idx), 256):
            maps, dist, lab = self._batch(data, idx[k : k + 256])
            loss = F.binary_cross_entropy_with_logits(
                self.net(maps, dist), lab, pos_weight=pos_weight, reduction="sum"
            )
            total += float(loss) / lab[0].numel()
        return total / len(idx)

    # --------------------------------------------------------------------- predict
    @th.no_grad()
    def path_probabilities(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Predicted per-cell path probabilities, (S, S) for one observation or (B, S, S).

        :param observation: the env's dict observation (single or batched).
        """
        maps, dist, single = self._obs(observation)
        self.net.eval()
        p = th.sigmoid(self.net(maps, dist)).cpu().numpy()
        return p[0] if single else p

    def _obs(self, observation: Any) -> tuple[th.Tensor, th.Tensor, bool]:
        if not isinstance(observation, dict) or not {"vector", "costmap"} <= set(observation):
            raise ValueError(
                "the FCN needs the dict observation {'vector', 'costmap'}: make the env with "
                "observation='dict'"
            )
        maps = np.asarray(observation["costmap"], dtype=np.float32)
        single = maps.ndim == 3
        s = self.costmap_size
        maps = maps.reshape(-1, *maps.shape[-3:])
        if maps.shape[1:] != (5, s, s):
            raise ValueError(f"costmaps must be (5, {s}, {s}) images, got {maps.shape[1:]}")
        vec = np.asarray(observation["vector"], dtype=np.float32).reshape(len(maps), -1)
        return (
            th.as_tensor(maps, device=self.device),
            th.as_tensor(vec[:, 0], device=self.device),
            single,
        )

    def action_scores(self, observation: Any) -> np.ndarray:
        """(B, n) greedy scores: mean path probability along each move's ``lookahead`` ray
        plus ``progress_weight`` times its goal-distance decrease; -inf for "stay"."""
        prob = self.path_probabilities(observation)
        prob = prob.reshape(-1, self.costmap_size, self.costmap_size)
        ray = prob[:, self._ray_cells[..., 0], self._ray_cells[..., 1]].mean(-1)  # (B, moves)
        d = np.asarray(observation["vector"], dtype=np.float64).reshape(len(prob), -1)[:, :1]
        lat = self.lattice[None]
        progress = d - np.hypot(d - lat[..., 0], lat[..., 1])  # (B, n)
        scores = np.full((len(prob), len(self.lattice)), -np.inf)
        scores[:, self._moves] = ray + self.progress_weight * progress[:, self._moves]
        return scores

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, None]:
        """Greedy path following: the allowed action with the highest score
        (:meth:`action_scores`); "stay" only when every move is masked.

        :param observation: one dict observation or a batch of them (a VecEnv's).
        :param state: unused (the FCN is memoryless); returned as None.
        :param episode_start: unused.
        :param deterministic: unused (the choice is always the argmax).
        :param action_masks: (n,) or (B, n) bool allowed actions, combined with the mask in
            the observation's last n slots.
        :return: the action (a 0-d array) or actions (B,), and None.
        """
        n = len(self.lattice)
        scores = self.action_scores(observation)
        vec = np.asarray(observation["vector"]).reshape(len(scores), -1)
        allowed = vec[:, -n:] > 0.5
        if action_masks is not None:
            allowed &= np.asarray(action_masks, dtype=bool).reshape(len(scores), n)
        if self.safety_margin is not None:
            clearance = self.clearances(observation)
            safe = allowed & (clearance >= self.safety_margin)
            scores = np.where(safe.any(1, keepdims=True), scores, clearance)
            allowed = np.where(safe.any(1, keepdims=True), safe, allowed)
        scores = np.where(allowed, scores, -np.inf)
        actions = np.argmax(scores, axis=1)
        actions[~np.isfinite(scores.max(axis=1))] = n - 1  # no move left: stay
        single = np.asarray(observation["costmap"]).ndim == 3
        return (actions[0] if single else actions), None

    def clearances(self, observation: Any) -> np.ndarray:
        """(B, n) clearance (m) of each action to the people: the smallest distance from its
        mid and end point to the person cells of the costmap moved along their velocity by
        the same fraction of the step, minus the robot radius and half a cell diagonal (so a
        lower bound of the surface gap up to the velocity's error; inf without people)."""
        g = self.geometry
        maps = np.asarray(observation["costmap"], dtype=np.float64)
        maps = maps.reshape(-1, *maps.shape[-3:])
        ax = (np.arange(g.costmap_size) - (g.costmap_size - 1) / 2) * g.costmap_resolution
        cells = np.stack(np.meshgrid(ax, ax, indexing="ij"), -1).reshape(-1, 2)  # (C, 2)
        on = maps[:, 1].reshape(len(maps), -1) > 0.5  # (B, C)
        vel = maps[:, 2:4].reshape(len(maps), 2, -1).transpose(0, 2, 1)  # (B, C, 2)
        out = np.full((len(maps), len(g.lattice)), np.inf)
        for f in (0.5, 1.0):
            people = cells[None] + f * g.dt * vel  # (B, C, 2)
            d = np.linalg.norm(f * g.lattice[None, :, None] - people[:, None], axis=-1)
            out = np.minimum(out, np.where(on[:, None], d, np.inf).min(-1))
        return out - g.robot_radius - g.costmap_resolution * math.sqrt(0.5)

    # ------------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike) -> None:
        """Write the weights, hyperparameters and lattice to a torch file ``path``."""
        th.save(
            {
                "format": SAVE_FORMAT,
                "hyperparameters": self._hyperparameters(),
                "geometry": {**self.geometry._asdict(), "lattice": th.as_tensor(self.lattice)},
                "state_dict": {k: v.cpu() for k, v in self.net.state_dict().items()},
                "history": self.history,
                "train_time": self.train_time,
            },
            path,
        )

    def _hyperparameters(self) -> dict[str, Any]:
        return {
            "learning_rate": self.learning_rate,
            "batch_size": self.batch_size,
            "n_epochs": self.n_epochs,
            "val_fraction": self.val_fraction,
            "patience": self.patience,
            "width": self.width,
            "label_radius": self.label_radius,
            "pos_weight": self.pos_weight,
            "lookahead": self.lookahead,
            "progress_weight": self.progress_weight,
            "safety_margin": self.safety_margin,
            "flip_augment": self.flip_augment,
            "max_episodes": self.max_episodes,
            "seed": self.seed,
            "verbose": self.verbose,
        }

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        env: Any = None,
        device: th.device | str = "auto",
        **kwargs: Any,
    ) -> FCN:
        """A model saved by :meth:`save`.

        :param path: the file.
        :param env: optional env to act in; its lattice and costmap must match the model's.
        :param device: torch device.
        :param kwargs: hyperparameters to override (e.g. ``demonstrations`` to train more).
        """
        saved = th.load(path, map_location="cpu", weights_only=True)
        if saved.get("format") != SAVE_FORMAT:
            raise ValueError(f"{path} is not an FCN save file (format {SAVE_FORMAT})")
        params = {**saved["hyperparameters"], **kwargs}
        valid = set(inspect.signature(cls.__init__).parameters) - {"self", "env", "device"}
        unknown = set(params) - valid
        if unknown:
            raise ValueError(f"unknown FCN parameters {sorted(unknown)}; valid: {sorted(valid)}")
        g = saved["geometry"]
        geometry = Geometry(
            g["lattice"].numpy(),
            int(g["costmap_size"]),
            float(g["costmap_resolution"]),
            float(g["dt"]),
            float(g["robot_radius"]),
        )
        if env is not None:
            _check_dict_space(getattr(env, "single_observation_space", env.observation_space))
            if not Geometry.of(_env_config(env)).matches(geometry):
                raise ValueError(
                    "env has a different action lattice, costmap, dt or robot radius than the "
                    "saved model"
                )
        model = cls.__new__(cls)
        model.demonstrations = params.pop("demonstrations", None)
        model.env = env
        model._configure(device=device, **params)
        model._set_geometry(geometry)
        model._setup_model()
        model.net.load_state_dict(saved["state_dict"])
        model.net.eval()
        model.history = list(saved["history"])
        model.train_time = float(saved["train_time"])
        return model


def _mirror(maps: th.Tensor) -> th.Tensor:
    """Costmaps (B, 5, S, S) mirrored y -> -y (columns flipped, people vy negated)."""
    out = maps.flip(-1)
    return th.cat([out[:, :3], -out[:, 3:4], out[:, 4:]], 1)


# ------------------------------------------------------------------ FCN-biased RRT*
def fcn_biased_plan(
    snapshot: CrowdSnapshot,
    start: np.ndarray,
    probabilities: np.ndarray,
    frame: tuple[float, float],
    resolution: float,
    fcn_bias: float = 0.5,
    config: RRTStarConfig | None = None,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    seed: int = 0,
    params: FeatureParams | None = None,
) -> Plan:
    """RRT* (:func:`crowdnav_env.planning.rrtstar.plan` itself, through its ``resample`` hook) whose
    samples come with probability ``fcn_bias`` from the FCN's path map (a cell drawn in
    proportion to its probability, a uniform point in it), else as the planner's own
    (uniform in the arena, with its goal bias). The original planner is unchanged.

    :param snapshot: what the robot observes.
    :param start: the robot's position (world, m).
    :param probabilities: (S, S) predicted path map in the goal-aligned frame at ``start``.
    :param frame: (cos, sin) of the robot-to-goal direction.
    :param resolution: costmap cell size, m.
    :param fcn_bias: fraction of the samples drawn from the map, in [0, 1].
    :param config: planner settings (defaults when None).
    :param weights: cost weights (goal, people, obstacles).
    :param seed: sampling seed (deterministic plans).
    :param params: feature constants (defaults when None).
    """
    resample = fcn_resampler(probabilities, start, frame, resolution, fcn_bias, snapshot.bounds)
    return plan(snapshot, start, config, weights, seed, params, resample=resample)


def fcn_resampler(
    probabilities: np.ndarray,
    start: np.ndarray,
    frame: tuple[float, float],
    resolution: float,
    fcn_bias: float,
    bounds: np.ndarray,
) -> Any:
    """The ``resample`` hook of :func:`crowdnav_env.planning.rrtstar.plan` that replaces each
    sample with probability ``fcn_bias`` by a point drawn from the FCN's path map (a cell in
    proportion to its probability, a uniform point in it); arguments as
    :func:`fcn_biased_plan`'s, ``bounds`` the arena (x0, y0, x1, y1)."""
    if not 0 <= fcn_bias <= 1:
        raise ValueError(f"fcn_bias must be in [0, 1], got {fcn_bias}")
    x0, y0, x1, y1 = (float(v) for v in bounds)
    p = np.asarray(probabilities, dtype=np.float64).ravel()

    def from_fcn_map(rng: np.random.Generator, samples: np.ndarray) -> None:
        from_map = rng.random(len(samples)) < fcn_bias
        if from_map.any() and p.sum() > 0:
            s = math.isqrt(len(p))
            cells = rng.choice(len(p), size=int(from_map.sum()), p=p / p.sum())
            rc = np.stack([cells // s, cells % s], -1) + rng.random((len(cells), 2))
            local = (rc - s / 2) * resolution
            cos, sin = frame
            world = np.asarray(start) + np.stack(
                [cos * local[:, 0] - sin * local[:, 1], sin * local[:, 0] + cos * local[:, 1]],
                -1,
            )
            samples[from_map] = np.clip(world, [x0, y0], [x1, y1])

    return from_fcn_map


class FCNRRTStarExpert(RRTStarExpert):
    """The FCN-RRT* of Perez-Higueras et al.: the replanning RRT* expert (same plan
    following and safety rules) whose plans sample from an FCN's path map
    (:func:`fcn_biased_plan`); with ``fcn_bias=0`` it plans like the expert, sample for
    sample.

    :param model: a trained FCN.
    :param env: the CrowdNav env to act in.
    :param fcn_bias: fraction of the planner's samples drawn from the FCN map, in [0, 1].
    :param kwargs: :class:`~crowdnav_env.planning.RRTStarExpert` options (weights, config,
        replan_every, safety_margin, seed, params).
    """

    name = "fcn_rrtstar"

    def __init__(
        self, model: FCN, env: gym.Env | None = None, fcn_bias: float = 0.5, **kwargs: Any
    ) -> None:
        if not 0 <= fcn_bias <= 1:
            raise ValueError(f"fcn_bias must be in [0, 1], got {fcn_bias}")
        super().__init__(env, **kwargs)
        self.model, self.fcn_bias = model, float(fcn_bias)
        self.metadata.update(algorithm="fcn_rrtstar", fcn_bias=self.fcn_bias)

    def _resample(self, u: Any, snapshot: Any, pos: np.ndarray) -> Any:
        steps = np.array([u.step_count])
        cos, sin, dist = u.world.goal_frame(pos[None])
        obs = {
            "vector": dist.astype(np.float32)[:, None],
            "costmap": u.world.costmap(pos[None], steps),
        }
        prob = self.model.path_probabilities(obs)[0]
        frame = (float(cos[0]), float(sin[0]))
        res = self.model.costmap_resolution
        return fcn_resampler(prob, pos, frame, res, self.fcn_bias, snapshot.bounds)
