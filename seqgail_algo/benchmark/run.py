"""``run_benchmark``: plan the jobs of a preset (and overrides), run them, write the report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from seqgail_algo.benchmark.config import BenchmarkConfig
from seqgail_algo.benchmark.data import demo_episodes
from seqgail_algo.benchmark.figures import write_figures
from seqgail_algo.benchmark.jobs import Job, plan_jobs
from seqgail_algo.benchmark.methods import Method, get_methods, is_ablation
from seqgail_algo.benchmark.report import load_results, write_report
from seqgail_algo.benchmark.runner import RunResult, run_jobs
from seqgail_algo.benchmark.sets import TEST_SETS

__all__ = ["BenchmarkConfig", "BenchmarkOutcome", "run_benchmark"]


@dataclass
class BenchmarkOutcome:
    """What :func:`run_benchmark` produced."""

    comparison: str
    run: RunResult
    jobs: list[Job]
    figures: list[Path]
    out: Path


def run_benchmark(config: BenchmarkConfig) -> BenchmarkOutcome:
    """Generate the cached demonstrations the budget asks for (``demo_episodes``), run the
    unfinished jobs of ``config`` and write ``report.md``, ``metrics.csv`` and the figures
    under ``config.out`` (over every selected job, finished now or before)."""
    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    sets = [TEST_SETS[n] for n in config.sets]
    test_seeds = sets[0].seeds(config.episodes)
    methods = get_methods(list(config.methods))
    jobs = plan_jobs(methods, sets, config.seeds, config.ablation_sets, config.ablation_seeds)
    demo_sets: list[str] = []  # the cached datasets the learners need, before any job starts
    if any(m.model_trainer is not None and m.model_trainer.needs_demos for m in methods):
        demo_sets = [s.name for s in sets if demo_episodes(s, config.budget) is not None]
    run = run_jobs(
        jobs,
        out,
        config.budget,
        test_seeds,
        config.workers,
        config.overwrite,
        config.progress,
        backend=config.backend,
        address=config.address,
        demo_sets=demo_sets,
    )
    results = load_results(out, jobs, test_seeds)
    figures = write_figures(out, results, config.sets, test_seeds) if config.figures else []
    header = {
        "command": config.command,
        "preset": config.preset,
        "workers": config.workers,
        "backend": config.backend,
        "wall_s": run.wall_s,
        "n_ran": len(run.ran),
        "n_skipped": len(run.skipped),
        "ablation_scope": _ablation_scope(config, methods),
    }
    comparison = write_report(
        out, results, config.sets, test_seeds, config.seeds, config.budget, header, figures
    )
    return BenchmarkOutcome(comparison, run, jobs, figures, out)


def _ablation_scope(config: BenchmarkConfig, methods: list[Method]) -> str | None:
    """A sentence for the report when the ablation rows ran on fewer sets or seeds."""
    if not any(is_ablation(m.name) for m in methods):
        return None
    sets = [n for n in config.sets if config.ablation_sets is None or n in config.ablation_sets]
    seeds = [k for k in config.seeds if config.ablation_seeds is None or k in config.ablation_seeds]
    if len(sets) == len(config.sets) and len(seeds) == len(config.seeds):
        return None
    return (
        "The ablation rows (`seqgail-no-*`, the planner's `METHOD+plan-critic`, `-irl`, "
        f"`-both`) ran on set(s) "
        f"{', '.join(sets)} with training seed(s) {seeds} only, to keep the preset inside one "
        "working session."
    )
