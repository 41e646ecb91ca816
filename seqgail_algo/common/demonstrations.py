"""Demonstrations as tensors: one loader shared by SeqGAIL, GAIL and BC.

``demonstrations`` may be a Minari id (``"crowdnav/room/rrtstar-v0"``), a dataset path, a
``minari.MinariDataset``, or a sequence of episodes (Minari ``EpisodeData``, dicts with
``observations`` (T + 1, D) and ``actions`` (T,), or ``(observations, actions)`` pairs).
Observations of more than one dimension per step (T + 1, *S) are flattened to
(T + 1, prod(S)), as the learners flatten such a Box.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th

from seqgail_algo.common.masking import masks_from_observations


class Demonstration(NamedTuple):
    """One demonstrated episode."""

    observations: np.ndarray  # (T + 1, D) float32, flat; the last is the final observation
    actions: np.ndarray  # (T,) int64
    seed: int | None  # the scenario (or reset) seed to reset the env to (None when unknown)
    positions: np.ndarray | None  # (T + 1, 2) robot path (CrowdNav datasets), else None
    success: bool | None  # reached the goal (CrowdNav datasets), else None

    @property
    def length(self) -> int:
        return len(self.actions)


class SequenceBatch(NamedTuple):
    """Padded episodes for recurrent models (batch first)."""

    observations: th.Tensor  # (B, L, D) float32, observations 0..T-1 (zero padding)
    actions: th.Tensor  # (B, L) int64 (zero padding)
    masks: th.Tensor  # (B, L, n) bool allowed actions (all True where unknown or padding)
    valid: th.Tensor  # (B, L) bool: step < episode length
    lengths: th.Tensor  # (B,) int64


def _episode_from(item: Any) -> Demonstration:
    if isinstance(item, Demonstration):
        return item
    if isinstance(item, dict):
        obs, actions, infos = item.get("observations"), item.get("actions"), item.get("infos")
        seed = item.get("seed")
    elif isinstance(item, tuple | list) and len(item) == 2:
        (obs, actions), infos, seed = item, None, None
    else:
        obs = getattr(item, "observations", None)
        actions = getattr(item, "actions", None)
        infos, seed = getattr(item, "infos", None), None
    if obs is None or actions is None:
        raise ValueError(
            "each demonstration must have observations and actions (a Minari EpisodeData, a "
            f"dict with 'observations' and 'actions', or an (observations, actions) pair); got "
            f"{type(item).__name__}"
        )
    if isinstance(obs, dict):
        raise ValueError("dict observations are not supported: use observation='flat'")
    obs = np.asarray(obs, dtype=np.float32)
    actions = np.asarray(actions)
    if obs.ndim > 2:  # a Box of more than one dimension (e.g. highway-env's (V, F))
        obs = obs.reshape(len(obs), -1)
    if obs.ndim != 2 or actions.ndim != 1:
        raise ValueError(
            f"a demonstration needs observations (T + 1, ...) and actions (T,), got "
            f"{obs.shape} and {actions.shape}"
        )
    if len(obs) == len(actions):  # observations without the final one
        obs = np.concatenate([obs, obs[-1:]])
    if len(obs) != len(actions) + 1:
        raise ValueError(
            f"a demonstration has {len(actions)} actions but {len(obs)} observations "
            "(expected T + 1 or T)"
        )
    if len(actions) == 0:
        raise ValueError("a demonstration has no actions")
    if not np.all(np.isfinite(obs)):
        raise ValueError("a demonstration has non-finite observations")
    if not np.issubdtype(actions.dtype, np.integer):
        raise ValueError(f"actions must be integers (a Discrete space), got {actions.dtype}")
    positions = success = None
    if infos is not None and seed is None and "seed" in infos and "robot_position" not in infos:
        seed = int(np.asarray(infos["seed"])[0])  # another env's dataset: the reset seed
    if infos is not None and "robot_position" in infos:
        positions = np.asarray(infos["robot_position"], dtype=np.float64)
        if seed is None and "scenario_seed" in infos:
            seed = int(np.asarray(infos["scenario_seed"])[0])
        if "is_success" in infos:
            success = bool(np.asarray(infos["is_success"])[-1])
    return Demonstration(obs, actions.astype(np.int64), seed, positions, success)


def load_episodes(
    demonstrations: Any, env: gym.Env | None = None, max_episodes: int | None = None
) -> list[Demonstration]:
    """Every episode of ``demonstrations`` (see the module docstring) as :class:`Demonstration`.

    :param env: when given, its spaces must match (a Box observation, a Discrete action).
    :param max_episodes: keep only the first ones.
    :raises ValueError: malformed episodes or a mismatch with ``env``;
        ``FileNotFoundError`` for an unknown id.
    """
    from crowdnav_env.datasets import load_demonstrations

    if isinstance(demonstrations, str | os.PathLike):
        demonstrations = load_demonstrations(demonstrations)
    if hasattr(demonstrations, "iterate_episodes"):
        items: Sequence[Any] = list(demonstrations.iterate_episodes())
    elif isinstance(demonstrations, Sequence) and not isinstance(demonstrations, str | bytes):
        items = demonstrations
    else:
        raise TypeError(
            "demonstrations must be a Minari id, a path, a MinariDataset or a sequence of "
            f"episodes, got {type(demonstrations).__name__}"
        )
    if max_episodes is not None:
        items = items[:max_episodes]
    episodes = [_episode_from(e) for e in items]
    if not episodes:
        raise ValueError("no demonstrations given")
    dims = {e.observations.shape[1] for e in episodes}
    if len(dims) != 1:
        raise ValueError(f"demonstrations have different observation sizes {sorted(dims)}")
    if env is not None:
        check_spaces(episodes, env.observation_space, env.action_space)
    return episodes


def check_spaces(
    episodes: Sequence[Demonstration], observation_space: gym.Space, action_space: gym.Space
) -> None:
    """Raise ``ValueError`` unless the episodes fit a Box / Discrete pair of spaces (the
    episodes' observations flattened: a Box of shape S holds ``prod(S)`` values)."""
    if not isinstance(action_space, gym.spaces.Discrete):
        raise ValueError(f"the action space must be Discrete, got {action_space}")
    if not isinstance(observation_space, gym.spaces.Box) or len(observation_space.shape) < 1:
        raise ValueError(f"the observation space must be a Box, got {observation_space}")
    dim = episodes[0].observations.shape[1]
    size = int(np.prod(observation_space.shape))
    if dim != size:
        shape = "" if len(observation_space.shape) == 1 else f" (a {observation_space.shape} Box)"
        raise ValueError(
            f"demonstrations have {dim}-dimensional observations, the env's are "
            f"{size}-dimensional{shape}"
        )
    top = max(int(e.actions.max()) for e in episodes)
    low = min(int(e.actions.min()) for e in episodes)
    if low < 0 or top >= action_space.n:
        raise ValueError(
            f"demonstration actions span [{low}, {top}] but the env has {action_space.n} actions"
        )


def split_episodes(
    episodes: Sequence[Demonstration], val_fraction: float, seed: int = 0
) -> tuple[list[Demonstration], list[Demonstration]]:
    """A seeded (train, validation) split; validation is empty when ``val_fraction == 0``
    or there are fewer than 2 episodes."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    n_val = round(val_fraction * len(episodes)) if len(episodes) > 1 else 0
    order = np.random.default_rng(seed).permutation(len(episodes))
    val = [episodes[i] for i in sorted(order[:n_val])]
    train = [episodes[i] for i in sorted(order[n_val:])]
    return train, val


def pad_episodes(
    episodes: Sequence[Demonstration],
    n_actions: int,
    obs_mask: slice | None,
    device: th.device | str = "cpu",
) -> SequenceBatch:
    """Pad episodes into a :class:`SequenceBatch` (observations 0..T-1 with their actions)."""
    lengths = np.array([e.length for e in episodes], dtype=np.int64)
    b, top = len(episodes), int(lengths.max())
    dim = episodes[0].observations.shape[1]
    obs = np.zeros((b, top, dim), dtype=np.float32)
    act = np.zeros((b, top), dtype=np.int64)
    for i, e in enumerate(episodes):
        obs[i, : e.length] = e.observations[:-1]
        act[i, : e.length] = e.actions
    valid = np.arange(top)[None] < lengths[:, None]
    obs_t = th.as_tensor(obs)
    masks = masks_from_observations(obs_t, n_actions, obs_mask) | ~th.as_tensor(valid)[..., None]
    masks[th.arange(b)[:, None], th.arange(top)[None], th.as_tensor(act)] = True
    return SequenceBatch(
        obs_t.to(device),
        th.as_tensor(act).to(device),
        masks.to(device),
        th.as_tensor(valid).to(device),
        th.as_tensor(lengths).to(device),
    )


def transitions(episodes: Sequence[Demonstration]) -> tuple[np.ndarray, np.ndarray]:
    """All (observation, action) pairs of the episodes, concatenated: (N, D), (N,)."""
    obs = np.concatenate([e.observations[:-1] for e in episodes])
    act = np.concatenate([e.actions for e in episodes])
    return obs, act
