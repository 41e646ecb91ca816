"""Running a generation's missing chunks: in this process, in worker processes (the local
backend, :mod:`crowdnav_env.parallel.processes`) or as Ray tasks
(:mod:`~crowdnav_env.datasets.ray_chunks`), with a progress bar over the episodes.

Each chunk is played by :func:`~crowdnav_env.datasets.recording._run_chunk` (or its Ray task)
and saved atomically as it finishes, so an interrupted generation keeps its finished chunks.
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable
from typing import Any

from crowdnav_env.datasets.ray_chunks import run_chunks_on_ray
from crowdnav_env.datasets.recording import _run_chunk
from crowdnav_env.parallel.processes import mp_context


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
        if backend == "ray":
            if tasks:
                run_chunks_on_ray(tasks, workers, address, bar, on_chunk)
            return time.perf_counter() - started
        assert workers is not None  # only the Ray backend takes "all the cluster's CPUs"
        n_proc = min(workers, len(tasks))
        if n_proc > 1:
            try:
                pickle.dumps(factory)
            except Exception as e:
                raise ValueError(
                    f"demonstrator factory {factory!r} cannot be sent to worker processes "
                    f"({e}): register a module-level class or function, or use workers=1"
                ) from e
        if n_proc <= 1:
            for r in map(_run_chunk, tasks):
                bar.update(r["episodes"])
                if on_chunk is not None:
                    on_chunk(r)
        else:
            _run_parallel(tasks, n_proc, bar, on_chunk)
    finally:
        bar.close()
    return time.perf_counter() - started


def _run_parallel(tasks: list[dict], n_proc: int, bar: Any, on_chunk: Callable | None) -> None:
    """Run the chunk tasks in ``n_proc`` processes; on any error (or Ctrl-C) stop them all.

    A ``ProcessPoolExecutor``: a worker that dies raises ``BrokenProcessPool`` here instead
    of hanging. Finished chunks are on disk already (each worker writes its own).
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    executor = ProcessPoolExecutor(n_proc, mp_context=mp_context(_run_chunk.__module__))
    try:
        pending = {executor.submit(_run_chunk, t) for t in tasks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                r = future.result()
                bar.update(r["episodes"])
                if on_chunk is not None:
                    on_chunk(r)
    except BaseException:
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:  # the workers of this executor only
            p.terminate()
        for p in processes:
            p.join(timeout=5)
        raise
    executor.shutdown(wait=True)
