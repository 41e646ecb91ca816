"""Running a generation's missing chunks on a backend (:mod:`crowdnav_parallel`): in this
process, in worker processes of this machine, or as Ray tasks, with a progress bar over the
episodes.

Each chunk is saved atomically as it finishes, so an interrupted generation keeps its finished
chunks: by the worker that played it (:func:`~crowdnav_env.datasets.recording._run_chunk`) on
the local backend, by this process (the driver, which holds the work folder's lock) as each
Ray task returns it, so the cluster's nodes need no shared disk. Resume, the configuration
hash and the atomic move into place are the same on both. A Ray task whose worker process dies
is retried (:data:`TASK_RETRIES` times); chunks are pure functions of their seeds, so a
retried chunk is the same chunk.
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable
from typing import Any

from crowdnav_env.datasets.recording import _play_chunk, _run_chunk
from crowdnav_env.datasets.work import _save_chunk
from crowdnav_parallel import Backend, RayBackendError, make_backend

#: Retries of a chunk whose Ray worker process died (a node lost, a process killed).
TASK_RETRIES = 3


def _play_chunks(
    tasks: list[dict],
    done: list[tuple[int, int]],
    total: int,
    workers: int | None,
    factory: Any,
    desc: str,
    progress: bool,
    on_chunk: Callable | None,
    backend: str = "local",
    address: str | None = None,
) -> float:
    """Report the ``done`` chunks, play the ``tasks`` in up to ``workers`` processes (or Ray
    tasks, ``backend="ray"``; ``workers`` None: one per CPU of the cluster), with a progress
    bar over the ``total`` episodes; the seconds it took."""
    import tqdm

    started = time.perf_counter()
    bar = tqdm.tqdm(
        total=total,
        initial=sum(b - a for a, b in done),
        desc=desc,
        unit="ep",
        disable=not progress,
        dynamic_ncols=True,
    )
    try:
        for start, stop in done:
            if on_chunk is not None:
                on_chunk({"start": start, "stop": stop, "episodes": stop - start, "reused": True})
        if backend == "local":  # no more processes than chunks
            workers = max(1, min(workers or 1, len(tasks)))
        pool = make_backend(backend, workers, address, retries=TASK_RETRIES)
        _check_sendable(pool, factory)
        _run_on(pool, tasks, bar, on_chunk)
    finally:
        bar.close()
    return time.perf_counter() - started


def _check_sendable(pool: Backend, factory: Any) -> None:
    """``ValueError`` when worker processes of this machine cannot receive ``factory``."""
    if pool.name != "local" or pool.workers == 1:
        return
    try:
        pickle.dumps(factory)
    except Exception as e:
        raise ValueError(
            f"demonstrator factory {factory!r} cannot be sent to worker processes "
            f"({e}): register a module-level class or function, or use workers=1"
        ) from e


def _run_on(pool: Backend, tasks: list[dict], bar: Any, on_chunk: Callable | None) -> None:
    """Play the chunk ``tasks`` on ``pool``: each saved as it finishes (by its worker when
    that runs on this machine, else here), then counted on ``bar`` and given to
    ``on_chunk``."""

    def finished(task: dict[str, Any], result: Any) -> None:
        if pool.local_files:
            summary = result
        else:
            chunk, summary = result
            _save_chunk(task["path"], chunk)
        bar.update(summary["episodes"])
        if on_chunk is not None:
            on_chunk(summary)

    play = _run_chunk if pool.local_files else _play_chunk
    pool.run(play, tasks, finished, on_lost=chunk_lost)


def chunk_lost(task: dict[str, Any], error: Exception) -> Any:
    """A chunk whose Ray worker or node was lost after the retries: a
    :class:`RayBackendError` (a ``ValueError``: the CLI prints it as one line)."""
    raise RayBackendError(
        f"chunk {task['start']}..{task['stop'] - 1} failed on the Ray cluster after "
        f"{TASK_RETRIES} retries ({type(error).__name__}: {str(error).splitlines()[0]}); the "
        "finished chunks are saved: rerun the same command to resume"
    ) from error
