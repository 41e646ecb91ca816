"""The FCN's training data: demonstrations replayed in CrowdNav, each step's costmap labelled
with the rasterised executed future path, and the mirror augmentation."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.env import unwrapped_crowdnav
from seqgail_algo.common.demonstrations import Demonstration, load_episodes
from seqgail_algo.fcn.geometry import Geometry, env_config, rasterize_path, to_local_frame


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
    u = unwrapped_crowdnav(env)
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


def mirror_costmaps(maps: th.Tensor) -> th.Tensor:
    """Costmaps (B, 5, S, S) mirrored y -> -y (columns flipped, people vy negated)."""
    out = maps.flip(-1)
    return th.cat([out[:, :3], -out[:, 3:4], out[:, 4:]], 1)


# ------------------------------------------------------------------ demonstrations
def is_episode_list(demonstrations: Any) -> bool:
    """A sequence of episodes (not an id, a path or a dataset)."""
    return isinstance(demonstrations, Sequence) and not isinstance(demonstrations, str | bytes)


def open_dataset(demonstrations: Any) -> Any:
    """The dataset of a Minari id or folder (loaded), or ``demonstrations`` itself."""
    from crowdnav_env.datasets import load_demonstrations

    d = demonstrations
    return load_demonstrations(d) if isinstance(d, str | os.PathLike) else d


def dataset_env_kwargs(dataset: Any) -> dict[str, Any]:
    """The CrowdNav options a dataset was recorded with, with ``observation="dict"``."""
    from crowdnav_env.datasets import dataset_info

    info = dataset_info(dataset)
    if "env_kwargs" not in info:
        raise ValueError("the demonstration dataset has no crowdnav env_kwargs metadata")
    return {**info["env_kwargs"], "observation": "dict"}


def training_data(
    demonstrations: Any,
    env: Any,
    geometry: Geometry,
    max_episodes: int | None = None,
    label_radius: int = 0,
) -> FCNData:
    """The demonstrations (a dataset, or episodes replayed in ``env``'s options) replayed by
    :func:`replay_demonstrations` in an env of their own.

    :param demonstrations: a Minari id, folder, dataset or a sequence of episodes.
    :param env: the model's env (its options replay a sequence of episodes).
    :param geometry: the model's; the replay env must match it.
    :param max_episodes: use only the first demonstrations (None: all).
    :param label_radius: thickness of the labels (see :func:`rasterize_path`).
    """
    from crowdnav_env.env import CrowdNavEnv

    if is_episode_list(demonstrations):
        episodes = load_episodes(demonstrations, max_episodes=max_episodes)
        replay_env: gym.Env = CrowdNavEnv(
            config=dataclasses.replace(env_config(env), observation="dict")
        )
    else:
        dataset = open_dataset(demonstrations)
        items = dataset
        if max_episodes is not None:  # decode only the episodes used
            stop = min(max_episodes, dataset.total_episodes)
            items = list(dataset.iterate_episodes(episode_indices=range(stop)))
        episodes = load_episodes(items)
        replay_env = gym.make("CrowdNav-v0", **dataset_env_kwargs(dataset))
    if not Geometry.of(unwrapped_crowdnav(replay_env).config).matches(geometry):
        raise ValueError(
            "the demonstrations' env has a different action lattice, costmap, dt or robot "
            "radius than the model's env: make the env with the dataset's options"
        )
    try:
        return replay_demonstrations(episodes, replay_env, label_radius)
    finally:
        replay_env.close()
