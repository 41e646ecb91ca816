"""``crowdnav train`` and ``crowdnav evaluate``: one model, trained and scored as the benchmark
does."""

from __future__ import annotations

import argparse
from pathlib import Path

from seqgail_algo.cli.options import (
    add_budget_file_argument,
    add_plan_arguments,
    add_shield_arguments,
    add_trusted_argument,
    budget_items,
    plan_setting,
    shield_setting,
)


def _train(args: argparse.Namespace) -> None:
    """``crowdnav train``: one model, saved with its json."""
    from seqgail_algo.benchmark.commands import train

    path, info = train(
        args.kind,
        Path(args.out),
        demos=args.demos,
        env_id=args.env,
        timesteps=args.timesteps,
        seed=args.seed,
        preset=args.preset,
        budget_items=tuple(budget_items(args)),
        progress_bar=not args.no_progress,
    )
    steps = f", {info.env_steps:,} env steps" if info.env_steps else ""
    print(
        f"trained {info.kind} (seed {info.seed}) in {info.env_id} {info.env_kwargs} in "
        f"{info.train_wall_s:.1f} s{steps}; budget {info.budget}"
    )
    print(f"wrote {path} and {path.with_suffix('.json')}")


def add_train_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav train`` command (its options added when it is chosen: the trainers'
    table they list imports the learners' configs)."""
    sub.add_parser(
        "train",
        help="train one model (seqgail, gail, bc, dagger, bc-lstm, ppo, maskable-ppo, fcn)",
        arguments=_train_arguments,
    )


def _train_arguments(t: argparse.ArgumentParser) -> None:
    """``crowdnav train``'s description and options (a :class:`DeferredParser`'s ``arguments``)."""
    from seqgail_algo.benchmark.methods import TRAINERS

    t.description = (
        "Train one model as the benchmark does and save it to OUT/model.zip "
        "(model.pt for the FCN) with OUT/model.json (its kind, env id and options, "
        "demonstrations, seed, budget, training time); SB3 learners also log "
        "OUT/progress.csv. --timesteps means: "
        + "; ".join(f"{k}: {t.steps_help}" for k, t in TRAINERS.items())
        + ". Other budgets come from --preset and --budget."
    )
    t.add_argument("kind", choices=list(TRAINERS), help="what to train")
    t.add_argument(
        "--demos",
        default=None,
        metavar="ID",
        help="demonstrations (Minari id or path); the model trains in the dataset's env. "
        "Required except for ppo / maskable-ppo, which only take the env from it",
    )
    t.add_argument(
        "--env",
        default=None,
        metavar="ENV_ID",
        help="env id for ppo / maskable-ppo without --demos (e.g. CrowdNav-v0)",
    )
    t.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="the kind's main budget (see above; default: the preset's)",
    )
    t.add_argument("--seed", type=int, default=0, help="training seed (default: 0)")
    t.add_argument("--out", required=True, help="output folder")
    t.add_argument(
        "--preset",
        default="quick",
        help="budget defaults: quick or full (default: quick)",
    )
    t.add_argument(
        "--budget",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a budget value, e.g. --budget gail_timesteps=50000, or a learner's "
        "setting by its own name, e.g. --budget seqgail.n_rollouts=4 (repeatable)",
    )
    add_budget_file_argument(t)
    t.add_argument("--no-progress", action="store_true", help="no progress bars")
    t.set_defaults(func=_train)


def _evaluate(args: argparse.Namespace) -> None:
    """``crowdnav evaluate``: a saved model on a test set against the expert."""
    plan = plan_setting(args)  # its errors before torch loads
    from seqgail_algo.benchmark.commands import evaluate

    table, out = evaluate(
        args.model,
        args.set,
        args.episodes,
        out=Path(args.out) if args.out else None,
        fcn_rrtstar=args.fcn_rrtstar,
        progress_bar=not args.no_progress,
        shield=shield_setting(args),
        trusted=args.trusted,
        plan=plan,
    )
    print(table)
    print(f"wrote {out}/metrics.json and metrics.csv")


def add_evaluate_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav evaluate`` command."""
    e = sub.add_parser(
        "evaluate",
        help="evaluate a saved model on a test set against the RRT* expert",
        description="Load a saved model (by the json next to it), play it on the first "
        "EPISODES test scenarios of a test set, and compare each episode with the RRT* "
        "expert's on the same scenario (distance metric, feature-count errors, navigation "
        "metrics). Prints the table; writes metrics.json and metrics.csv (and caches the "
        "expert's runs) in OUT.",
    )
    e.add_argument("model", metavar="MODEL", help="model.zip / model.pt, or its folder")
    e.add_argument("--set", required=True, help="test set: open, room, dense or corridor")
    e.add_argument("--episodes", type=int, default=20, help="test scenarios (default: 20)")
    e.add_argument("--out", default=None, help="output folder (default: MODEL's folder/eval_<set>)")
    e.add_argument(
        "--fcn-rrtstar",
        action="store_true",
        help="for an FCN model: plan with FCN-RRT* instead of greedy following",
    )
    add_shield_arguments(e)
    add_plan_arguments(e)
    add_trusted_argument(e)
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(func=_evaluate)
