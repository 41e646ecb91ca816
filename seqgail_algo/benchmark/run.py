"""``run_benchmark``: plan the jobs of a preset (and overrides), run them, write the report."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crowdnav_parallel.backends import check_backend
from seqgail_algo.benchmark.budget import PRESETS, Budget
from seqgail_algo.benchmark.data import demo_episodes
from seqgail_algo.benchmark.figures import write_figures
from seqgail_algo.benchmark.jobs import Job, plan_jobs
from seqgail_algo.benchmark.methods import METHODS, Method, get_methods, is_ablation
from seqgail_algo.benchmark.report import load_results, write_report
from seqgail_algo.benchmark.runner import RunResult, run_jobs
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS, get_set


@dataclass(frozen=True)
class BenchmarkConfig:
    """One benchmark run (:meth:`from_preset` fills in a preset's defaults).

    :param preset: the preset's name, for the report.
    :param methods: method names (registry order).
    :param sets: test set names.
    :param seeds: training seeds of the learned methods.
    :param episodes: test scenarios per set (the first test seeds).
    :param budget: training budget.
    :param workers: worker processes (1: run in this process); with the Ray backend, the
        CPUs of the local Ray instance it starts (on a cluster, its CPUs).
    :param out: output folder.
    :param overwrite: redo jobs finished with another budget.
    :param progress: show a progress bar.
    :param figures: draw the figures.
    :param command: the command line, for the report.
    :param ablation_sets: the SeqGAIL ablation rows run on these of ``sets`` only (None: all).
    :param ablation_seeds: ... and with these of ``seeds`` only (None: all).
    :param backend: ``"local"`` (processes) or ``"ray"`` (each job a Ray task).
    :param address: the Ray cluster (``"auto"``, ``host:port``; None: a local instance).
    """

    preset: str
    methods: tuple[str, ...]
    sets: tuple[str, ...]
    seeds: tuple[int, ...]
    episodes: int
    budget: Budget
    workers: int
    out: Path
    overwrite: bool = False
    progress: bool = True
    figures: bool = True
    command: str = ""
    ablation_sets: tuple[str, ...] | None = None
    ablation_seeds: tuple[int, ...] | None = None
    backend: str = "local"
    address: str | None = None

    def __post_init__(self) -> None:
        check_backend(self.backend, self.address)
        if not self.methods:
            raise ValueError(f"choose at least one method; valid: {list(METHODS)}")
        get_methods(list(self.methods))
        if not self.sets:
            raise ValueError(f"choose at least one test set; valid: {list(TEST_SETS)}")
        for name in self.sets:
            get_set(name)
        if not self.seeds or any(
            isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in self.seeds
        ):
            raise ValueError(f"seeds must be ints >= 0, got {list(self.seeds)}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct, got {list(self.seeds)}")
        TEST_SETS[self.sets[0]].seeds(self.episodes)  # validates episodes
        for name in self.ablation_sets or ():
            get_set(name)
        if self.ablation_seeds is not None and not self.ablation_seeds:
            raise ValueError("ablation_seeds must be None or name at least one seed")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {self.workers!r}")

    @classmethod
    def from_preset(
        cls,
        preset: str = "quick",
        methods: Sequence[str] | None = None,
        sets: Sequence[str] | None = None,
        seeds: Sequence[int] | None = None,
        episodes: int | None = None,
        budget: Budget | None = None,
        out: str | Path | None = None,
        **kwargs: Any,
    ) -> BenchmarkConfig:
        """The preset's settings, with the given ones instead (None: the preset's; methods:
        all, the SeqGAIL ablation rows only where the preset has them; sets: the four
        CrowdNav sets (``DEFAULT_SETS``; ``"highway"`` by name only); out:
        ``results/<preset>``)."""
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; valid: {sorted(PRESETS)}")
        p = PRESETS[preset]
        scope = p.get("ablations", True)
        if methods is None and isinstance(scope, dict):
            kwargs.setdefault("ablation_sets", tuple(scope["sets"]))
            kwargs.setdefault("ablation_seeds", tuple(scope["seeds"]))
        return cls(
            preset=preset,
            methods=tuple(
                m.name for m in get_methods(None if methods is None else list(methods), bool(scope))
            ),
            sets=tuple(DEFAULT_SETS if sets is None else sets),
            seeds=tuple(p["seeds"] if seeds is None else seeds),
            episodes=p["episodes"] if episodes is None else episodes,
            budget=p["budget"] if budget is None else budget,
            out=Path(f"results/{preset}" if out is None else out),
            **kwargs,
        )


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
        f"The ablation rows (`seqgail-no-*`, the planner's `METHOD+plan-*`) ran on set(s) "
        f"{', '.join(sets)} with training seed(s) {seeds} only, to keep the preset inside one "
        "working session."
    )
