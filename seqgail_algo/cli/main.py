"""The ``crowdnav`` command line.

crowdnav render goal-seeking --scenario room --seed 3 --out episode.gif
crowdnav quickstart --out results/quickstart
crowdnav benchmark --preset quick
crowdnav train seqgail --demos crowdnav/room/rrtstar-v0 --timesteps 5000 --out models/seqgail
crowdnav evaluate models/seqgail/model.zip --set room --episodes 20
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import crowdnav_env
from crowdnav_env.agents.policies import GoalSeekingPolicy
from crowdnav_env.episodes import EpisodeRecord, run_episode, save_gif

POLICIES = ("expert", "goal-seeking", "straight", "random")


class _RandomMaskedPolicy:
    """Uniformly random among the allowed actions (reads the mask from the observation)."""

    def __init__(self, n_actions: int, seed: int) -> None:
        self.n = n_actions
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        valid = np.flatnonzero(np.asarray(observation)[-self.n :] > 0.5)
        return (self.rng.choice(valid) if len(valid) else self.n - 1), None


def _make_policy(name: str, env: gym.Env, seed: int):
    config = env.unwrapped.config
    if name == "expert":
        from crowdnav_env.planning import RRTStarExpert

        return RRTStarExpert(env)
    if name == "goal-seeking":
        return GoalSeekingPolicy(config, avoid_people=True)
    if name == "straight":
        return GoalSeekingPolicy(config, avoid_people=False)
    return _RandomMaskedPolicy(config.n_actions, seed)


def _env_options(args: argparse.Namespace) -> dict:
    """Options given on the command line (None: not given)."""
    options = {"scenario": args.scenario, "n_humans": args.n_humans}
    options = {k: v for k, v in options.items() if v is not None}
    if args.robot_visible:
        options["robot_visible"] = True
    return options


def _render_setup(args: argparse.Namespace) -> tuple[str, dict, Any, str]:
    """(env id, env options, policy factory env -> policy, label) of ``crowdnav render``: a
    named policy in CrowdNav-v0 (room, 5 people by default), or a saved model in the world
    it was trained in (``--scenario`` / ``--n-humans`` override it)."""
    if args.policy in POLICIES:
        options = {"scenario": "room", "n_humans": 5, **_env_options(args)}
        return (
            "CrowdNav-v0",
            options,
            lambda env: _make_policy(args.policy, env, args.seed),
            args.policy,
        )
    from seqgail_algo.benchmark.commands import model_policy, resolve_model_path
    from seqgail_algo.benchmark.methods import get_trainer, read_info

    if not Path(args.policy).exists():
        raise ValueError(
            f"policy must be one of {list(POLICIES)} or a saved model (a file with its .json "
            f"beside it, or a folder holding model.zip / model.pt), got {args.policy!r}"
        )
    path = resolve_model_path(args.policy)
    info = read_info(path)
    options = {**info.env_kwargs, **_env_options(args)}
    if get_trainer(info.kind).observation == "dict":
        options["observation"] = "dict"
    label = f"{info.kind} model" + (" (FCN-RRT*)" if args.fcn_rrtstar else "")
    return (
        info.env_id,
        options,
        lambda env: model_policy(path, env, args.fcn_rrtstar)[0],
        label,
    )


def render_episode(args: argparse.Namespace) -> EpisodeRecord:
    """``crowdnav render``: play one episode, write a GIF and (optionally) a PNG figure."""
    from crowdnav_env.rendering import save_episode_figure

    env_id, options, make_policy, label = _render_setup(args)
    env = gym.make(env_id, render_mode="rgb_array", **options)
    record = run_episode(env, make_policy(env), scenario_seed=args.seed, record_frames=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_gif(record.frames, str(out), fps=env.metadata["render_fps"])
    figure = Path(args.figure) if args.figure else out.with_suffix(".png")
    expert = None
    if getattr(args, "with_expert", False):
        from crowdnav_env.planning import RRTStarExpert

        flat = {k: v for k, v in options.items() if k != "observation"}
        expert_env = gym.make(env_id, **flat)
        expert = run_episode(expert_env, RRTStarExpert(expert_env), scenario_seed=args.seed)
        expert_env.close()
    scenario = options.get("scenario", env.unwrapped.config.scenario)
    save_episode_figure(
        figure,
        record.scenario,
        record.robot_path,
        record.human_positions,
        demo_path=None if expert is None else expert.robot_path,
        title=f"{label}{' policy' if args.policy in POLICIES else ''}, {scenario}, "
        f"seed {args.seed}",
        path_label=label,
        demo_label="RRT* expert",
    )
    env.close()
    print(f"{label} on {scenario} (seed {args.seed}): {_outcome(record)}")
    if expert is not None:
        print(f"RRT* expert on the same scenario: {_outcome(expert)}")
    print(f"wrote {out} ({len(record.frames)} frames) and {figure}")
    return record


def _outcome(record: EpisodeRecord) -> str:
    m = record.metrics
    what = (
        "success"
        if m["success"]
        else (f"collision ({m['collision']})" if m["collision"] else "timeout")
    )
    return (
        f"{what} after {m['steps']} steps, path {m['path_length']:.2f} m, "
        f"min gap to people {m['min_human_distance']:.2f} m"
    )


def quickstart(args: argparse.Namespace) -> None:
    """``crowdnav quickstart``: a rendered episode, a small evaluation and env throughput."""
    from seqgail_algo.cli.throughput import batched_observation_rate, random_valid_steps

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    ns = argparse.Namespace(
        policy="goal-seeking",
        scenario=args.scenario,
        n_humans=args.n_humans,
        seed=args.seed,
        out=str(out / "episode.gif"),
        figure=str(out / "episode.png"),
        robot_visible=False,
    )
    render_episode(ns)

    print(
        f"\nThe RRT* expert ({args.expert_episodes} test scenarios per id) and two reference "
        f"policies ({args.episodes}):"
    )
    test = crowdnav_env.SPLITS["test"]
    rows = []
    for env_id in ("CrowdNav-CircleCrossing-v0", "CrowdNav-v0", "CrowdNav-Corridor-v0"):
        env = gym.make(env_id)
        for name in ("expert", "goal-seeking", "straight"):
            policy = _make_policy(name, env, 0)
            n = args.expert_episodes if name == "expert" else args.episodes
            recs = [run_episode(env, policy, scenario_seed=test.start + i) for i in range(n)]
            row = {"env": env_id, "policy": name}
            for key in ("success", "collision", "timeout"):
                row[key] = float(np.mean([bool(r.metrics[key]) for r in recs]))
            rows.append(row)
            print(
                f"  {env_id:<28} {name:<13} success {rows[-1]['success']:.0%}  "
                f"collision {rows[-1]['collision']:.0%}  timeout {rows[-1]['timeout']:.0%}"
            )

    print(f"\nThroughput ({args.steps} random valid steps per row, one process):")
    cart = random_valid_steps(gym.make("CartPole-v1"), args.steps)["steps_per_s"]
    perf = {"CartPole-v1": cart}
    for n in (5, 20):
        r = random_valid_steps(gym.make("CrowdNav-CircleCrossing-v0", n_humans=n), args.steps)
        perf[f"circle_crossing_{n}"] = r["steps_per_s"]
        print(
            f"  circle_crossing, {n:>2} people: {r['steps_per_s']:>8,.0f} steps/s "
            f"({r['steps_per_s'] / cart:.2f}x CartPole-v1 at {cart:,.0f})"
        )
    rate = batched_observation_rate("CrowdNav-v0", batch=10_000)
    perf["batched_observe_room_5"] = rate
    print(f"  batched observe (room, 5 people, batch 10,000): {rate:,.0f} positions/s")
    (out / "summary.json").write_text(json.dumps({"reference": rows, "throughput": perf}, indent=2))
    print(
        f"\nwrote {out}/episode.gif, episode.png, summary.json "
        f"in {time.perf_counter() - started:.0f} s"
    )


def _demos_generate(args: argparse.Namespace) -> None:
    """``crowdnav demos generate``: expert episodes on training seeds -> a Minari dataset."""
    import shlex

    from crowdnav_env.datasets import generate_demonstrations, load_demonstrations

    policy_kwargs = json.loads(args.policy_kwargs) if args.policy_kwargs else {}
    env_options = json.loads(args.env_options) if args.env_options else {}
    if not isinstance(policy_kwargs, dict) or not isinstance(env_options, dict):
        raise ValueError("--policy-kwargs and --env-options take a JSON object")
    argv = ["crowdnav", "demos", "generate", "--scenario", args.scenario]
    argv += ["--episodes", str(args.episodes), "--workers", str(args.workers)]
    argv += ["--n-humans", str(args.n_humans), "--seed-start", str(args.seed_start)]
    for flag, value in (("--policy", args.policy), ("--out", args.out), ("--id", args.id)):
        if value is not None:
            argv += [flag, str(value)]
    if policy_kwargs:
        argv += ["--policy-kwargs", json.dumps(policy_kwargs)]
    if env_options:
        argv += ["--env-options", json.dumps(env_options)]
    if args.overwrite:
        argv.append("--overwrite")
    started = time.perf_counter()
    path = generate_demonstrations(
        scenario=args.scenario,
        episodes=args.episodes,
        workers=args.workers,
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
    )
    seconds = time.perf_counter() - started
    dataset = load_demonstrations(path)
    print(
        f"wrote {dataset.id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
        f"in {seconds:.1f} s ({dataset.total_episodes / seconds:.1f} episodes/s) to {path}"
    )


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


def add_demos_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav demos`` command: ``generate`` and ``list``."""
    from crowdnav_env.agents.demonstrators import DEMONSTRATORS, default_demonstrator

    d = sub.add_parser("demos", help="generate or list demonstration datasets (Minari)")
    dsub = d.add_subparsers(dest="demos_command", required=True)
    g = dsub.add_parser(
        "generate",
        help="run an expert over training seeds and write a Minari dataset",
        description="Run a demonstrator over scenario seeds of the training split, in "
        "parallel processes, and write a Minari dataset (hdf5). An interrupted run keeps its "
        "finished chunks under <out>/.crowdnav-work/ and resumes when rerun with the same "
        "arguments; the dataset only appears under its id once complete.",
    )
    g.add_argument(
        "--scenario",
        default="room",
        choices=sorted(crowdnav_env.SCENARIOS),
        help="scenario family (default: room)",
    )
    g.add_argument(
        "--episodes", type=int, default=1000, help="episodes, one per seed (default: 1000)"
    )
    g.add_argument("--workers", type=int, default=1, help="worker processes (default: 1)")
    g.add_argument(
        "--out",
        default=None,
        help="datasets root folder; the dataset goes to OUT/<id>/ (default: Minari's "
        "path, $MINARI_DATASETS_PATH or ~/.minari/datasets; use 'demos' to ship it)",
    )
    g.add_argument(
        "--id",
        default=None,
        help="dataset id namespace/name-vN (default: crowdnav/<scenario>/<policy>-v0)",
    )
    default = default_demonstrator()
    g.add_argument(
        "--policy",
        default=default,
        help=f"demonstrator, one of {sorted(DEMONSTRATORS)} (default: rrtstar when "
        f"registered; now: {default or 'none, so choose one'})",
    )
    g.add_argument(
        "--policy-kwargs",
        default=None,
        metavar="JSON",
        help="demonstrator arguments as a JSON object, e.g. '{\"margin\": 0.2}'",
    )
    g.add_argument("--n-humans", type=int, default=5, help="people per scenario (default: 5)")
    g.add_argument(
        "--env-options",
        default=None,
        metavar="JSON",
        help="other env options (CrowdNavConfig fields) as a JSON object",
    )
    train = crowdnav_env.SPLITS["train"]
    g.add_argument(
        "--seed-start",
        type=int,
        default=train.start,
        help=f"first scenario seed; all seeds must lie in the training split "
        f"{train.start}..{train.stop - 1} (default: {train.start})",
    )
    g.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing dataset with this id and discard unfinished work of a "
        "different configuration",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.set_defaults(func=_demos_generate)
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
        budget=parse_budget(args.budget, PRESETS[args.preset]["budget"]),
        out=args.out,
        workers=args.workers,
        overwrite=args.overwrite,
        progress=not args.no_progress,
        figures=not args.no_figures,
        command=shlex.join(["crowdnav", *args.argv]),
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
        print(f"  {name:<13} {m.title}")
    for name, p in PRESETS.items():
        print(f"preset {name}: {p['episodes']} episodes per set, training seeds {list(p['seeds'])}")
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
        help="quick: small budgets, 20 scenarios per set, 1 training seed (about 10 min on "
        "2 cores); full: larger budgets, 100 scenarios, training seeds 0 1 2 (default: quick)",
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
    b.add_argument(
        "--workers", type=int, default=2, help="worker processes (default: 2; 1: no pool)"
    )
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
        budget_items=tuple(args.budget),
        progress_bar=not args.no_progress,
    )
    steps = f", {info.env_steps:,} env steps" if info.env_steps else ""
    print(
        f"trained {info.kind} (seed {info.seed}) in {info.env_id} {info.env_kwargs} in "
        f"{info.train_wall_s:.1f} s{steps}; budget {info.budget}"
    )
    print(f"wrote {path} and {path.with_suffix('.json')}")


def add_train_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav train`` command."""
    from seqgail_algo.benchmark.methods import TRAINERS

    t = sub.add_parser(
        "train",
        help="train one model (seqgail, gail, bc, bc-lstm, ppo, maskable-ppo, fcn)",
        description="Train one model as the benchmark does and save it to OUT/model.zip "
        "(model.pt for the FCN) with OUT/model.json (its kind, env id and options, "
        "demonstrations, seed, budget, training time); SB3 learners also log "
        "OUT/progress.csv. --timesteps means: "
        + "; ".join(f"{k}: {t.steps_help}" for k, t in TRAINERS.items())
        + ". Other budgets come from --preset and --budget.",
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
        help="override a budget value, e.g. --budget seqgail_n_rollouts=4 (repeatable)",
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bars")
    t.set_defaults(func=_train)


def _evaluate(args: argparse.Namespace) -> None:
    """``crowdnav evaluate``: a saved model on a test set against the expert."""
    from seqgail_algo.benchmark.commands import evaluate

    table, out = evaluate(
        args.model,
        args.set,
        args.episodes,
        out=Path(args.out) if args.out else None,
        fcn_rrtstar=args.fcn_rrtstar,
        progress_bar=not args.no_progress,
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
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    e.set_defaults(func=_evaluate)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crowdnav", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def add_world(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--scenario",
            default="room",
            choices=sorted(crowdnav_env.SCENARIOS),
            help="scenario family (default: room)",
        )
        p.add_argument("--n-humans", type=int, default=5, help="number of people (0..50)")
        p.add_argument(
            "--seed",
            type=int,
            default=crowdnav_env.SPLITS["test"].start,
            help="scenario seed (default: the first test seed)",
        )

    r = sub.add_parser(
        "render",
        help="animate one episode of a policy or a saved model to a GIF (+ PNG)",
        description="Play one episode and write an animated GIF and a PNG figure of the "
        "whole episode. POLICY is a named policy or a saved model (from `crowdnav train` or "
        "`crowdnav benchmark`); a model plays in the world it was trained in.",
    )
    r.add_argument(
        "policy",
        metavar="POLICY",
        help="expert: the replanning RRT* expert (default weights); "
        "goal-seeking: straight to the goal dodging people predicted at "
        "constant velocity; straight: straight to the goal through the mask; "
        "random: uniform among allowed actions; or a MODEL file (model.zip / model.pt with "
        "its .json beside it) or the folder holding it",
    )
    r.add_argument(
        "--scenario",
        default=None,
        choices=sorted(crowdnav_env.SCENARIOS),
        help="scenario family (default: room, or the model's)",
    )
    r.add_argument(
        "--n-humans", type=int, default=None, help="number of people (default: 5, or the model's)"
    )
    r.add_argument(
        "--seed",
        type=int,
        default=crowdnav_env.SPLITS["test"].start,
        help="scenario seed (default: the first test seed)",
    )
    r.add_argument("--robot-visible", action="store_true", help="people react to the robot")
    r.add_argument("--out", default="episode.gif", help="GIF path (default: episode.gif)")
    r.add_argument(
        "--figure",
        default=None,
        help="PNG figure of the whole episode (default: the GIF path with .png)",
    )
    r.add_argument(
        "--with-expert",
        action="store_true",
        help="also play the RRT* expert on the same scenario and draw its path (dashed) in the PNG",
    )
    r.add_argument(
        "--fcn-rrtstar",
        action="store_true",
        help="for an FCN model: plan with FCN-RRT* instead of greedy following",
    )
    r.set_defaults(func=render_episode)

    q = sub.add_parser(
        "quickstart", help="render an episode, evaluate reference policies, measure throughput"
    )
    add_world(q)
    q.add_argument("--out", default="results/quickstart", help="output folder")
    q.add_argument(
        "--episodes", type=int, default=50, help="test scenarios per env id, reference policies"
    )
    q.add_argument(
        "--expert-episodes", type=int, default=10, help="test scenarios per env id, the expert"
    )
    q.add_argument("--steps", type=int, default=10_000, help="env steps per throughput row")
    q.set_defaults(func=quickstart)

    add_demos_parser(sub)
    add_benchmark_parser(sub)
    add_train_parser(sub)
    add_evaluate_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        code = args.func(args)
    except ValueError as e:  # bad options: say what is wrong, no traceback
        print(f"crowdnav: error: {e}", file=sys.stderr)
        return 2
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
