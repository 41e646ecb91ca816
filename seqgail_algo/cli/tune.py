"""``crowdnav tune``: a hyperparameter sweep on Ray Tune, scored on validation scenarios."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path
from typing import TYPE_CHECKING

from seqgail_algo.cli.options import (
    add_budget_file_argument,
    add_ray_dashboard_argument,
    budget_items,
)

if TYPE_CHECKING:
    from seqgail_algo.benchmark.budget import Budget


def _sweep_arguments(args: argparse.Namespace) -> tuple[dict[str, dict[str, list]], Budget]:
    """The checked search space and base budget (``ValueError`` for a bad argument; neither
    Ray nor torch loads: ``crowdnav tune`` checks them before Ray starts)."""
    from seqgail_algo.benchmark.budget import PRESETS, parse_budget
    from seqgail_algo.benchmark.tune import check_sweep, read_search_space

    if args.preset not in PRESETS:
        raise ValueError(f"unknown preset {args.preset!r}; valid: {sorted(PRESETS)}")
    space = read_search_space(args.search_space, args.method)
    budget = parse_budget(budget_items(args), PRESETS[args.preset]["budget"])
    check_sweep(args.num_samples, args.iterations, args.episodes, budget)
    return space, budget


def _check_tune(args: argparse.Namespace) -> None:
    _sweep_arguments(args)


def _tune(args: argparse.Namespace) -> None:
    from seqgail_algo.common.algos import require_algos

    require_algos()  # the one-line error naming the extra, before the sweep's torch import
    from seqgail_algo.benchmark.tune import run_sweep

    space, budget = _sweep_arguments(args)
    result = run_sweep(
        args.method,
        args.demos,
        space,
        args.num_samples,
        Path(args.out),
        budget,
        iterations=args.iterations,
        episodes=args.episodes,
        seed=args.seed,
        workers=args.workers,
        address=args.address,
        command=shlex.join(["crowdnav", *args.argv]),
    )
    for t in sorted(result["trials"], key=lambda t: t["scores"][-1] if t["scores"] else 1e9):
        scores = ", ".join(f"{s:.3f}" for s in t["scores"])
        print(f"{json.dumps(t['config'])}: {scores}" + (f" ({t['error']})" if t["error"] else ""))
    best = " ".join(f"--budget {k}={v}" for k, v in result["budget"].items())
    print(
        f"best: {result['best_score']:.3f} m on validation scenarios with {best}\n"
        f"wrote {Path(args.out) / 'best.json'}: train it with crowdnav train {args.method} "
        f"--demos {args.demos} --preset {args.preset} --budget-file "
        f"{Path(args.out) / 'best.json'} --out DIR"
    )


def add_tune_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav tune`` command."""
    t = sub.add_parser(
        "tune",
        help="sweep a method's hyperparameters on Ray Tune (ASHA, validation scenarios)",
        description="Sample NUM_SAMPLES configurations of the budget keys in --search-space "
        '(a JSON object, e.g. {"seqgail.lambda_": {"uniform": [0.2, 0.8]}}; distributions '
        "loguniform, uniform, randint, choice), train each (Ray Tune trials, one CPU each) "
        "from one shared BC-LSTM pre-training, score them after each of --iterations parts "
        "on the first --episodes scenarios of the validation split (never the test seeds; "
        "the mean distance metric to the RRT* expert, m), stop the trailing ones early "
        "(ASHA), and write OUT/best.json, which crowdnav train and crowdnav benchmark take "
        "with --budget-file. Needs the ray extra: pip install 'crowdnav-seqgail[ray]'.",
    )
    t.add_argument("method", choices=["seqgail"], help="what to tune")
    t.add_argument("--demos", required=True, metavar="ID", help="demonstrations (id or path)")
    t.add_argument("--search-space", required=True, metavar="FILE", help="JSON search space")
    t.add_argument("--num-samples", type=int, default=8, help="configurations (default: 8)")
    t.add_argument("--iterations", type=int, default=4, help="scored parts per trial (default: 4)")
    t.add_argument(
        "--episodes", type=int, default=10, help="validation scenarios per score (default: 10)"
    )
    t.add_argument("--preset", default="quick", help="base budget: quick or full (default: quick)")
    t.add_argument(
        "--budget",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a base budget value (repeatable)",
    )
    add_budget_file_argument(t)
    t.add_argument("--seed", type=int, default=0, help="training seed (default: 0)")
    t.add_argument("--out", required=True, help="output folder (best.json, Ray Tune's files)")
    t.add_argument(
        "--workers",
        type=int,
        default=None,
        help="trials at once, one CPU each (default: one per CPU)",
    )
    t.add_argument(
        "--address",
        default=None,
        help="the Ray cluster: 'auto' or HOST:PORT of its head (default: start a local one)",
    )
    add_ray_dashboard_argument(t)
    t.set_defaults(func=_tune, check=_check_tune)
