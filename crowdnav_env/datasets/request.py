"""A generation request: its arguments validated, where it goes, its env and configuration.

The configuration (everything the recorded episodes depend on) is hashed; the hash ties the
finished chunks of the work folder to it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.agents.demonstrators import (
    DEMONSTRATORS,
    default_demonstrator,
    get_demonstrator_factory,
    make_demonstrator,
)
from crowdnav_env.datasets.layout import (
    FORMAT_VERSION,
    DatasetExistsError,
    _validate_id,
    default_dataset_id,
    minari_root,
    search_roots,
)
from crowdnav_env.datasets.recording import _factory_name
from crowdnav_env.datasets.work import _default_chunk_size
from crowdnav_env.splits import SPLITS


@dataclasses.dataclass(frozen=True)
class _Request:
    """The arguments of :func:`~crowdnav_env.datasets.generate_demonstrations`, validated and
    with their defaults filled in (``out``, ``n_humans`` and ``overwrite`` as given)."""

    scenario: str
    episodes: int
    workers: int | None
    out: str | os.PathLike | None
    dataset_id: str
    policy: str
    factory: Any
    policy_kwargs: dict[str, Any]
    n_humans: int
    env_options: dict[str, Any]
    seed_start: int
    overwrite: bool
    chunk_size: int
    command: str | None
    backend: str = "local"
    address: str | None = None


def _jsonable(x: Any) -> Any:
    """JSON-safe copy: numpy -> lists/scalars, tuples -> lists, non-finite floats -> str."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else str(f)
    if x is None or isinstance(x, str):
        return x
    return repr(x)


def _env_id_for(scenario: str) -> str:
    from crowdnav_env import ENV_IDS

    for env_id, kwargs in ENV_IDS.items():
        if kwargs.get("scenario") == scenario:
            return env_id
    return "CrowdNav-v0"


def _check_numbers(
    episodes: Any, workers: Any, seed_start: Any, backend: str = "local"
) -> tuple[int, int | None, int]:
    """``episodes``, ``workers`` (None: the Ray cluster's CPUs, with ``backend="ray"`` only)
    and ``seed_start`` as ints; ``ValueError`` unless the seeds lie in the training split."""
    checked = [("episodes", episodes, 1)]
    if workers is not None or backend != "ray":
        checked.append(("workers", workers, 1))
    for name, value, lo in checked:
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < lo:
            raise ValueError(f"{name} must be an int >= {lo}, got {value!r}")
    episodes = int(episodes)
    workers = None if workers is None else int(workers)
    train = SPLITS["train"]
    if not isinstance(seed_start, (int, np.integer)) or isinstance(seed_start, bool):
        raise ValueError(f"seed_start must be an int, got {seed_start!r}")
    seed_start = int(seed_start)
    if seed_start < train.start or seed_start + episodes > train.stop:
        raise ValueError(
            f"seeds {seed_start}..{seed_start + episodes - 1} leave the training split "
            f"{train.start}..{train.stop - 1}: demonstrations never use validation or test seeds"
        )
    return episodes, workers, seed_start


def _resolve_policy(policy: str | None) -> tuple[str, Any]:
    """The demonstrator's name (the default one for None) and its factory."""
    if policy is None:
        policy = default_demonstrator()
        if policy is None:
            raise ValueError(
                "no default demonstrator ('rrtstar' is not registered): choose one of "
                f"{sorted(DEMONSTRATORS)}"
            )
    return policy, get_demonstrator_factory(policy)  # ValueError for an unknown name


def _resolve_request(
    scenario: str,
    episodes: int,
    workers: int | None,
    out: str | os.PathLike | None,
    dataset_id: str | None,
    policy: str | None,
    n_humans: int,
    env_options: Mapping[str, Any] | None,
    seed_start: int,
    policy_kwargs: Mapping[str, Any] | None,
    overwrite: bool,
    chunk_size: int | None,
    command: str | None,
    backend: str = "local",
    address: str | None = None,
) -> _Request:
    """Validate the arguments of a generation (``ValueError``) and fill in the defaults."""
    from crowdnav_env import SCENARIOS
    from crowdnav_env.cluster import check_backend

    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {sorted(SCENARIOS)}")
    check_backend(backend, address)
    episodes, workers, seed_start = _check_numbers(episodes, workers, seed_start, backend)
    policy, factory = _resolve_policy(policy)
    policy_kwargs = dict(policy_kwargs or {})
    env_options = dict(env_options or {})
    clash = sorted({"scenario", "n_humans"} & set(env_options))
    if clash:
        raise ValueError(f"pass {clash} as arguments, not in env_options")
    chunk_size = _default_chunk_size(episodes) if chunk_size is None else int(chunk_size)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if dataset_id is None:
        dataset_id = _free_default_id(scenario, policy, out)
    _validate_id(dataset_id)
    return _Request(
        scenario=scenario,
        episodes=episodes,
        workers=workers,
        out=out,
        dataset_id=dataset_id,
        policy=policy,
        factory=factory,
        policy_kwargs=policy_kwargs,
        n_humans=n_humans,
        env_options=env_options,
        seed_start=seed_start,
        overwrite=overwrite,
        chunk_size=chunk_size,
        command=command,
        backend=backend,
        address=address,
    )


def _root_of(out: str | os.PathLike | None) -> Path:
    return Path(out).resolve() if out is not None else minari_root()


def _copies_elsewhere(root: Path, dataset_id: str) -> list[Path]:
    """The datasets of ``dataset_id`` in the search roots (``demos/``, Minari's path) other
    than ``root``: loading by id would find one of two datasets of one id."""
    return [r / dataset_id for r in search_roots() if r != root and (r / dataset_id).is_dir()]


def _free_default_id(scenario: str, policy: str, out: str | os.PathLike | None) -> str:
    """``crowdnav/<scenario>/<policy>-vN`` with the least N whose id no other search root holds
    (``-v0`` unless e.g. a shipped dataset of ``demos/`` has it)."""
    root = _root_of(out)
    version = 0
    while _copies_elsewhere(root, default_dataset_id(scenario, policy, version)):
        version += 1
    return default_dataset_id(scenario, policy, version)


def _destination(out: str | os.PathLike | None, dataset_id: str, overwrite: bool) -> Path:
    """The datasets root (``out``, else Minari's path); ``DatasetExistsError`` when the id
    exists there and ``overwrite`` is False, or exists in another search root (ambiguous)."""
    root = _root_of(out)
    elsewhere = _copies_elsewhere(root, dataset_id)
    if elsewhere:
        name, _, version = dataset_id.rpartition("-v")
        free = next(
            f"{name}-v{v}"
            for v in range(int(version) + 1, int(version) + 1000)
            if not _copies_elsewhere(root, f"{name}-v{v}") and not (root / f"{name}-v{v}").exists()
        )
        raise DatasetExistsError(
            f"dataset id {dataset_id!r} is already taken by {elsewhere[0]}: loading by id "
            f"searches {', '.join(map(str, search_roots()))} in turn and would find only one "
            f"of the two; choose another id, e.g. {free!r} (--id {free})"
        )
    final = root / dataset_id
    if final.exists() and not overwrite:
        raise DatasetExistsError(
            f"dataset {dataset_id!r} already exists at {final}; pass overwrite=True "
            "(--overwrite) to replace it, or choose another id / version"
        )
    return root


def _make_env(req: _Request) -> tuple[str, dict[str, Any], gym.Env, Any]:
    """The env id and options of the request, the env (validating them) and the demonstrator."""
    env_id = _env_id_for(req.scenario)
    env_kwargs = {"scenario": req.scenario, "n_humans": int(req.n_humans), **req.env_options}
    env = gym.make(env_id, **env_kwargs)  # validates the options
    demo = make_demonstrator(req.policy, **req.policy_kwargs)
    return env_id, env_kwargs, env, demo


def _config(
    req: _Request, env_id: str, env_kwargs: dict[str, Any], demo: Any
) -> tuple[dict[str, Any], str]:
    """The configuration the recorded episodes depend on (JSON-safe), and its hash."""
    from crowdnav_env import __version__

    config = _jsonable(
        {
            "format_version": FORMAT_VERSION,
            "crowdnav_version": __version__,
            "dataset_id": req.dataset_id,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "policy": req.policy,
            "factory": _factory_name(req.factory),
            "policy_kwargs": req.policy_kwargs,
            "demonstrator_metadata": demo.metadata,
            "seed_start": req.seed_start,
            "episodes": req.episodes,
            "chunk_size": req.chunk_size,
        }
    )
    config_hash = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]
    return config, config_hash
