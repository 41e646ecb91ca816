"""Options shared by several commands."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from typing import Any


def add_shield_arguments(p: argparse.ArgumentParser) -> None:
    """--shield, --shield-margin and --shield-lookahead (the safety layer)."""
    p.add_argument(
        "--shield",
        action="store_true",
        help="act behind the safety layer: keep the model's best-ranked move predicted to stay "
        "clear of the people observed now (crowdnav_env.safety)",
    )
    p.add_argument(
        "--shield-margin", type=float, default=0.1, help="its gap margin, m (default: 0.1)"
    )
    p.add_argument(
        "--shield-lookahead", type=int, default=2, help="its look-ahead, steps (default: 2)"
    )


def shield_setting(args: argparse.Namespace) -> tuple[float, int] | None:
    """(margin, look-ahead) when --shield was given, else None."""
    return (args.shield_margin, args.shield_lookahead) if args.shield else None


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """--backend and --address (the Ray backend: ``crowdnav_parallel.ray_backend``)."""
    p.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local: processes of this machine; ray: Ray tasks, on a local Ray instance or "
        "the cluster at --address (pip install 'crowdnav-seqgail[ray]') (default: local)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="the Ray cluster: 'auto' (the one this node joined with 'ray start') or "
        "HOST:PORT of its head (default: start a local one; needs --backend ray)",
    )
    add_ray_dashboard_argument(p)


def add_ray_dashboard_argument(p: argparse.ArgumentParser) -> None:
    """--ray-dashboard (the local Ray instance's dashboard, off by default)."""
    p.add_argument(
        "--ray-dashboard",
        action="store_true",
        help="start the local Ray instance's dashboard and job API on 127.0.0.1 (default: "
        "none; they run code for anyone who reaches them)",
    )


@contextlib.contextmanager
def ray_backend(args: argparse.Namespace) -> Iterator[None]:
    """The command's Ray session when it runs on Ray (``--backend ray``, or ``tune``): a local
    instance of ``--workers`` CPUs on 127.0.0.1 only, with a dashboard only with
    ``--ray-dashboard``, or the ``--address`` cluster; one stderr line says which. The
    command's own Ray calls join it (``crowdnav_parallel.ray_backend.ray_session``)."""
    dashboard = getattr(args, "ray_dashboard", False)
    if getattr(args, "backend", None) != "ray" and args.command != "tune":
        if dashboard:
            raise ValueError("--ray-dashboard needs --backend ray")
        yield
        return
    if dashboard and args.address is not None:
        raise ValueError(
            "--ray-dashboard starts a local instance's dashboard; a cluster's is its head's "
            "('ray start --head --include-dashboard true')"
        )
    from crowdnav_parallel.ray_backend import ray_session

    with ray_session(
        args.address,
        num_cpus=args.workers if args.address is None else None,
        dashboard=dashboard,
        on_start=lambda line: print(f"crowdnav: Ray: {line}", file=sys.stderr),
    ):
        yield


def add_budget_file_argument(p: argparse.ArgumentParser) -> None:
    """--budget-file: budget values read before the --budget overrides (:func:`budget_items`)."""
    p.add_argument(
        "--budget-file",
        default=None,
        metavar="FILE",
        help="budget values from a JSON file's \"budget\" object, e.g. crowdnav tune's "
        "best.json (before --budget overrides)",
    )


def budget_items(args: argparse.Namespace) -> list[str]:
    """The ``KEY=VALUE`` budget items of --budget-file, then of --budget (which win)."""
    from seqgail_algo.benchmark.tune import budget_items_from_file

    items = budget_items_from_file(args.budget_file) if args.budget_file else []
    return [*items, *args.budget]


def add_trusted_argument(p: argparse.ArgumentParser) -> None:
    """``--trusted``: the one opt-in to unpickling a model file."""
    p.add_argument(
        "--trusted",
        action="store_true",
        help="also load a model file that holds pickled objects its plain data does not "
        "describe (saved by an earlier version or by other code): unpickling them runs code "
        "stored in the file, so only for files you trust",
    )


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    """--plan and --planner NAME=VALUE (the receding-horizon planner's settings)."""
    p.add_argument(
        "--plan",
        action="store_true",
        help="plan whole paths with the model: sample candidate paths from it on the people "
        "predicted at constant velocity, execute the cheapest one's first moves, replan "
        "(seqgail_algo.planner; --shield-margin / --shield-lookahead set its layer)",
    )
    p.add_argument(
        "--planner",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a planner setting (repeatable), e.g. --planner n_candidates=32; see docs/planner.md",
    )


def plan_setting(args: argparse.Namespace) -> dict[str, Any] | None:
    """The planner settings of --planner when --plan was given (checked against the
    planner's config: every error at once), else None (``ValueError`` for --planner
    without --plan)."""
    from seqgail_algo.benchmark.budget import setting_value
    from seqgail_algo.planner.config import PlannerConfig

    settings: dict[str, Any] = {}
    for item in args.planner:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--planner takes NAME=VALUE, got {item!r}")
        try:
            settings[name.strip()] = setting_value(text.strip())
        except ValueError:
            raise ValueError(f"--planner {name.strip()}: {text!r} is not a number") from None
    if not args.plan:
        if settings:
            raise ValueError("--planner needs --plan")
        return None
    PlannerConfig.from_kwargs(**settings)  # every error now, before the model loads
    return settings
