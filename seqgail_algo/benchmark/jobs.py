"""The benchmark's jobs: one per (method, test set, training seed), what each runs and writes.

Layout under the output folder::

    jobs/<set>/<method>/seed<k>/   model.zip|.pt + model.json (learned methods),
                                   progress.csv (SB3 csv logger), metrics.json, paths.npz
    jobs/<set>/expert/             the expert's runs: the reference of every metric

A job is finished when its ``metrics.json`` covers the requested test seeds with the same
budget; rerunning skips it. A model whose json matches the budget is reused (e.g. after more
``--episodes``). :func:`run_job` runs one job in this process; the scheduler
(:mod:`~seqgail_algo.benchmark.runner`: worker processes or Ray tasks) runs many.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

import crowdnav_env  # noqa: F401  (registers the env ids in worker processes)
from crowdnav_env.episodes import EpisodeRecord
from crowdnav_env.evaluation import compare, play
from crowdnav_env.metrics import EPISODE_METRIC_KEYS
from crowdnav_env.safety import ShieldedPolicy
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.data import training_demos
from seqgail_algo.benchmark.methods import (
    GENERIC_METHODS,
    METHODS,
    Method,
    TrainContext,
    is_ablation,
    learner_options,
    learner_world,
    load_model,
    read_info,
    train_model,
)
from seqgail_algo.benchmark.sets import TEST_SETS, TestSet, make_env
from seqgail_algo.planner.planner import PathPlanner

METRICS_FILE = "metrics.json"
PATHS_FILE = "paths.npz"
REFERENCE_FILE = "reference.npz"


@dataclass(frozen=True, order=True)
class Job:
    """(method, test set, training seed); the seed is None for untrained methods."""

    method: str
    set: str
    seed: int | None = None

    @property
    def key(self) -> str:
        return f"{self.method}/{self.set}" + ("" if self.seed is None else f"/seed{self.seed}")

    def dir(self, out: Path) -> Path:
        d = Path(out) / "jobs" / self.set / self.method
        return d if self.seed is None else d / f"seed{self.seed}"

    def model_path(self, out: Path) -> Path | None:
        trainer = METHODS[self.method].model_trainer
        if trainer is None or METHODS[self.method].trainer is None:
            return None
        return self.dir(out) / f"model{trainer.suffix}"

    def needs(self) -> list[Job]:
        """Jobs that must finish first: the set's expert runs (CrowdNav's reference paths),
        the model it builds on."""
        if self.method == "expert":
            return []
        out = [Job("expert", self.set)] if TEST_SETS[self.set].crowdnav else []
        dep = METHODS[self.method].needs
        if dep is not None:
            out.append(Job(dep, self.set, self.seed))
        return out


def plan_jobs(
    methods: Sequence[Method],
    sets: Sequence[TestSet],
    seeds: Sequence[int],
    ablation_sets: Sequence[str] | None = None,
    ablation_seeds: Sequence[int] | None = None,
) -> list[Job]:
    """Every job of the selection (the expert's runs of each set always included); the
    SeqGAIL ablation rows only on ``ablation_sets`` with ``ablation_seeds`` (None: all); on
    a set of another env than CrowdNav, only the methods that apply (``GENERIC_METHODS``)."""
    jobs = []
    for s in sets:
        jobs.append(Job("expert", s.name))
        for m in methods:
            if m.name == "expert" or (not s.crowdnav and m.name not in GENERIC_METHODS):
                continue
            if is_ablation(m.name):
                if ablation_sets is not None and s.name not in ablation_sets:
                    continue
                kept = [k for k in seeds if ablation_seeds is None or k in ablation_seeds]
                jobs += [Job(m.name, s.name, k) for k in kept]
            elif m.learned:
                jobs += [Job(m.name, s.name, k) for k in seeds]
            else:
                jobs.append(Job(m.name, s.name))
    return jobs


def job_spec(job: Job, budget: Budget, seeds: Sequence[int]) -> dict[str, Any]:
    m = METHODS[job.method]
    return {
        "method": job.method,
        "set": job.set,
        "train_seed": job.seed,
        "budget": budget.subset(m.budget_keys()),
        "test_seeds": [int(s) for s in seeds],
    }


def read_metrics(job: Job, out: Path) -> dict[str, Any] | None:
    p = job.dir(out) / METRICS_FILE
    return json.loads(p.read_text()) if p.is_file() else None


def job_status(job: Job, out: Path, budget: Budget, seeds: Sequence[int]) -> str:
    """ "done", "todo", or "stale" (finished with another budget)."""
    done = read_metrics(job, out)
    if done is None:
        return "todo"
    spec = job_spec(job, budget, seeds)
    if done["spec"]["budget"] != spec["budget"]:
        return "stale"
    return "done" if set(spec["test_seeds"]) <= set(done["spec"]["test_seeds"]) else "todo"


# ------------------------------------------------------------------ running one job
def to_json_value(v: Any) -> Any:
    """numpy scalars and arrays as plain Python values."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def clean_row(row: dict[str, Any]) -> dict[str, Any]:
    """A metrics row with plain Python values (for json)."""
    return {k: to_json_value(v) for k, v in row.items()}


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(f".tmp-{path.name}")
    tmp.write_text(json.dumps(data, indent=1, default=to_json_value))
    os.replace(tmp, path)


def _save_paths(path: Path, runs: Sequence[tuple[EpisodeRecord, np.ndarray, float]]) -> None:
    tmp = path.with_name(f".tmp-{path.name}")
    with open(tmp, "wb") as f:
        arrays: dict[str, Any] = {f"seed_{r.scenario_seed}": r.robot_path for r, _, _ in runs}
        np.savez_compressed(f, **arrays)
    os.replace(tmp, path)


def load_paths(job: Job, out: Path) -> dict[int, np.ndarray]:
    """The executed robot paths of a finished job, by test seed."""
    p = job.dir(out) / PATHS_FILE
    if not p.is_file():
        return {}
    with np.load(p) as z:
        return {int(k.removeprefix("seed_")): z[k] for k in z.files}


def _save_reference(path: Path, runs: Sequence[tuple[EpisodeRecord, np.ndarray, float]]) -> None:
    data: dict[str, Any] = {}
    for rec, counts, wall in runs:
        s = rec.scenario_seed
        data[f"path_{s}"] = rec.robot_path
        data[f"counts_{s}"] = counts
        data[f"wall_{s}"] = np.array(wall)
        data[f"reward_{s}"] = np.array(rec.total_reward)
    tmp = path.with_name(f".tmp-{path.name}")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **data)
    os.replace(tmp, path)


def load_reference(out: Path, set_name: str) -> dict[int, dict[str, Any]]:
    """The cached expert runs of a set by test seed: path, counts, wall, reward, metrics."""
    job = Job("expert", set_name)
    done = read_metrics(job, out)
    p = job.dir(out) / REFERENCE_FILE
    if done is None or not p.is_file():
        raise ValueError(f"no expert runs of set {set_name} under {out}: run them first")
    ref: dict[int, dict[str, Any]] = {}
    with np.load(p) as z:
        for row in done["rows"]:
            s = int(row["seed"])
            ref[s] = {
                "path": z[f"path_{s}"],
                "counts": z[f"counts_{s}"],
                "wall": float(z[f"wall_{s}"]),
                "reward": float(z[f"reward_{s}"]),
                "metrics": {k: row[k] for k in row if k in _ENV_METRIC_KEYS},
            }
    return ref


_ENV_METRIC_KEYS = EPISODE_METRIC_KEYS


def expert_runs_for(
    runs: Sequence[tuple[EpisodeRecord, np.ndarray, float]], ref: dict[int, dict[str, Any]]
) -> list[tuple[EpisodeRecord, np.ndarray, float]]:
    """The cached expert runs as :func:`~crowdnav_env.evaluation.compare` takes them, on the
    seeds of ``runs`` (same seed, same scenario and crowd)."""
    out = []
    for rec, _, _ in runs:
        s = rec.scenario_seed
        if s not in ref:
            raise ValueError(f"the expert's cached runs lack test seed {s}")
        e = ref[s]
        erec = EpisodeRecord(
            rec.scenario, s, e["path"], rec.human_positions, e["metrics"], e["reward"]
        )
        out.append((erec, e["counts"], e["wall"]))
    return out


def ensure_model(job: Job, out: Path, budget: Budget) -> tuple[Any, dict[str, Any]]:
    """Load the job's model when its json matches the budget, else train and save it."""
    method = METHODS[job.method]
    path = job.model_path(out)
    assert path is not None and method.trainer is not None and job.seed is not None
    trainer = method.model_trainer
    assert trainer is not None  # the method's own trainer
    keys = trainer.budget_keys
    tset = TEST_SETS[job.set]
    # CrowdNav: the shipped dataset's world; another env: its registered id (its
    # demonstrations, generated by the benchmark, record no other options).
    env_id, env_kwargs = learner_world(tset.demos if tset.crowdnav else None, tset.env_id, budget)
    demos = training_demos(tset, budget) if trainer.needs_demos else None
    env = _training_env(method, env_id, env_kwargs)
    if path.is_file() and read_info(path).budget == budget.subset(keys):
        model, info = load_model(path, env)
        return model, {**info.__dict__, "reused": True}
    init = None
    if method.needs is not None:
        dep = Job(method.needs, job.set, job.seed)
        ensure_model(dep, out, budget)
        init = dep.model_path(out)
    log_dir = job.dir(out)
    (log_dir / "progress.csv").unlink(missing_ok=True)
    ctx = TrainContext(
        env_id,
        env_kwargs,
        demos,
        job.seed,
        budget,
        log_dir=log_dir,
        init=init,
    )
    train_model(trainer, ctx, path)
    # Act with the saved model, as a resumed run would.
    model, info = load_model(path, env)
    return model, {**info.__dict__, "reused": False}


def _training_env(method: Method, env_id: str, env_kwargs: dict[str, Any]) -> Any:
    extra = {"observation": "dict"} if method.observation == "dict" else {}
    return make_env(env_id, **{**env_kwargs, **extra})


def run_job(job: Job, out: Path, budget: Budget, seeds: Sequence[int]) -> dict[str, Any]:
    """Train (or load) what ``job`` needs, play it on ``seeds`` and write its results.

    :return: the job's summary (timings, env steps).
    """
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    method = METHODS[job.method]
    tset = TEST_SETS[job.set]
    d = job.dir(out)
    d.mkdir(parents=True, exist_ok=True)
    model, model_info = None, None
    if method.trainer is not None:
        model, model_info = ensure_model(job, out, budget)
    elif method.needs is not None:
        model, model_info = ensure_model(Job(method.needs, job.set, job.seed), out, budget)
    t1 = time.perf_counter()
    extra = {"observation": "dict"} if method.observation == "dict" else {}
    if method.learned:  # what its model observes
        extra |= learner_options(tset.env_id, budget)
    env = tset.make_env(**extra)
    policy = method.policy(model, env, budget)
    if tset.crowdnav:
        runs = play(env, policy, seeds)
        if job.method == "expert":
            _save_reference(d / REFERENCE_FILE, runs)
            expert = runs
        else:
            expert = expert_runs_for(runs, load_reference(out, job.set))
        rows = [clean_row(r) for r in compare(runs, expert)]
        _save_paths(d / PATHS_FILE, runs)
    else:  # highway-env: driving figures and agreement with the expert
        from seqgail_algo.benchmark.highway import play_highway

        rows = [clean_row(r) for r in play_highway(env, policy, seeds)]
    env.close()
    t2 = time.perf_counter()
    summary = {
        "job": job.key,
        "train_s": t1 - t0,
        "eval_s": t2 - t1,
        "model": model_info,
        "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
        "pid": os.getpid(),
    }
    if isinstance(policy, ShieldedPolicy):
        summary["shield"] = {"steps": policy.stats.steps, "changed": policy.stats.changed}
    if isinstance(policy, PathPlanner):
        summary["planner"] = policy.stats.summary()
    _write_json(
        d / METRICS_FILE, {"spec": job_spec(job, budget, seeds), "summary": summary, "rows": rows}
    )
    return summary


def run_job_safely(job: Job, out: Path, budget: Budget, seeds: Sequence[int]) -> dict[str, Any]:
    """:func:`run_job`, its error as an ``"error"`` summary (the schedulers report it; the
    other jobs go on)."""
    try:
        return run_job(job, out, budget, seeds)
    except Exception as e:  # reported by the scheduler; other jobs go on
        return {
            "job": job.key,
            "error": f"{type(e).__name__}: {e}",
            "trace": traceback.format_exc(),
        }


def dependency_failed(job: Job) -> dict[str, Any]:
    """The summary of a job not run because a job it needs failed."""
    return {"job": job.key, "error": "a job it needs failed"}
