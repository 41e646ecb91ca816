"""``crowdnav upo-benchmark``: the UPO scans as an offline benchmark (issue 31)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from seqgail_algo.benchmark.upo_run import UpoRun


def _upo_run(args: argparse.Namespace) -> UpoRun:
    """The checked run (``ValueError`` for a bad argument; no torch import)."""
    from seqgail_algo.benchmark.budget import PRESETS, parse_budget
    from seqgail_algo.benchmark.upo_rows import CANDIDATE_SLOTS
    from seqgail_algo.benchmark.upo_run import DEFAULT_ROWS, UpoRun

    if args.preset not in PRESETS:
        raise ValueError(f"unknown preset {args.preset!r}; valid: {sorted(PRESETS)}")
    run = UpoRun(
        sets=tuple(args.sets),
        rows=tuple(args.rows or DEFAULT_ROWS),
        seeds=tuple(args.seeds),
        budget=parse_budget(args.budget or [], PRESETS[args.preset]["budget"]),
        max_test=args.max_test,
        fold_indices=None if args.folds is None else tuple(args.folds),
        command=shlex.join(["crowdnav", *args.argv]),
        learner_env=dict(CANDIDATE_SLOTS) if args.candidate_slots else {},
    )
    run.check()
    return run


def _check(args: argparse.Namespace) -> None:
    _upo_run(args)


def _upo_benchmark(args: argparse.Namespace) -> int:
    import torch

    from seqgail_algo.benchmark.upo_run import run_upo

    if args.report_only:
        from seqgail_algo.benchmark.upo_run import rewrite_report

        print(f"wrote {rewrite_report(Path(args.out))}")
        return 0
    torch.set_num_threads(args.threads)
    report = run_upo(_upo_run(args), Path(args.out))
    print(f"wrote {report}")
    return 0


def add_upo_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav upo-benchmark`` command."""
    p = sub.add_parser(
        "upo-benchmark",
        help="the UPO scans as an offline benchmark: whole paths from a scene's snapshot, "
        "scored against the labels, by fold (docs/upo.md)",
        description="Each method makes a whole path from the snapshot of a UPO scene and is "
        "scored against its label: the thesis's distance metric, the f1 and weighted "
        "feature-count errors, success, time per path. upo-human: leave one human set out "
        "(3 folds); upo-rrt: 5 folds of 5 scans. Writes OUT/report.md, results.csv, "
        "paths.json and fig_paths.png.",
    )
    p.add_argument("--sets", nargs="+", default=["upo-human", "upo-rrt"], help="upo-human, upo-rrt")
    p.add_argument("--rows", nargs="+", default=None, help="rows to run (default: all)")
    p.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds")
    p.add_argument("--folds", nargs="+", type=int, default=None, help="fold numbers (default: all)")
    p.add_argument("--max-test", type=int, default=None, help="test images per fold (default: all)")
    p.add_argument("--preset", default="quick", help="the learners' budget preset (default: quick)")
    p.add_argument("--budget", nargs="*", default=None, help="budget changes KEY=VALUE")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    p.add_argument("--out", default="results/upo", help="output folder")
    p.add_argument(
        "--candidate-slots",
        action="store_true",
        help="the learners train and act with the env's candidate slots (cost_to_go, "
        "predicted_gaps) besides the flat observation",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite OUT/report.md from a finished run's files (nothing is run)",
    )
    p.set_defaults(func=_upo_benchmark, check=_check)
