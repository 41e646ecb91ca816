"""Running the benchmark's jobs (:mod:`~seqgail_algo.benchmark.jobs`), resumably and in
parallel, on a backend of :mod:`crowdnav_parallel`: in this process, in worker processes
(forkserver, else spawn), or as Ray tasks (``backend="ray"``), with one torch thread each.

A job starts once the jobs it needs (the set's expert runs, SeqGAIL's BC-LSTM, FCN-RRT*'s FCN)
have finished, and not at all when one of them failed ("a job it needs failed"); finished jobs
are skipped. Each job runs :func:`~seqgail_algo.benchmark.jobs.run_job`, which writes its files
atomically, so resume, budget checks and the report are the same on every backend. On Ray a
job whose worker process dies is retried (:data:`JOB_RETRIES`); the output folder and the
demonstration cache (the driver's, passed to every task) must be on a file system every node
sees: the driver reads what the jobs write.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crowdnav_parallel import WAIT, make_backend
from crowdnav_parallel.backends import check_backend
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.data import CACHE_VARIABLE, demo_cache, ensure_demos
from seqgail_algo.benchmark.jobs import (
    Job,
    dependency_failed,
    job_spec,
    job_status,
    read_metrics,
    run_job_safely,
)
from seqgail_algo.benchmark.methods import METHODS
from seqgail_algo.benchmark.sets import TEST_SETS

#: Retries of a job whose Ray worker process died.
JOB_RETRIES = 2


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
    Ray task (``backend="ray"``).

    :param overwrite: redo jobs finished with another budget (else ``ValueError``).
    :param address: the Ray cluster (``"auto"``, ``host:port``; then its CPUs bound how many
        jobs run at once); None starts a local Ray instance of ``workers`` CPUs.
    :param demo_sets: the sets whose cached demonstrations (``ensure_demos``) are generated,
        or reused, first, on the same backend.
    """
    check_backend(backend, address)
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    out = Path(out)
    t0 = time.perf_counter()
    todo, skipped = _plan(jobs, out, budget, seeds, overwrite)
    slots = workers if address is None else None  # a cluster: all its CPUs
    for name in demo_sets:
        ensure_demos(TEST_SETS[name], budget, slots, progress, backend=backend, address=address)
    pool = make_backend(backend, slots, address, retries=JOB_RETRIES, env=_driver_env())
    if not pool.local_files:
        out = out.resolve()  # the tasks' working folder is not the driver's
    book = _JobBook(set(todo), _bar(len(todo), progress), on_done)
    try:
        pool.run(
            run_job_safely,
            book.startable(todo),
            book.finish,
            args=(out, budget, seeds),
            on_start=book.start,
            on_lost=_job_lost,
        )
    finally:
        book.bar.close()
    return RunResult(book.ran, skipped, book.failed, time.perf_counter() - t0)


def _plan(
    jobs: Sequence[Job], out: Path, budget: Budget, seeds: Sequence[int], overwrite: bool
) -> tuple[list[Job], list[Job]]:
    """The jobs to run, in the order to start them, and the finished ones to skip; the
    results of another budget removed (``overwrite``) or a ``ValueError``."""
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
    # The expert's runs first (everything waits on them), then by cost including the cost
    # of the jobs waiting on this one (BC-LSTM before SeqGAIL, the FCN before FCN-RRT*).
    todo.sort(key=lambda j: (j.method != "expert", -_priority(j.method), j))
    return todo, skipped


@dataclass
class _JobBook:
    """The state of one :func:`run_jobs`: the planned jobs, those running, finished and
    failed, and their progress bar."""

    planned: set[Job]
    bar: Any
    on_done: Callable[[Job, dict[str, Any]], None] | None
    running: set[Job] = field(default_factory=set)
    ran: dict[Job, dict[str, Any]] = field(default_factory=dict)
    failed: dict[Job, str] = field(default_factory=dict)

    def ready(self, job: Job) -> bool | None:
        """True: can start; False: wait; None: a job it needs failed."""
        for dep in job.needs():
            if dep in self.failed:
                return None
            if dep in self.planned and dep not in self.ran:
                return False
        return True

    def startable(self, todo: Sequence[Job]) -> Iterator[Job]:
        """The jobs of ``todo`` as they can start (the first ready one each time; ``WAIT``
        while none is); those whose needed job failed are finished here, without running."""
        queue = list(todo)
        while queue:
            job = next((j for j in queue if self.ready(j) is not False), None)
            if job is None:
                yield WAIT
                continue
            queue.remove(job)
            if self.ready(job) is None:
                self.finish(job, dependency_failed(job))
            else:
                yield job

    def start(self, job: Job) -> None:
        self.running.add(job)
        self.bar.set_postfix_str(", ".join(sorted(j.key for j in self.running)))

    def finish(self, job: Job, summary: dict[str, Any]) -> None:
        self.running.discard(job)
        if "error" in summary:
            self.failed[job] = summary["error"]
            self.bar.write(f"FAILED {job.key}: {summary['error']}\n{summary.get('trace', '')}")
        else:
            self.ran[job] = summary
            self.bar.write(
                f"done {job.key:<32} train {summary['train_s']:6.1f} s  "
                f"eval {summary['eval_s']:6.1f} s"
            )
            if self.on_done is not None:
                self.on_done(job, summary)
        self.bar.update(1)


def _driver_env() -> dict[str, str]:
    """The driver's settings the Ray tasks must share: the demonstration cache."""
    return {CACHE_VARIABLE: str(demo_cache().resolve())}


def _job_lost(job: Job, error: Exception) -> dict[str, Any]:
    """A job whose Ray worker or node was lost after the retries: a failed job."""
    return {"job": job.key, "error": f"{type(error).__name__} on the Ray cluster: {error}"}


def _priority(method: str) -> int:
    return METHODS[method].cost + sum(m.cost for m in METHODS.values() if m.needs == method)


def _bar(total: int, progress: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="benchmark jobs", unit="job", disable=not progress)
