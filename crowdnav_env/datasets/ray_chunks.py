"""Playing a generation's chunks as Ray tasks (``backend="ray"``).

Each missing chunk is one Ray task (one CPU, one torch thread) that plays its seeds and returns
the chunk; this process (the driver, which holds the work folder's lock) saves each one as it
arrives, atomically, exactly as a local worker does. So resume, the configuration hash and the
atomic move into place are the local backend's, and the cluster's nodes need no shared disk.
A task whose worker process dies is retried by Ray (:data:`TASK_RETRIES` times); chunks are
pure functions of their seeds, so a retried chunk is the same chunk.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from crowdnav_env.datasets.recording import _play_chunk
from crowdnav_env.datasets.work import _save_chunk
from crowdnav_env.parallel.ray_backend import (
    RayBackendError,
    cluster_cpus,
    one_torch_thread,
    ray_session,
)

#: Retries of a chunk whose worker process died (a node lost, a process killed).
TASK_RETRIES = 3


def _ray_play_chunk(task: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The Ray task: one chunk played in a worker (its chunk and summary)."""
    one_torch_thread()
    return _play_chunk(task)


def _result(ray: Any, ref: Any, task: dict[str, Any]) -> Any:
    """The task's result; its own error as it is (the CLI prints a ``ValueError`` as one line),
    a lost worker or node (after the retries) as a :class:`RayBackendError`."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError:
        raise
    except ray.exceptions.RayError as e:
        raise RayBackendError(
            f"chunk {task['start']}..{task['stop'] - 1} failed on the Ray cluster after "
            f"{TASK_RETRIES} retries ({type(e).__name__}: {str(e).splitlines()[0]}); the "
            "finished chunks are saved: rerun the same command to resume"
        ) from e


def run_chunks_on_ray(
    tasks: list[dict[str, Any]],
    workers: int | None,
    address: str | None,
    bar: Any,
    on_chunk: Callable[[dict[str, Any]], None] | None,
) -> None:
    """Play ``tasks`` as Ray tasks, at most ``workers`` at once (None: one per CPU of the
    cluster), saving each chunk in this process as it finishes; on any error (or Ctrl-C) the
    running tasks are cancelled and the finished chunks stay saved.

    :param address: the cluster (``"auto"``, ``host:port``); None starts a local one of
        ``workers`` CPUs.
    """
    with ray_session(address, num_cpus=workers if address is None else None) as ray:
        limit = cluster_cpus(ray) if workers is None else workers
        play = ray.remote(num_cpus=1, max_retries=TASK_RETRIES, retry_exceptions=False)(
            _ray_play_chunk
        )
        queue = list(tasks)
        running: dict[Any, dict[str, Any]] = {}
        try:
            while queue or running:
                while queue and len(running) < limit:
                    task = queue.pop(0)
                    running[play.remote(task)] = task
                finished, _ = ray.wait(list(running), num_returns=1)
                for ref in finished:
                    task = running.pop(ref)
                    chunk, summary = _result(ray, ref, task)
                    _save_chunk(task["path"], chunk)
                    bar.update(summary["episodes"])
                    if on_chunk is not None:
                        on_chunk(summary)
        except BaseException:
            for ref in running:
                ray.cancel(ref, force=True)
            raise
