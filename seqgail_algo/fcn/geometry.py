"""The FCN's frame and grid: goal-aligned coordinates, costmap cells, path rasterisation and
:class:`Geometry`, what a model needs of its env (saved with it)."""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th
from torch.nn import functional as F

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.detection import crowdnav_of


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


def env_config(env: Any) -> CrowdNavConfig:
    """The config of the CrowdNav env behind ``env`` (wrapped, a Gymnasium sync vector env or
    an SB3 ``VecEnv``; :func:`crowdnav_env.detection.crowdnav_of`).

    :raises ValueError: ``env`` is not CrowdNav.
    """
    base = crowdnav_of(env)
    if base is None:
        raise ValueError(f"env must be a CrowdNav env (or a vector of them), got {env!r}")
    return base.config


def check_dict_observations(env: Any) -> None:
    """Raise ValueError unless ``env`` (or a vector env's sub-envs) observes the costmap."""
    space = getattr(env, "single_observation_space", env.observation_space)
    if not (isinstance(space, gym.spaces.Dict) and {"vector", "costmap"} <= set(space.spaces)):
        raise ValueError(
            "the FCN reads the costmap: make the env with observation='dict' "
            f"(gym.make('CrowdNav-v0', observation='dict')); its observation space is {space}"
        )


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

    @classmethod
    def of_env(cls, env: Any) -> Geometry:
        """The geometry of a CrowdNav env with dict observations (see :func:`env_config`).

        :raises ValueError: ``env`` has no costmap observation or is not CrowdNav.
        """
        check_dict_observations(env)
        return cls.of(env_config(env))

    def matches(self, other: Geometry) -> bool:
        """Same lattice, grid, step and robot radius."""
        return (
            self.lattice.shape == other.lattice.shape
            and np.allclose(self.lattice, other.lattice)
            and self[1:] == other[1:]
        )

    def to_saved(self) -> dict[str, Any]:
        """The save file's ``"geometry"`` entry (the lattice as a tensor)."""
        return {**self._asdict(), "lattice": th.as_tensor(self.lattice)}

    @classmethod
    def from_saved(cls, saved: dict[str, Any]) -> Geometry:
        """The inverse of :meth:`to_saved`."""
        return cls(
            saved["lattice"].numpy(),
            int(saved["costmap_size"]),
            float(saved["costmap_resolution"]),
            float(saved["dt"]),
            float(saved["robot_radius"]),
        )
