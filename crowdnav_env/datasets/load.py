"""Finding, verifying and loading datasets back, and reading their episodes and metadata."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.datasets.layout import _ids_under, _resolve_path, _validate_id, search_roots


def _describe(space: gym.Space) -> str:
    if isinstance(space, gym.spaces.Box):
        return f"Box(shape={space.shape}, dtype={space.dtype})"
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {_describe(s)}" for k, s in space.spaces.items()) + ")"
    return repr(space)


def _open_dataset(data_path: Path, label: str, verify: str = "quick") -> Any:
    """A ``MinariDataset`` of ``data_path``, ``ValueError`` when corrupt or incomplete.

    ``verify``: ``"none"``, ``"quick"`` (the hdf5 file opens, holds every episode, and its
    first and last episodes decode with the declared shapes) or ``"full"`` (every episode).
    """
    import h5py
    from minari import MinariDataset

    if verify not in ("none", "quick", "full"):
        raise ValueError(f"verify must be 'none', 'quick' or 'full', got {verify!r}")
    where = f"demonstration dataset {label!r} at {data_path}"
    try:
        dataset = MinariDataset(data_path)
    except Exception as e:
        raise ValueError(f"{where} is unreadable (corrupt or incomplete metadata): {e}") from e
    if verify == "none":
        return dataset
    try:
        n = dataset.total_episodes
        with h5py.File(data_path / "main_data.hdf5", "r") as f:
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
    except Exception as e:
        raise ValueError(f"{where} is corrupt or unreadable: {type(e).__name__}: {e}") from e
    return dataset


def load_demonstrations(
    id_or_path: str | os.PathLike, env: gym.Env | None = None, verify: str = "quick"
) -> Any:
    """The demonstration dataset (a ``minari.MinariDataset``) of an id or a folder.

    An id (``"crowdnav/room/rrtstar-v0"``) is looked up under the repository's ``demos/``
    first, then under Minari's datasets path (``MINARI_DATASETS_PATH``); an existing path
    (a ``Path``, or a string naming an existing file or folder) is opened directly: the
    dataset folder, its ``data/`` folder, or a file in it.

    :param env: when given, its observation and action spaces must equal the dataset's.
    :param verify: ``"quick"`` (default: the hdf5 file opens and its first and last
        episodes decode), ``"full"`` (every episode), or ``"none"``.
    :raises FileNotFoundError: no such dataset (the message lists where it looked and the
        ids found there).
    :raises ValueError: the dataset is corrupt or unreadable, or its spaces differ from env's.
    """
    data_path: Path | None  # None until an id is found
    if isinstance(id_or_path, os.PathLike) or (
        isinstance(id_or_path, str) and os.path.exists(id_or_path)
    ):
        data_path = _resolve_path(Path(id_or_path).resolve())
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
                lines.append(f"  {root}: {', '.join(ids) if ids else '(no datasets)'}")
            try:
                _validate_id(id_or_path)
                hint = ""
            except ValueError as e:
                hint = f" ({e}; or, as a path, it does not exist)"
            raise FileNotFoundError(
                f"no demonstration dataset {id_or_path!r}{hint}. Looked in (ids found):\n"
                + "\n".join(lines)
                + "\nGenerate one with `crowdnav demos generate` or pass a dataset folder."
            )
    else:
        raise TypeError(f"id_or_path must be a dataset id or a path, got {id_or_path!r}")

    dataset = _open_dataset(data_path, label, verify=verify)
    if env is not None:
        for what in ("observation", "action"):
            ours, theirs = getattr(dataset, f"{what}_space"), getattr(env, f"{what}_space")
            if ours != theirs:
                raise ValueError(
                    f"demonstration dataset {label!r} does not match the env: its {what} space "
                    f"is {_describe(ours)}, the env's is {_describe(theirs)}"
                    + (
                        " (same shape, different bounds)"
                        if _describe(ours) == _describe(theirs)
                        else ""
                    )
                    + "; make the env with the dataset's options "
                    "(dataset.recover_environment() or dataset_info(dataset)['env_kwargs'])"
                )
    return dataset


def list_demonstrations(extra_roots: Sequence[str | os.PathLike] = ()) -> dict[str, dict[str, Any]]:
    """Datasets found under ``demos/``, Minari's path and ``extra_roots``: id -> summary
    (``path``, ``episodes``, ``steps``, ``algorithm``; ``error`` when unreadable). An id
    found in several roots is listed once, from the first (the one loading picks)."""
    out: dict[str, dict[str, Any]] = {}
    for root in [*search_roots(), *(Path(r).resolve() for r in extra_roots)]:
        for dataset_id in _ids_under(root):
            if dataset_id in out:
                continue
            data = root / dataset_id / "data"
            entry: dict[str, Any] = {"path": str(root / dataset_id), "root": str(root)}
            try:
                meta = json.loads((data / "metadata.json").read_text())
                entry.update(
                    episodes=int(meta["total_episodes"]),
                    steps=int(meta["total_steps"]),
                    algorithm=meta.get("algorithm_name"),
                )
            except Exception as e:
                entry.update(episodes=None, steps=None, algorithm=None, error=str(e))
            out[dataset_id] = entry
    return out


# ------------------------------------------------------------------ reading episodes
def episode_plans(episode: Any) -> list[np.ndarray]:
    """The expert's plans of an episode (``EpisodeData``), unpadded: ``T + 1`` arrays
    (n_t, 2); plan ``t`` was made at observation ``t`` (the last one is empty)."""
    infos = episode.infos
    paths, lengths = infos["plan_path"], infos["plan_length"]
    return [np.asarray(paths[t, : int(n)]) for t, n in enumerate(lengths)]


def episode_seed(episode: Any) -> int:
    """The scenario seed of an episode (``EpisodeData``)."""
    return int(episode.infos["scenario_seed"][0])


def dataset_info(dataset: Any) -> dict[str, Any]:
    """The ``crowdnav`` metadata of a dataset (demonstrator, env config, seeds, version...)."""
    return dict(dataset.storage.metadata.get("crowdnav", {}))
