"""The FCN model (:class:`FCN`): its hyperparameters, offline learning, greedy following and
save / load. The package docstring (:mod:`seqgail_algo.fcn`) describes the method."""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import pickle
import time
from typing import Any, TypeVar

import numpy as np
import torch as th
from torch.nn import functional as F

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.detection import masks_in_observations
from seqgail_algo.common.config import Configured
from seqgail_algo.common.saving import one_line, read_limited
from seqgail_algo.common.world import check_world, world_of
from seqgail_algo.fcn.config import FCNConfig
from seqgail_algo.fcn.data import (
    FCNData,
    dataset_env_kwargs,
    is_episode_list,
    mirror_costmaps,
    open_dataset,
    training_data,
)
from seqgail_algo.fcn.geometry import Geometry, cell_indices
from seqgail_algo.fcn.network import FCNet

SelfFCN = TypeVar("SelfFCN", bound="FCN")

SAVE_FORMAT = 1


#: What an FCN file's ``"hyperparameters"`` hold besides :class:`FCNConfig`'s settings.
_RUN_ARGUMENTS = ("seed", "verbose")


class FCN(Configured):
    """The FCN baseline with a Stable-Baselines3-style interface (offline, supervised).

    :param env: the CrowdNav env (``observation="dict"``; a ``VecEnv`` or Gymnasium sync
        vector env works too) whose lattice and costmap the model uses. May be None when
        ``demonstrations`` is a dataset (its options are used).
    :param demonstrations: a Minari id, dataset folder or ``MinariDataset`` of CrowdNav
        demonstrations, or a sequence of
        :class:`~seqgail_algo.common.demonstrations.Demonstration` (replayed in ``env``'s options).
        Needed by :meth:`learn`.
    :param device: torch device ("auto": CUDA when available).
    :param config: every FCN setting (:class:`~seqgail_algo.fcn.config.FCNConfig`: training,
        labels, network width, how the path map is followed); None: the defaults.
    :param seed: seed of the initial weights, the split and the batch order.
    :param verbose: 1 prints the losses of each epoch.
    :param settings: settings replacing ``config``'s, by name (``n_epochs=2``); an unknown
        name or a bad value raises ``ValueError`` with every error and the valid names.

    :meth:`save` writes one torch file of tensors and plain data; :meth:`load` reads it with
    ``torch.load(weights_only=True)``, so it runs no code from the file
    (``load(path, trusted=True)`` opts in to full unpickling, for files you trust).
    """

    config_class = FCNConfig
    config: FCNConfig
    seed: int | None
    verbose: int

    def __init__(
        self,
        env: Any = None,
        demonstrations: Any = None,
        *,
        config: FCNConfig | None = None,
        device: th.device | str = "auto",
        seed: int | None = None,
        verbose: int = 0,
        **settings: Any,
    ) -> None:
        if config is not None and not isinstance(config, FCNConfig):
            raise ValueError(f"config must be an FCNConfig, got {type(config).__name__}")
        self._configure(device, (config or FCNConfig()).replace(**settings), seed, verbose)
        self.env = env
        self.demonstrations = demonstrations
        #: The CrowdNav config (its WORLD_FIELDS are the world) the model learns in.
        self.world: CrowdNavConfig | None
        if env is not None:
            geometry = Geometry.of_env(env)
            self.world = world_of(env)
        elif demonstrations is not None and not is_episode_list(demonstrations):
            kwargs = dataset_env_kwargs(open_dataset(demonstrations))
            self.world = CrowdNavConfig.from_kwargs(kwargs)
            geometry = Geometry.of(self.world)
        else:
            raise ValueError(
                "FCN needs env (a CrowdNav env with observation='dict') or a demonstration "
                "dataset to take the lattice and costmap from"
            )
        self._set_geometry(geometry)
        self._setup_model()

    # ---------------------------------------------------------------------- set-up
    def _configure(
        self, device: th.device | str, config: FCNConfig, seed: int | None, verbose: int
    ) -> None:
        """Store the settings and the run's arguments (``verbose`` an int >= 0)."""
        if not isinstance(verbose, int) or isinstance(verbose, bool) or verbose < 0:
            raise ValueError(f"verbose must be an int >= 0, got {verbose!r}")
        from stable_baselines3.common.utils import get_device

        self.config, self.seed, self.verbose = config, seed, verbose
        self.device = get_device(device)
        self.history: list[dict[str, float]] = []
        self.train_time = 0.0
        self._data: FCNData | None = None

    @property
    def n_training_images(self) -> int:
        """Costmap images the last :meth:`learn` trained on (0 before any)."""
        return 0 if self._data is None else len(self._data.labels)

    def _hyperparameters(self) -> dict[str, Any]:
        """What a file's ``"hyperparameters"`` hold: the settings, flat, and the run's
        arguments (the layout files have had since the first version)."""
        return {**self.config.flat(), "seed": self.seed, "verbose": self.verbose}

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
        # Module.to accepts memory_format (passed to torch._C._nn._parse_to); its stub overloads
        # omit it.
        self.net.to(self.device, memory_format=th.channels_last)  # type: ignore[call-overload]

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
            if self.demonstrations is None:
                raise ValueError("learn() needs demonstrations: FCN(env, demonstrations=<id>)")
            self._data = training_data(
                self.demonstrations, self.env, self.geometry, self.max_episodes, self.label_radius
            )
        data = self._data
        train_idx, val_idx, pos_weight = self._split(data)
        rng = np.random.default_rng(self.seed)
        opt = th.optim.Adam(self.net.parameters(), lr=self.learning_rate)
        best, best_state, stale, seen = math.inf, None, 0, 0
        epochs: Any = range(self.n_epochs)
        if progress_bar:
            from tqdm.auto import tqdm

            epochs = tqdm(epochs, desc="FCN epochs")
        for epoch in epochs:
            order = rng.permutation(train_idx)
            if total_timesteps is not None:
                order = order[: max(total_timesteps - seen, 0)]
            train_loss = self._train_epoch(data, order, opt, pos_weight, rng)
            seen += len(order)
            val = self._loss(data, val_idx, pos_weight) if len(val_idx) else math.nan
            self.history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val})
            if self.verbose and epoch % log_interval == 0:
                print(f"FCN epoch {epoch}: train loss {train_loss:.4f}, val loss {val:.4f}")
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

    def _split(self, data: FCNData) -> tuple[np.ndarray, np.ndarray, th.Tensor]:
        """Training and validation image indices (whole episodes held out) and the BCE
        weight of path cells (``pos_weight`` or the training labels' balance)."""
        n_ep = int(data.episodes.max()) + 1
        n_val = min(round(self.val_fraction * n_ep), n_ep - 1)  # keep one to train on
        val_eps = np.random.default_rng(self.seed or 0).permutation(n_ep)[:n_val]
        is_val = np.isin(data.episodes, val_eps)
        train_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)
        pos = float(data.labels[train_idx].mean())
        pw = self.pos_weight or math.sqrt((1 - pos) / max(pos, 1e-6))
        return train_idx, val_idx, th.tensor(pw, device=self.device)

    def _train_epoch(
        self,
        data: FCNData,
        order: np.ndarray,
        opt: th.optim.Optimizer,
        pos_weight: th.Tensor,
        rng: np.random.Generator,
    ) -> float:
        """One pass over the images ``order`` in batches; the mean training loss."""
        self.net.train()
        total = 0.0
        for k in range(0, len(order), self.batch_size):
            b = np.sort(order[k : k + self.batch_size])
            maps, dist, lab = self._batch(data, b)
            if self.flip_augment:
                flip = th.as_tensor(rng.random(len(b)) < 0.5, device=self.device)
                maps = th.where(flip[:, None, None, None], mirror_costmaps(maps), maps)
                lab = th.where(flip[:, None, None], lab.flip(-1), lab)
            loss = F.binary_cross_entropy_with_logits(
                self.net(maps, dist), lab, pos_weight=pos_weight
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        return total / max(len(order), 1)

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
        # CrowdNav's mask is the vector's last n slots (crowdnav_env.env.mask_slice_of); read
        # by position, the model acts in any env of its geometry whatever the other slots.
        allowed = masks_in_observations(vec, slice(-n, None))
        assert allowed is not None  # given a slice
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

    #: The :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag: ``predict``
    #: also masks, keeps a safety margin and falls back to "stay".
    argmax_acts = False

    def scored_step(
        self, observation: dict[str, np.ndarray], state: Any = None, episode_start: Any = None
    ) -> tuple[np.ndarray, Any]:
        """(B, n) :meth:`action_scores` (the ranking of the moves, see
        :class:`~seqgail_algo.common.scoring.ActionScorer`) and ``state`` (memoryless)."""
        return self.action_scores(observation), state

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
                "geometry": self.geometry.to_saved(),
                "world": None if self.world is None else dataclasses.asdict(self.world),
                "state_dict": {k: v.cpu() for k, v in self.net.state_dict().items()},
                "history": self.history,
                "train_time": self.train_time,
            },
            path,
        )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        env: Any = None,
        device: th.device | str = "auto",
        trusted: bool = False,
        allow_other_world: bool = False,
        **kwargs: Any,
    ) -> FCN:
        """A model saved by :meth:`save`, read without running code from the file: the file is
        unpickled by ``torch.load(weights_only=True)``, which builds only tensors and plain
        containers (everything :meth:`save` writes).

        :param path: the file.
        :param env: optional env to act in; its lattice and costmap must match the model's.
        :param device: torch device.
        :param trusted: unpickle any object (``weights_only=False``), for a file that holds
            more than tensors and plain data. Unpickling can run any code: only for files you
            trust.
        :param allow_other_world: accept an ``env`` whose CrowdNav world (the config's
            :data:`~crowdnav_env.config.WORLD_FIELDS`) differs from the one the model was
            trained in (default: ``ValueError``).
        :param kwargs: hyperparameters to override (e.g. ``demonstrations`` to train more).
        :raises ValueError: not an FCN save file (or a damaged one, or one larger than
            :func:`~seqgail_algo.common.saving.check_sizes` reads), (unless ``trusted``) one
            holding other objects, or ``env`` is another world.
        """
        file = read_limited(path, suffix="pt")
        try:
            saved = th.load(file, map_location="cpu", weights_only=not trusted)
        except pickle.UnpicklingError as e:
            raise ValueError(
                f"{path} holds objects other than tensors and plain data, and unpickling them "
                "can run code from the file: load it only if you trust where it came from, "
                f"with FCN.load(path, trusted=True) or the command line's --trusted ({one_line(e)})"
            ) from e
        except (RuntimeError, EOFError) as e:  # not a torch file (e.g. an SB3 zip)
            raise ValueError(f"{path} is not an FCN save file ({one_line(e)})") from e
        if not isinstance(saved, dict) or saved.get("format") != SAVE_FORMAT:
            raise ValueError(f"{path} is not an FCN save file (format {SAVE_FORMAT})")
        try:
            return cls._from_saved(saved, path, env, device, allow_other_world, kwargs)
        except (KeyError, TypeError, AttributeError, RuntimeError) as e:
            raise ValueError(
                f"{path} is a damaged FCN save file ({type(e).__name__}: {one_line(e)})"
            ) from e

    @classmethod
    def _from_saved(
        cls,
        saved: dict[str, Any],
        path: Any,
        env: Any,
        device: th.device | str,
        allow_other_world: bool,
        kwargs: dict[str, Any],
    ) -> FCN:
        if env is not None and not allow_other_world:
            check_world(saved.get("world"), env)
        params = {**saved["hyperparameters"], **kwargs}
        valid = {"demonstrations", *_RUN_ARGUMENTS, *FCNConfig.names()}
        unknown = set(params) - valid
        if unknown:
            raise ValueError(f"unknown FCN parameters {sorted(unknown)}; valid: {sorted(valid)}")
        geometry = Geometry.from_saved(saved["geometry"])
        if env is not None and not Geometry.of_env(env).matches(geometry):
            raise ValueError(
                "env has a different action lattice, costmap, dt or robot radius than the "
                "saved model"
            )
        model = cls.__new__(cls)
        model.demonstrations = params.pop("demonstrations", None)
        model.env = env
        world = saved.get("world")
        model.world = world_of(env) or (
            None if world is None else CrowdNavConfig.from_kwargs(world)
        )
        run = {k: params.pop(k) for k in _RUN_ARGUMENTS if k in params}
        model._configure(
            device, FCNConfig().replace(**params), run.get("seed"), run.get("verbose", 0)
        )
        model._set_geometry(geometry)
        model._setup_model()
        model.net.load_state_dict(saved["state_dict"])
        model.net.eval()
        model.history = list(saved["history"])
        model.train_time = float(saved["train_time"])
        return model
