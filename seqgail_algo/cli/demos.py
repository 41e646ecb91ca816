"""``crowdnav demos generate|list``: demonstration datasets."""

from __future__ import annotations

import argparse
import json
import time

import crowdnav_env
from seqgail_algo.cli.options import add_backend_arguments


def _demos_generate(args: argparse.Namespace) -> None:
    """``crowdnav demos generate``: expert episodes on training seeds -> a Minari dataset."""
    import shlex

    from crowdnav_env.datasets import generate_demonstrations, load_demonstrations

    policy_kwargs = _json_object("--policy-kwargs", args.policy_kwargs)
    env_options = _json_object("--env-options", args.env_options)
    workers = 1 if args.workers is None and args.backend == "local" else args.workers
    argv = ["crowdnav", "demos", "generate"]
    for flag, value in (("--env", args.env), ("--scenario", args.scenario)):
        if value is not None:
            argv += [flag, value]
    argv += ["--episodes", str(args.episodes)]
    if workers is not None:
        argv += ["--workers", str(workers)]
    if args.n_humans is not None:
        argv += ["--n-humans", str(args.n_humans)]
    argv += ["--seed-start", str(args.seed_start)]
    for flag, value in (("--policy", args.policy), ("--out", args.out), ("--id", args.id)):
        if value is not None:
            argv += [flag, str(value)]
    if policy_kwargs:
        argv += ["--policy-kwargs", json.dumps(policy_kwargs)]
    if env_options:
        argv += ["--env-options", json.dumps(env_options)]
    if args.overwrite:
        argv.append("--overwrite")
    if args.backend != "local":
        argv += ["--backend", args.backend]
    if args.address is not None:
        argv += ["--address", args.address]
    started = time.perf_counter()
    path = generate_demonstrations(
        scenario=args.scenario,
        episodes=args.episodes,
        workers=workers,
        out=args.out,
        dataset_id=args.id,
        policy=args.policy,
        n_humans=args.n_humans,
        env_options=env_options,
        seed_start=args.seed_start,
        progress=not args.no_progress,
        policy_kwargs=policy_kwargs,
        overwrite=args.overwrite,
        command=shlex.join(argv),
        backend=args.backend,
        address=args.address,
        env_id=args.env,
    )
    seconds = time.perf_counter() - started
    dataset = load_demonstrations(path)
    print(
        f"wrote {dataset.id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
        f"in {seconds:.1f} s ({rate_text(dataset.total_episodes, seconds, 'episode')}) to {path}"
    )


def rate_text(count: int, seconds: float, unit: str) -> str:
    """``count`` per second, or seconds per ``unit`` when that is under one a second (never
    "0.0 episodes/s")."""
    if count <= 0 or seconds <= 0:
        return f"no {unit}s" if count <= 0 else f"{count} {unit}s"
    rate = count / seconds
    if rate >= 1:
        return f"{rate:.1f} {unit}s/s"
    return f"{seconds / count:.1f} s per {unit}"


def _json_object(flag: str, text: str | None) -> dict:
    """The JSON object a flag holds ({} when not given); ``ValueError`` naming the flag."""
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(
            f"{flag} must be a JSON object, e.g. '{{\"n_humans\": 10}}': {e}"
        ) from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag} must be a JSON object, got {text!r}")
    return value


def _demos_list(args: argparse.Namespace) -> None:
    """``crowdnav demos list``: datasets under demos/, Minari's path and --path folders."""
    from crowdnav_env.datasets import list_demonstrations, search_roots

    roots = [*search_roots(), *args.path]
    found = list_demonstrations(args.path)
    print("looked in: " + ", ".join(str(r) for r in roots))
    if not found:
        print("no demonstration datasets")
        return
    width = max(len(k) for k in found)
    for dataset_id, e in found.items():
        what = (
            f"unreadable: {e['error']}"
            if e.get("error")
            else f"{e['episodes']:>6} episodes {e['steps']:>8} steps  {e['algorithm']}"
        )
        print(f"{dataset_id:<{width}}  {what}  ({e['path']})")
        for hidden in e.get("hidden", []):
            print(f"{'':<{width}}  hidden by the copy above (load it by path): {hidden['path']}")


def add_demos_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav demos`` command: ``generate`` and ``list``."""
    d = sub.add_parser("demos", help="generate or list demonstration datasets (Minari)")
    dsub = d.add_subparsers(dest="demos_command", required=True)
    _add_generate_parser(dsub)
    _add_list_parser(dsub)


def _add_generate_parser(dsub: argparse._SubParsersAction) -> None:
    """``crowdnav demos generate``."""
    g = dsub.add_parser(
        "generate",
        help="run an expert over training seeds and write a Minari dataset",
        description="Run a demonstrator over scenario seeds of the training split, in "
        "parallel processes (or Ray tasks: --backend ray), and write a Minari dataset (hdf5). "
        "An interrupted run keeps its finished chunks under <out>/.crowdnav-work/ and resumes "
        "when rerun with the same arguments (on either backend); the dataset only appears "
        "under its id once complete.",
    )
    _add_play_arguments(g)
    _add_output_arguments(g)
    _add_demonstrator_arguments(g)
    g.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing dataset with this id and discard unfinished work of a "
        "different configuration",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.set_defaults(func=_demos_generate)


def _add_play_arguments(g: argparse.ArgumentParser) -> None:
    """What to play and where: --scenario, --env, --episodes, --workers and the backend's."""
    g.add_argument(
        "--scenario",
        default=None,
        choices=sorted(crowdnav_env.SCENARIOS),
        help="scenario family (default: room)",
    )
    g.add_argument(
        "--env",
        default=None,
        metavar="ID",
        help="the Gymnasium env to play instead of a CrowdNav scenario, e.g. highway-fast-v0 "
        "with --policy highway-idm (pip install 'crowdnav-seqgail[highway]'); its own "
        "options go in --env-options",
    )
    g.add_argument(
        "--episodes", type=int, default=1000, help="episodes, one per seed (default: 1000)"
    )
    g.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes, or Ray tasks at once with --backend ray (default: 1; with "
        "--backend ray, one per CPU of the cluster)",
    )
    add_backend_arguments(g)


def _add_output_arguments(g: argparse.ArgumentParser) -> None:
    """Where the dataset goes: --out and --id."""
    g.add_argument(
        "--out",
        default=None,
        help="datasets root folder; the dataset goes to OUT/<id>/ (default: Minari's "
        "path, $MINARI_DATASETS_PATH or ~/.minari/datasets; use 'demos' to ship it)",
    )
    g.add_argument(
        "--id",
        default=None,
        help="dataset id namespace/name-vN (default: crowdnav/<scenario>/<policy>-vN, or "
        "<env name>/<policy>-vN with --env; the first version no other searched folder "
        "holds: -v0 unless demos/ ships it)",
    )


def _add_demonstrator_arguments(g: argparse.ArgumentParser) -> None:
    """The demonstrator and the world it plays: --policy, --policy-kwargs, --n-humans,
    --env-options and --seed-start."""
    from crowdnav_env.agents.demonstrators import DEMONSTRATORS, default_demonstrator

    default = default_demonstrator()
    g.add_argument(
        "--policy",
        default=None,
        help=f"demonstrator, one of {sorted(DEMONSTRATORS)} (default in CrowdNav: rrtstar "
        f"when registered; now: {default or 'none, so choose one'}; required with --env)",
    )
    g.add_argument(
        "--policy-kwargs",
        default=None,
        metavar="JSON",
        help="demonstrator arguments as a JSON object, e.g. '{\"margin\": 0.2}'",
    )
    g.add_argument("--n-humans", type=int, default=None, help="people per scenario (default: 5)")
    g.add_argument(
        "--env-options",
        default=None,
        metavar="JSON",
        help="other env options (CrowdNavConfig fields; another env's keyword arguments, "
        'e.g. \'{"config": {"lanes_count": 4}}\' for highway-env) as a JSON object',
    )
    train = crowdnav_env.SPLITS["train"]
    g.add_argument(
        "--seed-start",
        type=int,
        default=train.start,
        help=f"first scenario seed; all seeds must lie in the training split "
        f"{train.start}..{train.stop - 1} (default: {train.start})",
    )


def _add_list_parser(dsub: argparse._SubParsersAction) -> None:
    """``crowdnav demos list``."""
    ls = dsub.add_parser(
        "list",
        help="list datasets under demos/ and Minari's path",
        description="List demonstration datasets (id, episodes, steps, algorithm) found under "
        "the repository's demos/ folder, Minari's datasets path and any --path folders.",
    )
    ls.add_argument(
        "--path", action="append", default=[], help="another datasets root (repeatable)"
    )
    ls.set_defaults(func=_demos_list)
