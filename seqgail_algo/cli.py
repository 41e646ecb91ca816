"""The ``crowdnav`` command line.

crowdnav render goal-seeking --scenario room --seed 3 --out episode.gif
crowdnav quickstart --out results/quickstart
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import crowdnav_env
from crowdnav_env.episodes import EpisodeRecord, run_episode, save_gif
from crowdnav_env.policies import GoalSeekingPolicy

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
    options = {"scenario": args.scenario, "n_humans": args.n_humans}
    if args.robot_visible:
        options["robot_visible"] = True
    return options


def render_episode(args: argparse.Namespace) -> EpisodeRecord:
    """``crowdnav render``: play one episode, write a GIF and (optionally) a PNG figure."""
    from crowdnav_env.rendering import save_episode_figure

    env = gym.make("CrowdNav-v0", render_mode="rgb_array", **_env_options(args))
    policy = _make_policy(args.policy, env, args.seed)
    record = run_episode(env, policy, scenario_seed=args.seed, record_frames=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_gif(record.frames, str(out), fps=env.metadata["render_fps"])
    figure = Path(args.figure) if args.figure else out.with_suffix(".png")
    save_episode_figure(
        figure,
        record.scenario,
        record.robot_path,
        record.human_positions,
        title=f"{args.policy} policy, {args.scenario}, seed {args.seed}",
    )
    env.close()
    print(f"{args.policy} on {args.scenario} (seed {args.seed}): {_outcome(record)}")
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
    from crowdnav_env.throughput import batched_observation_rate, random_valid_steps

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
    from crowdnav_env.demonstrators import DEMONSTRATORS, default_demonstrator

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

    r = sub.add_parser("render", help="animate one episode of a policy to a GIF (+ PNG)")
    r.add_argument(
        "policy",
        choices=POLICIES,
        help="expert: the replanning RRT* expert (default weights); "
        "goal-seeking: straight to the goal dodging people predicted at "
        "constant velocity; straight: straight to the goal through the mask; "
        "random: uniform among allowed actions",
    )
    add_world(r)
    r.add_argument("--robot-visible", action="store_true", help="people react to the robot")
    r.add_argument("--out", default="episode.gif", help="GIF path (default: episode.gif)")
    r.add_argument(
        "--figure",
        default=None,
        help="PNG figure of the whole episode (default: the GIF path with .png)",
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
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except ValueError as e:  # bad options: say what is wrong, no traceback
        print(f"crowdnav: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
