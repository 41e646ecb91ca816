"""Running the benchmark's jobs (:mod:`~seqgail_algo.benchmark.jobs`), resumably and in
parallel: in worker processes (forkserver, else spawn), or as Ray tasks (``backend="ray"``,
:mod:`~seqgail_algo.benchmark.ray_jobs`), with one torch thread each; a job starts once the
jobs it needs (the set's expert runs, SeqGAIL's BC-LSTM, FCN-RRT*'s FCN) have finished, and
finished jobs are skipped.
"""

from __future__ import annotations

import concurrent.futures as cf
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from crowdnav_env.parallel.backends import check_backend
from crowdnav_env.parallel.processes import mp_context
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.jobs import (
    Job,
    dependency_failed,
    job_spec,
    job_status,
    read_metrics,
    run_job_safely,
)
from seqgail_algo.benchmark.methods import METHODS
from seqgail_algo.benchmark.ray_jobs import run_jobs_on_ray


def _init_worker() -> None:
    torch.set_num_threads(1)


@dataclass
class RunResult:
    """What :func:`run_jobs` did."""

    ran: dict[Job, dict[str, Any]]
    skipped: list[Job]
    failed: dict[Job, str]
    wall_s: float


def run_jobs(
    jobs: Sequence[Job],
    out: Path,
    budget: Budget,
    seeds: Sequence[int],
    workers: int = 2,
    overwrite: bool = False,
    progress: bool = True,
    on_done: Callable[[Job, dict[str, Any]], None] | None = None,
    backend: str = "local",
    address: str | None = None,
    demo_sets: Sequence[str] = (),
) -> RunResult:
    """Run the unfinished ``jobs`` (``workers`` processes; 1: in this process), or each as a
    Ray task (``backend="ray"``: :mod:`~seqgail_algo.benchmark.ray_jobs`).

    :param overwrite: redo jobs finished with another budget (else ``ValueError``).
    :param address: the Ray cluster (``"auto"``, ``host:port``); None starts a local Ray
        instance of ``workers`` CPUs.
    :param demo_sets: with the Ray backend, the sets whose cached demonstrations are
        generated as Ray tasks that the sets' learners wait on (the local backend's caller
        generates them first).
    """
    check_backend(backend, address)
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    out = Path(out)
    t0 = time.perf_counter()
    todo: list[Job] = []
    skipped: list[Job] = []
    for job in jobs:
        status = job_status(job, out, budget, seeds)
        if status == "stale":
            if not overwrite:
                previous = read_metrics(job, out)
                assert previous is not None  # "stale": finished, with another budget
                raise ValueError(
                    f"{job.dir(out)} holds results of another budget "
                    f"({previous['spec']['budget']}, now "
                    f"{job_spec(job, budget, seeds)['budget']}): use another --out or --overwrite"
                )
            shutil.rmtree(job.dir(out))
            status = "todo"
        (todo if status == "todo" else skipped).append(job)
    planned = set(todo)
    # The expert's runs first (everything waits on them), then by cost including the cost
    # of the jobs waiting on this one (BC-LSTM before SeqGAIL, the FCN before FCN-RRT*).
    todo.sort(key=lambda j: (j.method != "expert", -_priority(j.method), j))
    ran: dict[Job, dict[str, Any]] = {}
    failed: dict[Job, str] = {}
    bar = _bar(len(todo), progress)

    def finish(job: Job, summary: dict[str, Any]) -> None:
        if "error" in summary:
            failed[job] = summary["error"]
            bar.write(f"FAILED {job.key}: {summary['error']}\n{summary.get('trace', '')}")
        else:
            ran[job] = summary
            bar.write(
                f"done {job.key:<32} train {summary['train_s']:6.1f} s  "
                f"eval {summary['eval_s']:6.1f} s"
            )
            if on_done is not None:
                on_done(job, summary)
        bar.update(1)

    def ready(job: Job) -> bool | None:
        """True: can start; False: wait; None: a job it needs failed."""
        for dep in job.needs():
            if dep in failed:
                return None
            if dep in planned and dep not in ran:
                return False
        return True

    queue = list(todo)
    if backend == "ray":
        try:
            run_jobs_on_ray(todo, out, budget, seeds, workers, address, finish, demo_sets)
        finally:
            bar.close()
        return RunResult(ran, skipped, failed, time.perf_counter() - t0)
    if workers == 1:
        while queue:
            # A job's dependencies are planned before it or already done: one is ready.
            job = next(j for j in queue if ready(j) is not False)
            queue.remove(job)
            ok = ready(job)
            finish(job, run_job_safely(job, out, budget, seeds) if ok else dependency_failed(job))
    else:
        with cf.ProcessPoolExecutor(
            workers, mp_context=mp_context(run_job_safely.__module__), initializer=_init_worker
        ) as ex:
            running: dict[cf.Future, Job] = {}
            while queue or running:
                for job in list(queue):
                    if len(running) >= workers:
                        break
                    ok = ready(job)
                    if ok is None:
                        queue.remove(job)
                        finish(job, dependency_failed(job))
                    elif ok:
                        queue.remove(job)
                        running[ex.submit(run_job_safely, job, out, budget, seeds)] = job
                if not running:
                    continue
                bar.set_postfix_str(", ".join(sorted(j.key for j in running.values())))
                done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    finish(running.pop(fut), fut.result())
    bar.close()
    return RunResult(ran, skipped, failed, time.perf_counter() - t0)


def _priority(method: str) -> int:
    return METHODS[method].cost + sum(m.cost for m in METHODS.values() if m.needs == method)


def _bar(total: int, progress: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="benchmark jobs", unit="job", disable=not progress)
