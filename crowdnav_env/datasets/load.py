"""Finding, verifying and loading datasets back, and reading their episodes and metadata."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.datasets.layout import (
    CHECKSUM_KEY,
    HDF5_FILE,
    REGENERATE,
    DatasetIntegrityError,
    DatasetNotFoundError,
    _ids_under,
    _resolve_path,
    _validate_id,
    hdf5_sha256,
    search_roots,
)
from crowdnav_env.detection import crowdnav_of


def _describe(space: gym.Space) -> str:
    if isinstance(space, gym.spaces.Box):
        return f"Box(shape={space.shape}, dtype={space.dtype})"
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {_describe(s)}" for k, s in space.spaces.items()) + ")"
    return repr(space)


def _checked_storage(data_path: Path, where: str) -> Any:
    """Minari's storage of ``data_path``; for hdf5, one whose reading errors (a damaged file
    found while iterating) are a :class:`DatasetIntegrityError` naming the file."""
    from minari.dataset._storages.hdf5_storage import HDF5Storage
    from minari.dataset.minari_storage import MinariStorage

    from crowdnav_env.datasets.storage import CheckedHDF5Storage  # imports minari

    storage = MinariStorage.read(data_path)
    if not isinstance(storage, HDF5Storage):
        return storage
    return CheckedHDF5Storage(
        storage.data_path,
        storage.observation_space,
        storage.action_space,
        jpeg_encoding=bool(storage.metadata.get("jpeg_encoding", True)),
        label=where,
    )


#: The entry point of a CrowdNav env's spec.
CROWDNAV_ENTRY_POINT = "crowdnav_env.env:CrowdNavEnv"


def _recorded_spec(meta: dict[str, Any], where: str) -> EnvSpec | None:
    """The spec of the env the episodes were played in (Minari's ``env_spec``), or None."""
    raw = meta.get("env_spec")
    if raw is None:
        return None
    try:
        return EnvSpec.from_json(raw if isinstance(raw, str) else json.dumps(raw))
    except Exception as e:
        raise DatasetIntegrityError(
            f"{where}: the env_spec of its metadata.json is unreadable ({e}); " + REGENERATE
        ) from e


def _spec_world(spec: EnvSpec, where: str) -> CrowdNavConfig | None:
    """The CrowdNav config the recorded ``spec`` makes, None when it is another env's."""
    if spec.entry_point != CROWDNAV_ENTRY_POINT:
        return None
    kwargs = {k: v for k, v in spec.kwargs.items() if k != "render_mode"}
    try:
        return CrowdNavConfig.from_kwargs(kwargs)
    except (TypeError, ValueError) as e:
        raise DatasetIntegrityError(
            f"{where}: the CrowdNav env_spec of its metadata.json has bad options ({e}); "
            + REGENERATE
        ) from e


def _check_binding(data_path: Path, meta: dict[str, Any], where: str) -> None:
    """``DatasetIntegrityError`` unless the metadata records the env (Minari's ``env_spec``;
    for a CrowdNav env, also the world's full ``crowdnav.env_config``, agreeing with it) and
    the checksum of the hdf5 file, which matches the file."""
    spec = _recorded_spec(meta, where)
    if spec is None:
        raise DatasetIntegrityError(
            f"{where} records no env (its metadata.json has no env_spec), so nothing ties its "
            "episodes to an env; " + REGENERATE
        )
    crowdnav = meta.get("crowdnav")
    crowdnav = crowdnav if isinstance(crowdnav, dict) else {}
    world = _spec_world(spec, where)
    if world is not None:
        recorded = crowdnav.get("env_config")
        if not isinstance(recorded, dict):
            raise DatasetIntegrityError(
                f"{where} records no CrowdNav world (its metadata.json has no "
                "crowdnav.env_config), so nothing ties its episodes to an env; " + REGENERATE
            )
        diff = world.world_differences(recorded)
        if diff:
            lines = ", ".join(f"{k}: {a!r} vs {b!r}" for k, (a, b) in diff.items())
            raise DatasetIntegrityError(
                f"{where}: the crowdnav.env_config of its metadata.json contradicts its env_spec "
                f"({lines}); " + REGENERATE
            )
    recorded_sum = crowdnav.get(CHECKSUM_KEY)
    if recorded_sum is None:
        raise DatasetIntegrityError(
            f"{where} records no checksum of {HDF5_FILE} (crowdnav.{CHECKSUM_KEY} in its "
            "metadata.json), so its episodes cannot be tied to its metadata; regenerate it, or, "
            "if you trust the file, record one with "
            "crowdnav_env.datasets.record_checksum(data_path) or pass verify='none'"
        )
    actual = hdf5_sha256(data_path)
    if actual != recorded_sum:
        raise DatasetIntegrityError(
            f"{where}: {data_path / HDF5_FILE} (sha256 {actual[:16]}...) is not the file its "
            f"metadata.json was written for (sha256 {str(recorded_sum)[:16]}...): it was replaced "
            "or is corrupt; " + REGENERATE
        )


def _open_dataset(data_path: Path, label: str, verify: str = "quick") -> Any:
    """A ``MinariDataset`` of ``data_path``, ``ValueError`` when corrupt or incomplete.

    ``verify``: ``"none"``, ``"quick"`` (:func:`_check_binding`: the metadata records the env
    and the hdf5 file's checksum, which matches; the file holds every episode, and its first
    and last episodes decode with the declared shapes) or ``"full"`` (every episode decodes).
    """
    import h5py
    from minari import MinariDataset

    if verify not in ("none", "quick", "full"):
        raise ValueError(f"verify must be 'none', 'quick' or 'full', got {verify!r}")
    where = f"demonstration dataset {label!r} at {data_path}"
    try:
        dataset = MinariDataset(_checked_storage(data_path, where))
    except Exception as e:
        raise DatasetIntegrityError(
            f"{where} is unreadable (corrupt or incomplete metadata): {e}"
        ) from e
    if verify == "none":
        return dataset
    _check_binding(data_path, dataset.storage.metadata, where)
    try:
        n = dataset.total_episodes
        with h5py.File(data_path / HDF5_FILE, "r") as f:
            stored = sum(1 for k in f if k.startswith("episode_"))
        if stored != n:
            raise ValueError(f"the hdf5 file holds {stored} episodes, the metadata says {n}")
        indices = range(n) if verify == "full" else sorted({0, n - 1} if n else set())
        obs_space = dataset.observation_space
        for ep in dataset.iterate_episodes(list(indices)):
            steps = len(ep.actions)
            for name, arr in (("rewards", ep.rewards), ("terminations", ep.terminations)):
                if len(arr) != steps:
                    raise ValueError(f"episode {ep.id}: {len(arr)} {name} for {steps} actions")
            if isinstance(obs_space, gym.spaces.Box):
                obs = np.asarray(ep.observations)
                if obs.shape != (steps + 1, *obs_space.shape) or obs.dtype != obs_space.dtype:
                    raise ValueError(
                        f"episode {ep.id}: observations {obs.shape} {obs.dtype}, expected "
                        f"{(steps + 1, *obs_space.shape)} {obs_space.dtype}"
                    )
    except DatasetIntegrityError:
        raise
    except Exception as e:
        raise DatasetIntegrityError(
            f"{where} is corrupt or unreadable: {type(e).__name__}: {e}"
        ) from e
    return dataset


def _check_env(dataset: Any, env: Any, label: str) -> None:
    """``ValueError`` unless ``env``'s spaces equal the dataset's and, for a CrowdNav env, the
    dataset's recorded env spec is a CrowdNav world with the env's
    :data:`~crowdnav_env.config.WORLD_FIELDS` (a free metadata field cannot skip this)."""
    for what in ("observation", "action"):
        ours, theirs = getattr(dataset, f"{what}_space"), getattr(env, f"{what}_space")
        if ours != theirs:
            same_shape = _describe(ours) == _describe(theirs)
            raise ValueError(
                f"demonstration dataset {label!r} does not match the env: its {what} space "
                f"is {_describe(ours)}, the env's is {_describe(theirs)}"
                + (" (same shape, different bounds)" if same_shape else "")
                + "; make the env with the dataset's options "
                "(dataset.recover_environment() or dataset_info(dataset)['env_kwargs'])"
            )
    base = crowdnav_of(env)
    if base is None:
        return
    where = f"demonstration dataset {label!r}"
    spec = _recorded_spec(dataset.storage.metadata, where)
    world = None if spec is None else _spec_world(spec, where)
    if spec is None or world is None:
        recorded_env = "an unrecorded env" if spec is None else f"{spec.id} ({spec.entry_point})"
        raise ValueError(
            f"{where} was recorded in {recorded_env}, not in a CrowdNav world, and the env is "
            "CrowdNav; load it with the env it was recorded in (dataset.recover_environment())"
        )
    diff = base.config.world_differences(dataclasses.asdict(world))
    if diff:
        lines = ", ".join(f"{k}: dataset {a!r} vs env {b!r}" for k, (a, b) in diff.items())
        raise ValueError(
            f"{where} was recorded in another world than the env ({lines}); make the env with "
            f"the dataset's options: gym.make({spec.id!r}, **{spec.kwargs!r})"
        )


def _is_path(id_or_path: str | os.PathLike) -> bool:
    """Whether ``load_demonstrations`` takes its argument as a path (see its docstring)."""
    if isinstance(id_or_path, os.PathLike):
        return True
    if not isinstance(id_or_path, str):
        return False
    if os.path.isabs(id_or_path) or id_or_path.startswith(("./", "../", "~")):
        return True
    if id_or_path in (".", ".."):
        return True
    try:
        _validate_id(id_or_path)
    except ValueError:
        return True  # not an id: a path (an error naming it when nothing is there)
    return False


def load_demonstrations(
    id_or_path: str | os.PathLike, env: gym.Env | None = None, verify: str = "quick"
) -> Any:
    """The demonstration dataset (a ``minari.MinariDataset``) of an id or a folder.

    A string of the id grammar (``namespace/name-vN``, e.g. ``"crowdnav/room/rrtstar-v0"``)
    is an id, looked up under the shipped ``demos/`` first (``crowdnav_env/demos``, package
    data), then under Minari's datasets path (``MINARI_DATASETS_PATH``), never under the
    current folder. A path is a
    ``pathlib.Path`` (any ``os.PathLike``), or a string that is absolute, starts with ``./``,
    ``../`` or ``~``, or is not of the id grammar (``"out/mydata"``); it is opened directly:
    the dataset folder, its ``data/`` folder, or a file in it. So a folder of the current
    directory named like an id loads as ``"./crowdnav/room/rrtstar-v0"`` only.

    :param env: when given, its observation and action spaces must equal the dataset's and,
        for a CrowdNav env, its world (the config's ``WORLD_FIELDS``: scenario, people,
        robot, lattice, sensing) the one the dataset records.
    :param verify: ``"quick"`` (default: the metadata records the env config and the sha256
        of the hdf5 file, which must match the file; the file opens and its first and last
        episodes decode), ``"full"`` (every episode decodes), or ``"none"`` (no check of the
        files: the opt-out for a dataset you trust). A dataset recording no checksum (made
        before they were recorded) loads with a warning.
    :raises DatasetNotFoundError: (a ``FileNotFoundError``) no such dataset (the message
        lists where it looked and the ids found there, and the ``./`` form of an id that names
        a folder here).
    :raises DatasetIntegrityError: (a ``ValueError``) the dataset is corrupt or unreadable, its
        hdf5 file is not the one its metadata was written for, or it records no env config;
        reading a damaged episode later raises it too.
    :raises ValueError: its spaces or world differ from ``env``'s.
    """
    data_path: Path | None  # None until an id is found
    if _is_path(id_or_path):
        path = Path(os.fspath(id_or_path)).expanduser()
        if not path.exists():
            raise DatasetNotFoundError(
                f"no demonstration dataset at {id_or_path!r}: no such file or folder (an id "
                "is 'namespace/name-vN', e.g. 'crowdnav/room/rrtstar-v0')"
            )
        data_path = _resolve_path(path.resolve())
        label = str(id_or_path)
    elif isinstance(id_or_path, str):
        label = id_or_path
        data_path = None
        roots = search_roots()
        for root in roots:
            if (root / id_or_path / "data").is_dir():
                data_path = root / id_or_path / "data"
                break
        if data_path is None:
            lines = []
            for root in roots:
                ids = _ids_under(root)
                lines.append(f"{root}: {', '.join(ids) if ids else '(no datasets)'}")
            local = f" (for the folder {id_or_path!r} here, pass './{id_or_path}')"
            raise DatasetNotFoundError(
                f"no demonstration dataset {id_or_path!r}"
                + (local if os.path.exists(id_or_path) else "")
                + ". Looked in (ids found): "
                + "; ".join(lines)
                + ". Generate one with `crowdnav demos generate` or pass a dataset folder."
            )
    else:
        raise TypeError(f"id_or_path must be a dataset id or a path, got {id_or_path!r}")

    dataset = _open_dataset(data_path, label, verify=verify)
    if env is not None:
        _check_env(dataset, env, label)
    return dataset


def list_demonstrations(extra_roots: Sequence[str | os.PathLike] = ()) -> dict[str, dict[str, Any]]:
    """Datasets found under ``demos/``, Minari's path and ``extra_roots``: id -> summary
    (``path``, ``root``, ``episodes``, ``steps``, ``algorithm``; ``error`` when unreadable) of
    the copy loading by id picks (the first root's), with ``hidden``: the summaries of the
    same id in later roots (reachable only by path), else an empty list."""
    out: dict[str, dict[str, Any]] = {}
    for root in [*search_roots(), *(Path(r).resolve() for r in extra_roots)]:
        for dataset_id in _ids_under(root):
            entry = _summary(root, dataset_id)
            if dataset_id in out:
                if entry["path"] != out[dataset_id]["path"]:
                    out[dataset_id]["hidden"].append(entry)
            else:
                out[dataset_id] = {**entry, "hidden": []}
    return out


def _summary(root: Path, dataset_id: str) -> dict[str, Any]:
    entry: dict[str, Any] = {"path": str(root / dataset_id), "root": str(root)}
    try:
        meta = json.loads((root / dataset_id / "data" / "metadata.json").read_text())
        entry.update(
            episodes=int(meta["total_episodes"]),
            steps=int(meta["total_steps"]),
            algorithm=meta.get("algorithm_name"),
        )
    except Exception as e:
        entry.update(episodes=None, steps=None, algorithm=None, error=str(e))
    return entry


# ------------------------------------------------------------------ reading episodes
def episode_plans(episode: Any) -> list[np.ndarray]:
    """The expert's plans of an episode (``EpisodeData``), unpadded: ``T + 1`` arrays
    (n_t, 2); plan ``t`` was made at observation ``t`` (the last one is empty)."""
    infos = episode.infos
    paths, lengths = infos["plan_path"], infos["plan_length"]
    return [np.asarray(paths[t, : int(n)]) for t, n in enumerate(lengths)]


def episode_seed(episode: Any) -> int:
    """The scenario seed of an episode (``EpisodeData``; the ``env.reset`` seed of another
    env's dataset)."""
    infos = episode.infos
    return int(infos["scenario_seed" if "scenario_seed" in infos else "seed"][0])


def dataset_info(dataset: Any) -> dict[str, Any]:
    """The ``crowdnav`` metadata of a dataset (demonstrator, env config, seeds, version...)."""
    return dict(dataset.storage.metadata.get("crowdnav", {}))
