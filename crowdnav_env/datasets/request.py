"""A generation request: its arguments validated, where it goes, its env and configuration.

A request plays a CrowdNav scenario family (``scenario``, ``n_humans``) or any other
registered Gymnasium env (``env_id``, with the env's own ``env_options``).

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

from crowdnav_env._version import __version__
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
from crowdnav_env.registration import ENV_IDS
from crowdnav_env.scenarios import SCENARIOS
from crowdnav_env.splits import SPLITS
from crowdnav_parallel.backends import check_backend


@dataclasses.dataclass(frozen=True)
class _Request:
    """The arguments of :func:`~crowdnav_env.datasets.generate_demonstrations`, validated and
    with their defaults filled in (``out`` and ``overwrite`` as given). ``scenario`` and
    ``n_humans`` are None for another env than CrowdNav (``env_id``)."""

    scenario: str | None
    episodes: int
    workers: int | None
    out: str | os.PathLike | None
    dataset_id: str
    policy: str
    factory: Any
    policy_kwargs: dict[str, Any]
    n_humans: int | None
    env_options: dict[str, Any]
    seed_start: int
    overwrite: bool
    chunk_size: int
    command: str | None
    backend: str = "local"
    address: str | None = None
    #: The env to play: a CrowdNav id (the scenario's), or another registered Gymnasium id.
    env_id: str = "CrowdNav-v0"

    @property
    def crowdnav(self) -> bool:
        """Whether it plays a CrowdNav scenario family (else a generic Gymnasium env)."""
        return self.scenario is not None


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


def _resolve_env(
    scenario: str | None, n_humans: int | None, env_id: str | None, env_options: dict[str, Any]
) -> tuple[str | None, int | None, str]:
    """(scenario, people, env id) of a request: a CrowdNav family (``scenario``, default
    ``"room"``, ``n_humans``, default 5), a CrowdNav id (its registered family and people), or
    another registered Gymnasium id (scenario and people None). ``ValueError`` otherwise."""
    if env_id is not None and env_id not in ENV_IDS:
        if scenario is not None or n_humans is not None:
            raise ValueError(
                f"scenario and n_humans are CrowdNav's; {env_id!r} is another env: pass its "
                "own options in env_options"
            )
        try:
            gym.spec(env_id)
        except gym.error.Error as e:
            raise ValueError(
                f"unknown env id {env_id!r} ({e}); register it (import its package) first"
            ) from None
        return None, None, env_id
    if env_id is not None:
        registered = ENV_IDS[env_id]
        for name, given in (("scenario", scenario), ("n_humans", n_humans)):
            if given is not None and given != registered[name]:
                raise ValueError(
                    f"{env_id} is {name}={registered[name]!r}, not {given!r}: give one of them"
                )
        scenario, n_humans = registered["scenario"], registered["n_humans"]
    scenario = "room" if scenario is None else scenario
    n_humans = 5 if n_humans is None else n_humans
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {sorted(SCENARIOS)}")
    clash = sorted({"scenario", "n_humans"} & set(env_options))
    if clash:
        raise ValueError(f"pass {clash} as arguments, not in env_options")
    return scenario, n_humans, env_id or _env_id_for(scenario)


def _resolve_request(
    scenario: str | None,
    episodes: int,
    workers: int | None,
    out: str | os.PathLike | None,
    dataset_id: str | None,
    policy: str | None,
    n_humans: int | None,
    env_options: Mapping[str, Any] | None,
    seed_start: int,
    policy_kwargs: Mapping[str, Any] | None,
    overwrite: bool,
    chunk_size: int | None,
    command: str | None,
    backend: str = "local",
    address: str | None = None,
    env_id: str | None = None,
) -> _Request:
    """Validate the arguments of a generation (``ValueError``) and fill in the defaults."""
    env_options = dict(env_options or {})
    if env_id is not None and policy is None and env_id not in ENV_IDS:
        raise ValueError(
            f"choose the demonstrator for {env_id!r} (policy=...; registered: "
            f"{sorted(DEMONSTRATORS)})"
        )
    check_backend(backend, address)
    episodes, workers, seed_start = _check_numbers(episodes, workers, seed_start, backend)
    # The demonstrator first: importing its factory may register the env id (highway-env's).
    policy, factory = _resolve_policy(policy)
    scenario, n_humans, env_id = _resolve_env(scenario, n_humans, env_id, env_options)
    policy_kwargs = dict(policy_kwargs or {})
    chunk_size = _default_chunk_size(episodes) if chunk_size is None else int(chunk_size)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if dataset_id is None:
        dataset_id = _free_default_id(scenario or _env_name(env_id), policy, out, scenario is None)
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
        env_id=env_id,
    )


def _env_name(env_id: str) -> str:
    """An env id without its version (``"highway-fast-v0"`` -> ``"highway-fast"``), and
    any ``module:`` prefix or namespace slash dropped."""
    name = env_id.rpartition(":")[2].replace("/", "-")
    base, sep, version = name.rpartition("-v")
    return base if sep and version.isdigit() else name


def _root_of(out: str | os.PathLike | None) -> Path:
    return Path(out).resolve() if out is not None else minari_root()


def _copies_elsewhere(root: Path, dataset_id: str) -> list[Path]:
    """The datasets of ``dataset_id`` in the search roots (``demos/``, Minari's path) other
    than ``root``: loading by id would find one of two datasets of one id."""
    return [r / dataset_id for r in search_roots() if r != root and (r / dataset_id).is_dir()]


def _free_default_id(
    name: str, policy: str, out: str | os.PathLike | None, generic: bool = False
) -> str:
    """``crowdnav/<scenario>/<policy>-vN`` (``<env name>/<policy>-vN`` for another env than
    CrowdNav) with the least N whose id no other search root holds (``-v0`` unless e.g. a
    shipped dataset of ``demos/`` has it)."""

    def of(version: int) -> str:
        if generic:
            return f"{name}/{policy}-v{version}"
        return default_dataset_id(name, policy, version)

    root = _root_of(out)
    version = 0
    while _copies_elsewhere(root, of(version)):
        version += 1
    return of(version)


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
    env_id = req.env_id
    if req.crowdnav:
        assert req.n_humans is not None
        env_kwargs = {"scenario": req.scenario, "n_humans": int(req.n_humans), **req.env_options}
    else:
        env_kwargs = dict(req.env_options)
    try:
        env = gym.make(env_id, **env_kwargs)  # validates the options
    except (TypeError, gym.error.Error) as e:
        raise ValueError(f"bad env_options for {env_id}: {e}") from e
    demo = make_demonstrator(req.policy, **req.policy_kwargs)
    return env_id, env_kwargs, env, demo


def _config(
    req: _Request, env_id: str, env_kwargs: dict[str, Any], demo: Any
) -> tuple[dict[str, Any], str]:
    """The configuration the recorded episodes depend on (JSON-safe), and its hash."""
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
