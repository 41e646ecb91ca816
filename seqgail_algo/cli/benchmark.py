"""``crowdnav benchmark``: every method on the four test sets, a report and figures."""

from __future__ import annotations

import argparse
import sys

from seqgail_algo.cli.options import add_backend_arguments, add_budget_file_argument, budget_items


def _names(values: list[str] | None) -> list[str] | None:
    """Space- and/or comma-separated names."""
    if values is None:
        return None
    return [n for v in values for n in v.split(",") if n]


def _benchmark(args: argparse.Namespace) -> int:
    """``crowdnav benchmark``: run the jobs, write the report, print the tables."""
    import shlex

    from seqgail_algo.benchmark import PRESETS, BenchmarkConfig, parse_budget, run_benchmark

    if args.list:
        _print_catalogue()
        return 0
    if args.preset not in PRESETS:
        raise ValueError(f"unknown preset {args.preset!r}; valid: {sorted(PRESETS)}")
    config = BenchmarkConfig.from_preset(
        args.preset,
        methods=_names(args.methods),
        sets=_names(args.sets),
        seeds=args.seeds,
        episodes=args.episodes,
        budget=parse_budget(budget_items(args), PRESETS[args.preset]["budget"]),
        out=args.out,
        workers=args.workers,
        overwrite=args.overwrite,
        progress=not args.no_progress,
        figures=not args.no_figures,
        command=shlex.join(["crowdnav", *args.argv]),
        backend=args.backend,
        address=args.address,
    )
    outcome = run_benchmark(config)
    run = outcome.run
    print(f"\n{outcome.comparison}\n")
    print(
        f"{len(run.ran)} jobs run, {len(run.skipped)} already finished, {len(run.failed)} "
        f"failed, in {run.wall_s:.0f} s; wrote {outcome.out}/report.md, metrics.csv and "
        f"{len(outcome.figures)} figures"
    )
    for job, error in run.failed.items():
        print(f"FAILED {job.key}: {error}", file=sys.stderr)
    return 1 if run.failed else 0


def _print_catalogue() -> None:
    from seqgail_algo.benchmark import METHODS, PRESETS, TEST_SETS

    print("test sets:")
    for name, s in TEST_SETS.items():
        print(f"  {name:<10} {s.title}: {s.env_id}, demonstrations {s.demos}")
    print("methods:")
    for name, m in METHODS.items():
        print(f"  {name:<35} {m.title}")
    for name, p in PRESETS.items():
        print(
            f"preset {name}: {p['episodes']} episodes per set, training seeds "
            f"{list(p['seeds'])}, SeqGAIL ablation rows {_scope(p['ablations'])}"
        )
        print("  budget: " + ", ".join(f"{k}={v}" for k, v in p["budget"].to_dict().items()))


def add_benchmark_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav benchmark`` command."""
    b = sub.add_parser(
        "benchmark",
        help="train and evaluate every method on the four test sets; write a report",
        description="Train the learned methods (with a budget) and evaluate every method on "
        "fixed test scenarios of four test sets against the RRT* expert. Each finished "
        "(method, set, training seed) job keeps its model and per-episode metrics under "
        "OUT/jobs/, so rerunning skips finished jobs (and reuses trained models when only "
        "--episodes grows). Writes OUT/report.md (tables: mean ± std over training seeds), "
        "OUT/metrics.csv (one row per episode) and OUT/figures/. See --list for the sets, "
        "methods and presets.",
    )
    b.add_argument(
        "--preset",
        default="quick",
        help="quick: small budgets, 20 scenarios per set, 1 training seed (about 4-6 min on "
        "2 shared cores, training included); full: 1,000 demonstrations per set, larger "
        "budgets, 100 scenarios, training seeds 0 1 2 (109 min on 2 workers with every row, "
        "2026-12-20, plus about 15 min to generate the demonstrations once) (default: quick)",
    )
    b.add_argument(
        "--methods",
        nargs="+",
        default=None,
        metavar="NAME",
        help="methods to run, space- or comma-separated (default: all; see --list)",
    )
    b.add_argument(
        "--sets",
        nargs="+",
        default=None,
        metavar="NAME",
        help="test sets: open, room, dense, corridor (default: all)",
    )
    b.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=None,
        metavar="S",
        help="training seeds of the learned methods (default: the preset's)",
    )
    b.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="test scenarios per set: the first test-split seeds (default: the preset's)",
    )
    b.add_argument(
        "--budget",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a training budget of the preset, e.g. --budget gail_timesteps=50000 "
        "(repeatable; keys: see --list)",
    )
    add_budget_file_argument(b)
    b.add_argument(
        "--workers",
        type=int,
        default=2,
        help="worker processes (default: 2; 1: no pool); with --backend ray, the CPUs of the "
        "local Ray instance (with --address, the cluster's CPUs bound the jobs at once)",
    )
    add_backend_arguments(b)
    b.add_argument("--out", default=None, help="output folder (default: results/<preset>/)")
    b.add_argument(
        "--overwrite",
        action="store_true",
        help="redo jobs that OUT holds with another budget (default: refuse)",
    )
    b.add_argument("--no-figures", action="store_true", help="skip the figures")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--list", action="store_true", help="list sets, methods, presets and exit")
    b.set_defaults(func=_benchmark)


def _scope(ablations: bool | dict[str, tuple]) -> str:
    if not ablations:
        return "off"
    if ablations is True:
        return "on"
    return f"on set(s) {', '.join(ablations['sets'])}, training seed(s) {list(ablations['seeds'])}"
