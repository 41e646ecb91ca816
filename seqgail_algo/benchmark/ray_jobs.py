"""The benchmark's jobs as Ray tasks (``--backend ray``).

Every unfinished job is one Ray task of one CPU (one torch thread), submitted at once with the
results of the jobs it needs (the set's expert runs, BC-LSTM for SeqGAIL, the FCN for
FCN-RRT*) and of its set's demonstration generation as arguments: Ray starts it once those are
done, so the dependencies are task dependencies. A job whose needed job failed does not run
(it reports "a job it needs failed", as locally). Each task runs the local backend's
:func:`~seqgail_algo.benchmark.jobs.run_job`, which writes its files atomically: resume,
budget checks and the report are the local backend's. A job whose worker process dies is
retried (:data:`JOB_RETRIES`). The output folder and the demonstration cache (the driver's,
passed to every task) must be on a file system every node sees: the driver reads what the
jobs write.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from crowdnav_env.parallel.ray_backend import RayBackendError, one_torch_thread, ray_session
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.data import CACHE_VARIABLE, demo_cache, ensure_demos
from seqgail_algo.benchmark.jobs import Job, dependency_failed, run_job_safely
from seqgail_algo.benchmark.methods import METHODS
from seqgail_algo.benchmark.sets import TEST_SETS

#: Retries of a job whose worker process died.
JOB_RETRIES = 2


def _driver_env() -> dict[str, str]:
    """The driver's settings the tasks must share: the demonstration cache."""
    return {CACHE_VARIABLE: str(demo_cache().resolve())}


def _job_task(
    job: Job, out: Path, budget: Budget, seeds: Sequence[int], env: dict[str, str], *needed: Any
) -> Any:
    """The Ray task of ``job``: its summary (an ``"error"`` one when a job it needs failed)."""
    one_torch_thread()
    os.environ.update(env)
    if any(isinstance(n, dict) and "error" in n for n in needed):
        return dependency_failed(job)
    return run_job_safely(job, out, budget, seeds)


def _demos_task(set_name: str, budget: Budget, env: dict[str, str]) -> Any:
    """The Ray task generating (or reusing) a set's cached demonstrations: its chunks are Ray
    tasks of their own, so this one holds no CPU."""
    os.environ.update(env)
    try:
        return ensure_demos(TEST_SETS[set_name], budget, None, False, backend="ray")
    except Exception as e:
        return {"job": f"demonstrations/{set_name}", "error": f"{type(e).__name__}: {e}"}


def _needs_demos(job: Job) -> bool:
    trainer = METHODS[job.method].model_trainer
    return trainer is not None and trainer.needs_demos


def run_jobs_on_ray(
    todo: Sequence[Job],
    out: Path,
    budget: Budget,
    seeds: Sequence[int],
    workers: int | None,
    address: str | None,
    finish: Callable[[Job, dict[str, Any]], None],
    demo_sets: Sequence[str] = (),
) -> None:
    """Submit every job of ``todo`` (and the generation of ``demo_sets``' demonstrations) as
    Ray tasks with their dependencies; call ``finish(job, summary)`` here as each ends.

    :param workers: CPUs of the local Ray instance started when ``address`` is None
        (None: all); on a cluster, its CPUs bound how many jobs run at once.
    """
    out = Path(out).resolve()  # the tasks' working folder is not the driver's
    with ray_session(address, num_cpus=workers if address is None else None) as ray:
        job_task = ray.remote(num_cpus=1, max_retries=JOB_RETRIES)(_job_task)
        demos_task = ray.remote(num_cpus=0, max_retries=JOB_RETRIES)(_demos_task)
        env = _driver_env()
        demos = {name: demos_task.remote(name, budget, env) for name in demo_sets}
        planned = set(todo)
        refs: dict[Job, Any] = {}

        def submit(job: Job) -> Any:
            if job not in refs:
                needed = [submit(dep) for dep in job.needs() if dep in planned]
                if job.set in demos and _needs_demos(job):
                    needed.append(demos[job.set])
                refs[job] = job_task.remote(job, out, budget, seeds, env, *needed)
            return refs[job]

        for job in todo:  # in the local backend's order: the expert first, then by cost
            submit(job)
        by_ref = {ref: job for job, ref in refs.items()}
        pending = list(by_ref)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    finish(by_ref[ref], _summary(ray, ref, by_ref[ref]))
            for name, ref in demos.items():
                result = ray.get(ref)
                if isinstance(result, dict) and "error" in result:
                    raise RayBackendError(
                        f"generating the demonstrations of set {name} failed: {result['error']}"
                    )
        except BaseException:
            for ref in [*pending, *demos.values()]:
                ray.cancel(ref, force=True)
            raise


def _summary(ray: Any, ref: Any, job: Job) -> dict[str, Any]:
    """The job's summary; a worker or node lost after the retries as a failed job."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayError as e:
        return {"job": job.key, "error": f"{type(e).__name__} on the Ray cluster: {e}"}
