"""Generating a demonstration dataset: :func:`generate_demonstrations`, stage by stage.

Validate the request, lock and prepare the work folder (resuming chunks of the same
configuration), play the missing chunks, read them back, build and compress the Minari dataset
in the work folder, record its checksum, verify it, and move it into place.

The seeds are cut into chunks; finished chunks are kept under ``<root>/.crowdnav-work/`` so
that rerunning an interrupted generation resumes it (with either backend). In another env than
CrowdNav (``env_id``, e.g. ``"highway-fast-v0"``) the same seed ranges split its episodes
(:func:`~crowdnav_env.datasets.recording.record_generic_episode` says what such a dataset
records). The result does not depend on ``workers`` or ``backend`` (except the measured
``planning_time``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from crowdnav_env.datasets.build import _build_dataset, _install, compress_hdf5, record_checksum
from crowdnav_env.datasets.chunks import _play_chunks
from crowdnav_env.datasets.load import _open_dataset
from crowdnav_env.datasets.request import (
    _config,
    _destination,
    _make_env,
    _Request,
    _resolve_request,
)
from crowdnav_env.datasets.work import (
    _chunks,
    _plan_chunks,
    _prepare_work,
    _read_chunks,
    _work_dir,
    _work_lock,
)


def generate_demonstrations(
    scenario: str | None = None,
    episodes: int = 100,
    workers: int | None = 1,
    out: str | os.PathLike | None = None,
    dataset_id: str | None = None,
    policy: str | None = None,
    n_humans: int | None = None,
    env_options: Mapping[str, Any] | None = None,
    seed_start: int = 0,
    progress: bool = True,
    *,
    policy_kwargs: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    chunk_size: int | None = None,
    command: str | None = None,
    on_chunk: Callable[[dict[str, Any]], None] | None = None,
    backend: str = "local",
    address: str | None = None,
    env_id: str | None = None,
) -> Path:
    """Play an expert over training seeds and write a Minari dataset; its folder.

    Episode ``i`` plays scenario seed ``seed_start + i`` (all in ``SPLITS["train"]``, else
    ``ValueError``), reset with ``options={"scenario_seed": s}`` (another env: ``seed=s``),
    in chunks that ``workers`` processes (or Ray tasks) play and that a rerun resumes (module
    docstring). The result depends on neither ``workers`` nor ``backend``.

    :param scenario: scenario family (``crowdnav_env.SCENARIOS``; default ``"room"``).
    :param episodes: number of episodes (one per seed).
    :param workers: processes (1: in this process); with ``backend="ray"``, Ray tasks at once
        (None: one per CPU of the cluster).
    :param out: datasets root folder (default: Minari's datasets path; ``demos`` ships it).
    :param dataset_id: ``namespace/name-vN`` (default ``crowdnav/<scenario>/<policy>-vN``, or
        ``<env id without -vN>/<policy>-vN``, with the least N no searched root holds); an
        id that another searched root (``demos/``, Minari's path) holds is refused.
    :param policy: demonstrator name (``crowdnav_env.agents.demonstrators.DEMONSTRATORS``);
        default ``"rrtstar"`` when registered, else required.
    :param n_humans: people per scenario (default 5).
    :param env_options: other ``gym.make`` options (``CrowdNavConfig`` fields, or another
        env's keyword arguments, e.g. highway-env's ``config``).
    :param seed_start: first scenario seed.
    :param progress: show a tqdm progress bar over episodes.
    :param policy_kwargs: keyword arguments of the demonstrator's factory.
    :param overwrite: replace an existing dataset with this id, and discard unfinished work
        of a different configuration (else both raise).
    :param chunk_size: episodes per chunk (default: about 20 chunks, at most 25 episodes).
    :param command: the command line to record in the metadata (the CLI passes it).
    :param on_chunk: called here after each chunk (finished or reused) with ``{"start",
        "stop", "episodes", "reused", ...}``; its exception stops the generation, keeping the
        finished chunks.
    :param backend: ``"local"`` or ``"ray"`` (each chunk a Ray task of one CPU, saved here).
    :param address: the Ray cluster (``"auto"``, ``host:port``; ``backend="ray"`` only); None
        starts a local one of ``workers`` CPUs.
    :param env_id: None (CrowdNav, ``scenario``'s id), a CrowdNav id, or another Gymnasium id
        with a Discrete action space (then no ``scenario`` / ``n_humans``; ``policy`` needed).
    :raises DatasetExistsError: the id exists (not ``overwrite``) or is in another root.
    :raises DatasetLockedError: another live process is generating this id.
    :raises RayBackendError: no ray installed, or no cluster at ``address`` (a ValueError).
    """
    req = _resolve_request(
        scenario,
        episodes,
        workers,
        out,
        dataset_id,
        policy,
        n_humans,
        env_options,
        seed_start,
        policy_kwargs,
        overwrite,
        chunk_size,
        command,
        backend,
        address,
        env_id,
    )
    return _generate(req, progress, on_chunk)


def _generate(req: _Request, progress: bool, on_chunk: Callable | None) -> Path:
    """The generation ``req`` asks for: the dataset's folder."""
    root = _destination(req.out, req.dataset_id, req.overwrite)
    env_id, env_kwargs, env, demo = _make_env(req)
    config, config_hash = _config(req, env_id, env_kwargs, demo)
    work = _work_dir(root, req.dataset_id)
    with _work_lock(work):
        _prepare_work(work, req.dataset_id, config, config_hash, req.overwrite)
        chunks = _chunks(req.seed_start, req.seed_start + req.episodes, req.chunk_size)
        job = {
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "factory": req.factory,
            "policy_kwargs": req.policy_kwargs,
            "config_hash": config_hash,
        }
        done, tasks = _plan_chunks(work, chunks, job)
        play_seconds = _play_chunks(
            tasks,
            done,
            req.episodes,
            req.workers,
            req.factory,
            f"demos {req.dataset_id}",
            progress,
            on_chunk,
            req.backend,
            req.address,
        )
        records = _read_chunks(work, chunks, config_hash)
        built = _build_dataset(
            work, req, env_id, env_kwargs, env, demo, records, config_hash, play_seconds
        )
        env.close()
        compress_hdf5(built / "data" / "main_data.hdf5")
        record_checksum(built / "data")  # binds the final hdf5 file to this metadata
        _open_dataset(built / "data", req.dataset_id)  # never move a bad dataset
        return _install(built, root, req.dataset_id, work)
