"""Generating a demonstration dataset: :func:`generate_demonstrations`, stage by stage.

Validate the request, lock and prepare the work folder (resuming chunks of the same
configuration), play the missing chunks, read them back, build and compress the Minari dataset
in the work folder, record its checksum, verify it, and move it into place.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from crowdnav_env.datasets.build import _build_dataset, _install, compress_hdf5, record_checksum
from crowdnav_env.datasets.chunks import _play_chunks
from crowdnav_env.datasets.load import _open_dataset
from crowdnav_env.datasets.request import _config, _destination, _make_env, _resolve_request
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
    ``ValueError``), reset with ``env.reset(options={"scenario_seed": s})``; in another env
    than CrowdNav (``env_id``, e.g. ``"highway-fast-v0"``), with ``env.reset(seed=s)``, the
    same seed ranges splitting its episodes (:func:`~crowdnav_env.datasets.recording.
    record_generic_episode` says what such a dataset records). Seeds are cut
    into chunks played by ``workers`` processes (or Ray tasks); finished chunks are kept under
    ``<root>/.crowdnav-work/`` so that rerunning an interrupted generation resumes it (with
    either backend). The result does not depend on ``workers`` or ``backend`` (except the
    measured ``planning_time``).

    :param scenario: scenario family (``crowdnav_env.SCENARIOS``; default ``"room"``).
    :param episodes: number of episodes (one per seed).
    :param workers: processes (1: in this process); with ``backend="ray"``, Ray tasks at once
        (None: one per CPU of the cluster).
    :param out: datasets root folder (like ``MINARI_DATASETS_PATH``); the dataset goes to
        ``<out>/<dataset_id>/``. Default: Minari's datasets path. Use ``demos`` to ship it.
    :param dataset_id: Minari id ``namespace/name-vN``; default
        ``crowdnav/<scenario>/<policy>-vN`` (``<env id without -vN>/<policy>-vN`` for
        another env, e.g. ``highway-fast/highway-idm-v0``) with the least N that no other
        datasets root
        searched by id holds (``-v0`` unless, e.g., ``demos/`` ships that id). An id that
        another searched root (``demos/``, Minari's path) holds is refused: loading by id
        would find only one of them.
    :param policy: demonstrator name (``crowdnav_env.agents.demonstrators.DEMONSTRATORS``); default
        ``"rrtstar"`` when registered, else required.
    :param n_humans: people per scenario (default 5).
    :param env_options: other ``gym.make`` options (``CrowdNavConfig`` fields; another env's
        own keyword arguments, e.g. highway-env's ``config``).
    :param seed_start: first scenario seed.
    :param progress: show a tqdm progress bar over episodes.
    :param policy_kwargs: keyword arguments of the demonstrator's factory.
    :param overwrite: replace an existing dataset with this id, and discard unfinished work
        of a different configuration (else both raise).
    :param chunk_size: episodes per chunk (default: about 20 chunks, at most 25 episodes).
    :param command: the command line to record in the metadata (the CLI passes it).
    :param on_chunk: called in this process after each chunk (finished or reused) with
        ``{"start", "stop", "episodes", "reused", ...}``; an exception raised by it stops the
        generation, keeping the finished chunks.
    :param backend: ``"local"`` (processes of this machine) or ``"ray"``: each chunk a Ray
        task of one CPU (``pip install 'crowdnav-seqgail[ray]'``), saved by this process.
    :param address: the Ray cluster to use (``"auto"``, ``host:port``; only with
        ``backend="ray"``); None starts a local one of ``workers`` CPUs.
    :param env_id: the registered env to play: None (CrowdNav, ``scenario``'s id), a CrowdNav
        id (its family and people), or another Gymnasium id with a Discrete action space;
        then ``scenario`` and ``n_humans`` must be None and ``policy`` is required (e.g.
        ``"highway-idm"``, whose import registers highway-env's ids).
    :raises DatasetExistsError: the id exists and ``overwrite`` is False, or it exists in
        another searched root.
    :raises DatasetLockedError: another live process is generating this id.
    :raises RayBackendError: ``backend="ray"`` without ray installed, or no cluster at
        ``address`` (a ``ValueError``).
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
