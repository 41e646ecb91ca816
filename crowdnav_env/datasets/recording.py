"""Playing and recording episodes: one episode, a chunk of seeds.

A chunk of seeds is played by :func:`_play_chunk` (in this process, a worker of a process
pool, or a Ray task: :mod:`crowdnav_parallel`) and saved, atomically, as an
npz file of plain arrays (:func:`~crowdnav_env.datasets.work._save_chunk`);
:mod:`~crowdnav_env.datasets.chunks` runs the missing chunks of a generation.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.agents.demonstrators import _import_factory
from crowdnav_env.datasets.work import _save_chunk
from crowdnav_env.detection import crowdnav_of
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.sim.world import COLLISION_NAMES

#: ``infos/collision`` codes.
COLLISION_CODES: dict[str | None, int] = {name: code for code, name in COLLISION_NAMES.items()}


def _factory_name(factory: Any) -> str:
    if isinstance(factory, str):
        return factory
    return f"{getattr(factory, '__module__', '?')}:{getattr(factory, '__qualname__', factory)}"


# ------------------------------------------------------------------------ the worker
_WORKER_CACHE: dict[str, tuple[gym.Env, Any]] = {}


def _worker_setup(env_id: str, env_kwargs: dict, factory: Any, policy_kwargs: dict):
    key = json.dumps([env_id, env_kwargs, _factory_name(factory), policy_kwargs], sort_keys=True)
    if key not in _WORKER_CACHE:
        # The ids are registered: importing this module imported crowdnav_env first.
        make = _import_factory(factory) if isinstance(factory, str) else factory
        _WORKER_CACHE.clear()
        _WORKER_CACHE[key] = (gym.make(env_id, **env_kwargs), make(**policy_kwargs))
    return _WORKER_CACHE[key]


def _stack(items: list) -> Any:
    if isinstance(items[0], Mapping):
        return {k: _stack([it[k] for it in items]) for k in items[0]}
    return np.stack(items)


def record_episode(env: gym.Env, demonstrator: Any, scenario_seed: int) -> dict[str, Any]:
    """Play one episode of ``demonstrator`` on scenario ``scenario_seed``; the arrays of it.

    A CrowdNav env is reset with ``env.reset(seed=s, options={"scenario_seed": s})``; any
    other env with ``env.reset(seed=s)`` (:func:`record_generic_episode`).
    """
    if crowdnav_of(env) is None:
        return record_generic_episode(env, demonstrator, scenario_seed)
    s = int(scenario_seed)
    obs, _ = env.reset(seed=s, options={"scenario_seed": s})
    demonstrator.reset(env)
    u = unwrapped_crowdnav(env)
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    success, collision, gaps = [False], [0], [math.inf]
    positions = [u.robot_position]
    plans: list[np.ndarray] = []
    planning: list[float] = []
    while True:
        a = int(demonstrator.act(env, obs))
        path = np.asarray(demonstrator.last_path, dtype=np.float64).reshape(-1, 2)
        plans.append(path)
        planning.append(float(demonstrator.last_planning_time))
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        success.append(bool(info["is_success"]))
        collision.append(COLLISION_CODES[info["collision"]])
        gaps.append(float(info["min_human_distance"]))
        positions.append(u.robot_position)
        if terminated or truncated:
            break
    n = len(actions) + 1
    plans.append(np.zeros((0, 2)))
    planning.append(0.0)
    longest = max(1, max(len(p) for p in plans))
    plan_path = np.full((n, longest, 2), np.nan)
    for t, p in enumerate(plans):
        plan_path[t, : len(p)] = p
    return {
        "seed": s,
        "scenario": u.scenario.family,
        "observations": _stack(observations),
        "actions": np.asarray(actions, dtype=np.int64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminations": np.asarray(terms, dtype=bool),
        "truncations": np.asarray(truncs, dtype=bool),
        "infos": {
            "scenario_seed": np.full(n, s, dtype=np.int64),
            "robot_position": np.asarray(positions, dtype=np.float64),
            "is_success": np.asarray(success, dtype=bool),
            "collision": np.asarray(collision, dtype=np.int8),
            "min_human_distance": np.asarray(gaps, dtype=np.float64),
            "planning_time": np.asarray(planning, dtype=np.float64),
            "plan_length": np.asarray([len(p) for p in plans], dtype=np.int32),
            "plan_path": plan_path,
        },
        "metrics": info["episode_metrics"],
        "options": {"scenario_seed": s},
    }


def _is_scalar(value: Any) -> bool:
    return isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating))


#: Env infos not recorded from another env: the two of ours, and ``action`` (see below).
_SKIPPED_INFOS = ("seed", "planning_time", "action")


def record_generic_episode(env: gym.Env, demonstrator: Any, seed: int) -> dict[str, Any]:
    """Play one episode of ``demonstrator`` in any Gymnasium env reset with ``seed``.

    Its infos hold ``seed`` and the demonstrator's ``planning_time`` at every observation
    (0 at the last), and each of the env's own infos that is a number at every observation,
    the reset's included (e.g. highway-env's ``speed``, ``crashed``; others are dropped, and so
    is an info ``action``: the actions hold it, and highway-env's reset reports an unseeded
    random sample there, which would make two identical runs differ).
    Its metrics are the return, the length and how it ended.
    """
    s = int(seed)
    obs, info = env.reset(seed=s)
    demonstrator.reset(env)
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    planning: list[float] = []
    env_infos = [info]
    while True:
        a = int(demonstrator.act(env, obs))
        planning.append(float(demonstrator.last_planning_time))
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        env_infos.append(info)
        if terminated or truncated:
            break
    n = len(actions) + 1
    planning.append(0.0)
    infos: dict[str, np.ndarray] = {}
    for key in sorted(env_infos[0]):
        values = [i.get(key) for i in env_infos]
        if key not in _SKIPPED_INFOS and all(_is_scalar(v) for v in values):
            infos[str(key)] = np.asarray(values)
    infos["seed"] = np.full(n, s, dtype=np.int64)
    infos["planning_time"] = np.asarray(planning, dtype=np.float64)
    spec = env.spec
    return {
        "seed": s,
        "scenario": spec.id if spec is not None else type(env.unwrapped).__name__,
        "observations": _stack(observations),
        "actions": np.asarray(actions, dtype=np.int64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminations": np.asarray(terms, dtype=bool),
        "truncations": np.asarray(truncs, dtype=bool),
        "infos": infos,
        "metrics": {
            "return": float(np.sum(rewards)),
            "length": len(actions),
            "terminated": bool(terms[-1]),
            "truncated": bool(truncs[-1]),
        },
        "options": None,
    }


def _play_chunk(task: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Play the seeds ``[start, stop)`` of ``task``: the chunk (what is saved) and its
    summary (what ``on_chunk`` gets; ``pid`` is the process that played it)."""
    env, demo = _worker_setup(
        task["env_id"], task["env_kwargs"], task["factory"], task["policy_kwargs"]
    )
    started = time.perf_counter()
    episodes = [record_episode(env, demo, s) for s in range(task["start"], task["stop"])]
    chunk = {
        "config_hash": task["config_hash"],
        "start": task["start"],
        "stop": task["stop"],
        "episodes": episodes,
    }
    summary = {
        "start": task["start"],
        "stop": task["stop"],
        "episodes": len(episodes),
        "steps": sum(len(e["actions"]) for e in episodes),
        "seconds": time.perf_counter() - started,
        "pid": os.getpid(),
        "reused": False,
    }
    return chunk, summary


def _run_chunk(task: dict[str, Any]) -> dict[str, Any]:
    """Play the seeds ``[start, stop)`` and save them (atomically) to ``task["path"]``."""
    chunk, summary = _play_chunk(task)
    _save_chunk(task["path"], chunk)
    return summary
