"""Helpers shared by the test modules (hand-made scenarios, scripted crowds, digests)."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.scenarios import Scenario
from crowdnav_env.sim.tape import CrowdTape
from crowdnav_env.sim.world import CrowdWorld


def hand_scenario(
    human_starts: Sequence[Sequence[float]] = (),
    robot_start: Sequence[float] = (0.0, 0.0),
    robot_goal: Sequence[float] = (4.0, 0.0),
    bounds: Sequence[float] = (-5.0, -5.0, 5.0, 5.0),
    obstacles: Sequence[np.ndarray] = (),
    human_radius: float = 0.3,
    robot_radius: float = 0.3,
) -> Scenario:
    """An open (or hand-furnished) scenario; people stand still (their crowd is scripted)."""
    starts = np.reshape(np.asarray(human_starts, dtype=float), (-1, 2))
    h = len(starts)
    return Scenario(
        family="hand",
        seed=0,
        bounds=np.asarray(bounds, dtype=float),
        obstacles=tuple(np.asarray(p, dtype=float) for p in obstacles),
        robot_start=np.asarray(robot_start, dtype=float),
        robot_goal=np.asarray(robot_goal, dtype=float),
        robot_radius=robot_radius,
        robot_speed=1.0,
        human_starts=starts,
        human_waypoints=starts[:, None, :].copy(),
        human_radii=np.full(h, human_radius),
        human_speeds=np.zeros(h),
        on_goal="stop",
    )


class ScriptedCrowd:
    """A stand-in for :class:`CrowdSimulator` replaying given frames (T, H, 2)."""

    def __init__(self, frames: np.ndarray, dt: float = 0.25) -> None:
        self.frames = np.asarray(frames, dtype=float)
        self.dt = dt
        self.t = 0
        h = self.frames.shape[1]
        self.position = self.frames[0].copy()
        self.velocity = np.zeros((h, 2))
        self.heading = np.zeros(h)

    def step(self, robot_position=None, robot_radius=0.3):
        self.t += 1
        t = min(self.t, len(self.frames) - 1)
        new = self.frames[t]
        self.velocity = (new - self.position) / self.dt
        self.position = new.copy()
        return self.position.copy(), self.velocity.copy(), self.heading.copy()

    def run(
        self,
        out_position,
        out_velocity,
        out_heading,
        start,
        stop,
        robot_position=None,
        robot_radius=0.3,
    ):
        for t in range(start, stop):
            out_position[t], out_velocity[t], out_heading[t] = self.step()


def scripted_world(
    scenario: Scenario,
    frames: np.ndarray | None = None,
    horizon: int = 100,
    chunk: int = 4,
    **config: Any,
) -> CrowdWorld:
    """A :class:`CrowdWorld` over ``scenario`` whose crowd follows ``frames`` (T, H, 2)."""
    if frames is None:
        frames = np.broadcast_to(scenario.human_starts, (2, scenario.n_humans, 2))
    cfg = CrowdNavConfig(**config)
    tape = CrowdTape(ScriptedCrowd(frames, cfg.dt), chunk=chunk)
    return CrowdWorld(scenario, tape, cfg, horizon)


def canon(x: Any) -> Any:
    """A bit-exact, NaN-safe comparable form of nested observations / infos."""
    if isinstance(x, Mapping):
        return tuple(sorted((str(k), canon(v)) for k, v in x.items()))
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return "nan" if math.isnan(f) else f.hex()
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (list, tuple)):
        return tuple(canon(v) for v in x)
    return repr(x)


def rollout(env_id: str, seed: int, n_steps: int, **options: Any) -> list[tuple]:
    """Reset with ``seed`` and step seeded random actions; returns canonical records."""
    import gymnasium as gym

    env = gym.make(env_id, **options)
    rng = np.random.default_rng(seed + 12345)
    obs, info = env.reset(seed=seed)
    records = [("reset", canon(obs), canon(info))]
    for _ in range(n_steps):
        a = int(rng.integers(env.action_space.n))
        obs, reward, terminated, truncated, info = env.step(a)
        records.append((a, canon(obs), canon(reward), terminated, truncated, canon(info)))
        if terminated or truncated:
            obs, info = env.reset()
            records.append(("reset", canon(obs), canon(info)))
    env.close()
    return records


def rollout_digest(env_id: str, seed: int, n_steps: int) -> str:
    """SHA-256 of the observations, rewards and flags of :func:`rollout`."""
    h = hashlib.sha256()
    for rec in rollout(env_id, seed, n_steps):
        h.update(repr(rec).encode())
    return h.hexdigest()
