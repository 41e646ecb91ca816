"""``crowdnav train`` and ``crowdnav evaluate``: one model, trained and scored as the benchmark
does."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from seqgail_algo.cli.options import (
    add_budget_file_argument,
    add_plan_arguments,
    add_shield_arguments,
    add_trusted_argument,
    budget_items,
    plan_setting,
    shield_setting,
)

if TYPE_CHECKING:
    from seqgail_algo.benchmark.trainers import Trainer


def _check_train(args: argparse.Namespace) -> None:
    """``crowdnav train``'s arguments, checked before torch loads (``ValueError``)."""
    from seqgail_algo.benchmark.models import train_setup

    train_setup(
        args.kind,
        args.demos,
        args.env,
        args.timesteps,
        args.preset,
        tuple(budget_items(args)),
        args.slim,
    )


def _train(args: argparse.Namespace) -> None:
    """``crowdnav train``: one model, saved with its json."""
    from seqgail_algo.benchmark.commands import train
    from seqgail_algo.benchmark.trainers import get_trainer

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
        slim=args.slim,
    )
    steps = f", {info.env_steps:,} {_steps_unit(get_trainer(info.kind))}" if info.env_steps else ""
    print(
        f"trained {info.kind} (seed {info.seed}) in {info.env_id} {info.env_kwargs} in "
        f"{info.train_wall_s:.1f} s{steps}; budget {info.budget}"
    )
    print(f"wrote {path} and {path.with_suffix('.json')}")


def _steps_unit(trainer: Trainer) -> str:
    """What a trained model's ``num_timesteps`` counted (its json's ``env_steps``)."""
    if trainer.online:
        return "env steps"
    return _OFFLINE_UNITS.get(trainer.timesteps_key or "", "training samples")


#: What an offline learner's ``num_timesteps`` counts, by its ``--timesteps`` budget key.
_OFFLINE_UNITS = {"bc_pairs": "demonstration pairs", "fcn_images": "training images"}


def _timesteps_help(trainers: dict[str, Trainer]) -> str:
    """What ``--timesteps`` means, one clause per meaning (kinds sharing one named together;
    a kind's variants ``KIND-*`` as a pattern)."""
    kinds: dict[str, list[str]] = {}
    for kind, trainer in trainers.items():
        kinds.setdefault(trainer.steps_help, []).append(kind)
    clauses = []
    for meaning, names in kinds.items():
        first, rest = names[0], names[1:]
        if len(rest) > 1 and all(n.startswith(f"{first}-") for n in rest):
            who = f"{first} and its {len(rest)} variants ({first}-*)"
        else:
            who = ", ".join(names)
        clauses.append(f"{who}: {meaning}")
    return "; ".join(clauses)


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
        + _timesteps_help(TRAINERS)
        + ". Other budgets come from --preset and --budget."
    )
    t.add_argument(
        "kind", choices=list(TRAINERS), metavar="KIND", help=f"what to train: {', '.join(TRAINERS)}"
    )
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
    t.add_argument(
        "--slim",
        action="store_true",
        help="save only what acting needs (SeqGAIL's kinds: the generator's weights, about "
        "0.3 MB instead of 2.2 MB; training it further restarts the discriminator)",
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bars")
    t.set_defaults(func=_train, check=_check_train)


def _check_evaluate(args: argparse.Namespace) -> None:
    """``crowdnav evaluate``'s arguments, checked before torch loads (``ValueError``): the
    set, the episodes, the model file and its json, the planner settings."""
    from seqgail_algo.benchmark.models import evaluation_set, read_info, resolve_model_path
    from seqgail_algo.benchmark.sets import get_set

    get_set(evaluation_set(args.model, args.set)).seeds(args.episodes)
    read_info(resolve_model_path(args.model))
    plan_setting(args)


def _evaluate(args: argparse.Namespace) -> None:
    """``crowdnav evaluate``: a saved model on a test set against the expert."""
    plan = plan_setting(args)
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
    """The ``crowdnav evaluate`` command (its options added when it is chosen: the test sets
    they list come from the benchmark's registry)."""
    sub.add_parser(
        "evaluate",
        help="evaluate a saved model on a test set against the RRT* expert",
        arguments=_evaluate_arguments,
        description="Load a saved model (by the json next to it), play it on the first "
        "EPISODES test scenarios of a test set, and compare each episode with the RRT* "
        "expert's on the same scenario (distance metric, feature-count errors, navigation "
        "metrics). Prints the table; writes metrics.json and metrics.csv (and caches the "
        "expert's runs) in OUT.",
    )


def _evaluate_arguments(e: argparse.ArgumentParser) -> None:
    """``crowdnav evaluate``'s options (a :class:`DeferredParser`'s ``arguments``)."""
    from seqgail_algo.benchmark.sets import TEST_SETS

    e.add_argument(
        "model",
        metavar="MODEL",
        help="model.zip / model.pt, its folder, or a shipped model's name such as "
        "crowdnav/room/seqgail (crowdnav models list)",
    )
    other = "".join(
        f"; {name}: {s.env_id}, needs the {s.domain} extra"
        for name, s in TEST_SETS.items()
        if not s.crowdnav
    )
    e.add_argument(
        "--set",
        default=None,
        metavar="NAME",
        help=f"test set: {', '.join(TEST_SETS)} (crowdnav benchmark --list describes them{other}); "
        "required for a model file, a shipped model's own set by default",
    )
    e.add_argument("--episodes", type=int, default=20, help="test scenarios (default: 20)")
    e.add_argument(
        "--out",
        default=None,
        help="output folder (default: MODEL's folder/eval_<set>; for a shipped model, "
        "eval/<its name with dashes>/<set> here)",
    )
    e.add_argument(
        "--fcn-rrtstar",
        action="store_true",
        help="for an FCN model: plan with FCN-RRT* instead of greedy following",
    )
    add_shield_arguments(e)
    add_plan_arguments(e)
    add_trusted_argument(e)
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(func=_evaluate, check=_check_evaluate)
