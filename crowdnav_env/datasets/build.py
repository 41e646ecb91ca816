"""Assembling a generation's Minari dataset in its work folder, then moving it into place.

The recorded episodes become Minari episode buffers, written with
``minari.create_dataset_from_buffers`` along with the ``crowdnav`` metadata; the hdf5 file is
then compressed, its sha256 recorded in the metadata (:func:`record_checksum`: loading checks
it), and the finished dataset replaces ``<root>/<id>`` with ``os.replace``.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import shutil
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym

from crowdnav_env._version import __version__
from crowdnav_env.datasets.layout import (
    CHECKSUM_KEY,
    FORMAT_VERSION,
    _minari_path,
    _write_namespace_files,
    git_commit,
    hdf5_sha256,
)
from crowdnav_env.datasets.recording import COLLISION_CODES, _factory_name
from crowdnav_env.datasets.request import _jsonable, _Request
from crowdnav_env.datasets.scores import reference_scores

#: The datasets' Minari ``author``.
AUTHOR = "crowdnav-seqgail (crowdnav_env.datasets.generate_demonstrations)"


def _episode_buffers(records: list[dict]) -> list[Any]:
    """Minari ``EpisodeBuffer`` objects of the recorded episodes."""
    from minari.data_collector import EpisodeBuffer

    return [
        EpisodeBuffer(
            seed=r["seed"],
            options=r.get("options", {"scenario_seed": r["seed"]}),
            observations=r["observations"],
            actions=r["actions"],
            rewards=r["rewards"],
            terminations=r["terminations"],
            truncations=r["truncations"],
            infos=r["infos"],
        )
        for r in records
    ]


def _arguments(req: _Request) -> dict[str, Any]:
    """The generation's arguments, as recorded in the metadata."""
    return {
        "env_id": None if req.crowdnav else req.env_id,
        "scenario": req.scenario,
        "episodes": req.episodes,
        "workers": req.workers,
        "out": str(req.out) if req.out is not None else None,
        "dataset_id": req.dataset_id,
        "policy": req.policy,
        "n_humans": req.n_humans,
        "env_options": req.env_options,
        "seed_start": req.seed_start,
        "policy_kwargs": req.policy_kwargs,
        "overwrite": req.overwrite,
        "chunk_size": req.chunk_size,
        "backend": req.backend,
    }


def _crowdnav_metadata(
    req: _Request,
    env_id: str,
    env_kwargs: dict[str, Any],
    env: gym.Env,
    demo: Any,
    commit: str | None,
    config_hash: str,
    play_seconds: float,
) -> dict[str, Any]:
    """The dataset's ``crowdnav`` metadata (not yet JSON-safe). ``domain`` is ``"crowdnav"``
    (with the world's ``env_config``) or ``"gymnasium"`` (another env: its ``env_spec``)."""
    world: dict[str, Any]
    if req.crowdnav:
        unwrapped: Any = env.unwrapped
        world = {
            "domain": "crowdnav",
            "env_config": dataclasses.asdict(unwrapped.config),
            "horizon": unwrapped.horizon,
        }
    else:
        spec = env.spec
        world = {
            "domain": "gymnasium",
            "env_spec": json.loads(spec.to_json()) if spec is not None else None,
            "horizon": spec.max_episode_steps if spec is not None else None,
        }
    meta = {
        "format_version": FORMAT_VERSION,
        "scenario": req.scenario,
        "n_humans": req.n_humans,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        **world,
        "demonstrator": {
            "name": demo.name,
            "registered_as": req.policy,
            "factory": _factory_name(req.factory),
            "kwargs": req.policy_kwargs,
            "metadata": demo.metadata,
        },
        "seed_split": "train",
        "seeds": {"start": req.seed_start, "stop": req.seed_start + req.episodes},
        "crowdnav_version": __version__,
        "git_commit": commit,
        "command": req.command,
        "arguments": _arguments(req),
        "config_hash": config_hash,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(),
        "play_seconds": play_seconds,
    }
    if req.crowdnav:
        meta["collision_codes"] = {str(code): name for name, code in COLLISION_CODES.items()}
        meta["plan_storage"] = (
            "infos/plan_path (T+1, L, 2) NaN-padded to the episode's longest "
            "plan, infos/plan_length (T+1,); plan t was made at observation t "
            "(none at t = T); crowdnav_env.datasets.episode_plans unpads"
        )
    return meta


def _build_dataset(
    work: Path,
    req: _Request,
    env_id: str,
    env_kwargs: dict[str, Any],
    env: gym.Env,
    demo: Any,
    records: list[dict],
    config_hash: str,
    play_seconds: float,
) -> Path:
    """Write the Minari dataset of ``records`` under ``<work>/build``; its folder there."""
    import minari

    buffers = _episode_buffers(records)
    scores = reference_scores(env, records)  # the random policy's episodes, then the expert's
    commit = git_commit()
    build = work / "build"
    with _minari_path(build), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is set to None.*", category=UserWarning)
        warnings.filterwarnings("ignore", message="env_spec is None", category=UserWarning)
        dataset = minari.create_dataset_from_buffers(
            req.dataset_id,
            buffers,
            env=env,
            algorithm_name=demo.name,
            code_permalink=f"crowdnav_env {__version__}" + (f" (git {commit})" if commit else ""),
            description=(
                f"{len(buffers)} episodes of the {demo.name!r} demonstrator on "
                + (
                    f"the {req.scenario!r} scenario family with {req.n_humans} people, "
                    "training scenario "
                    if req.crowdnav
                    else f"{env_id}{f' {env_kwargs}' if env_kwargs else ''}, training reset "
                )
                + f"seeds {req.seed_start}..{req.seed_start + req.episodes - 1}, generated by "
                "crowdnav_env.datasets.generate_demonstrations."
            ),
            requirements=[f"crowdnav-seqgail=={__version__}"],
            author=AUTHOR,
            **scores,
            data_format="hdf5",
            jpeg_encoding=False,
        )
        dataset.storage.update_episode_metadata(
            [
                {"scenario": r["scenario"], "metrics": json.dumps(_jsonable(r["metrics"]))}
                for r in records
            ]
        )
        meta = _crowdnav_metadata(
            req, env_id, env_kwargs, env, demo, commit, config_hash, play_seconds
        )
        dataset.storage.update_metadata({"crowdnav": _jsonable(meta)})
    return build / req.dataset_id


def compress_hdf5(path: Path, level: int = 4) -> None:
    """Rewrite an hdf5 file with gzip + shuffle on every array of more than 64 values (about
    2.4x smaller for CrowdNav demonstrations; h5py and Minari read it transparently). The
    rewrite goes to a temporary file that replaces the original only when complete."""
    import h5py

    tmp = path.with_suffix(".compressing")

    def copy(src: Any, dst: Any) -> None:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        for name, obj in src.items():
            if isinstance(obj, h5py.Group):
                copy(obj, dst.create_group(name))
                continue
            opts = {"compression": "gzip", "compression_opts": level, "shuffle": True}
            d = dst.create_dataset(name, data=obj[()], **(opts if obj.size > 64 else {}))
            for key, value in obj.attrs.items():
                d.attrs[key] = value

    with h5py.File(path, "r") as src, h5py.File(tmp, "w") as dst:
        copy(src, dst)
    os.replace(tmp, path)


def record_checksum(data_path: str | os.PathLike) -> str:
    """Record the sha256 of a dataset's hdf5 file in its ``metadata.json`` (``crowdnav``
    section), which loading checks; the checksum. ``data_path``: the dataset's ``data/`` folder.

    Generation calls it once the hdf5 file is final. Call it yourself only on a file you trust
    (it binds the file, whatever it holds, to the metadata): e.g. to add the checksum to a
    dataset made before checksums were recorded."""
    data = Path(data_path)
    meta_file = data / "metadata.json"
    meta = json.loads(meta_file.read_text())
    digest = hdf5_sha256(data)
    meta.setdefault("crowdnav", {})[CHECKSUM_KEY] = digest
    tmp = meta_file.with_name(meta_file.name + ".tmp")
    tmp.write_text(json.dumps(meta))
    os.replace(tmp, meta_file)
    return digest


def _install(built: Path, root: Path, dataset_id: str, work: Path) -> Path:
    """Move the built dataset to ``<root>/<dataset_id>`` (replacing an existing one), write
    Minari's namespace files and delete the work folder; the dataset's folder."""
    final = root / dataset_id
    final.parent.mkdir(parents=True, exist_ok=True)
    if final.exists():  # overwrite=True (checked before generating)
        trash = work / f"trash-{os.getpid()}"
        os.replace(final, trash)
    os.replace(built, final)
    _write_namespace_files(root, dataset_id)
    shutil.rmtree(work, ignore_errors=True)
    return final
