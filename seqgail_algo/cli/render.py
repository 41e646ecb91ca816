"""``crowdnav render``: one episode of a named policy or a saved model, as a GIF and a PNG."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import crowdnav_env
from crowdnav_env.agents.policies import GoalSeekingPolicy
from crowdnav_env.detection import masks_in_observations
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import EpisodeRecord, run_episode, save_gif
from crowdnav_env.safety import SafetyShield, ShieldedPolicy
from seqgail_algo.cli.options import add_shield_arguments, add_trusted_argument, shield_setting

POLICIES = ("expert", "goal-seeking", "straight", "random")


class _RandomMaskedPolicy:
    """Uniformly random among the allowed actions (reads the mask from the observation)."""

    def __init__(self, mask: slice, seed: int) -> None:
        self.mask = mask
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        allowed = masks_in_observations(observation, self.mask)
        assert allowed is not None  # self.mask is a slice
        valid = np.flatnonzero(allowed)
        return (self.rng.choice(valid) if len(valid) else len(allowed) - 1), None


def _make_policy(name: str, env: gym.Env, seed: int):
    base = unwrapped_crowdnav(env)
    config = base.config
    if name == "expert":
        from crowdnav_env.planning import RRTStarExpert

        return RRTStarExpert(env)
    if name == "goal-seeking":
        return GoalSeekingPolicy(config, avoid_people=True)
    if name == "straight":
        return GoalSeekingPolicy(config, avoid_people=False)
    return _RandomMaskedPolicy(base.mask_slice, seed)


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
            lambda env: _shield_named(_make_policy(args.policy, env, args.seed), env, args),
            args.policy + (" + safety layer" if args.shield else ""),
        )
    from seqgail_algo.benchmark.commands import model_policy, resolve_model_path
    from seqgail_algo.benchmark.methods import get_trainer, read_info
    from seqgail_algo.models import looks_like_name

    if not Path(args.policy).exists() and not looks_like_name(args.policy):
        raise ValueError(
            f"policy must be one of {list(POLICIES)} or a saved model (a file with its .json "
            f"beside it, a folder holding model.zip / model.pt, or a shipped model's name: "
            f"crowdnav models list), got {args.policy!r}"
        )
    path = resolve_model_path(args.policy)
    info = read_info(path)
    options = {**info.env_kwargs, **_env_options(args)}
    if get_trainer(info.kind).observation == "dict":
        options["observation"] = "dict"
    label = f"{info.kind} model" + (" (FCN-RRT*)" if args.fcn_rrtstar else "")
    label += " + safety layer" if args.shield else ""
    return (
        info.env_id,
        options,
        lambda env: model_policy(
            path, env, args.fcn_rrtstar, shield=shield_setting(args), trusted=args.trusted
        )[0],
        label,
    )


def _shield_named(policy: Any, env: gym.Env, args: argparse.Namespace) -> Any:
    """A named policy, behind the safety layer if asked (ranked by closeness: no scores)."""
    setting = shield_setting(args)
    if setting is None:
        return policy
    return ShieldedPolicy(policy, env, SafetyShield.for_env(env, *setting))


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
    scenario = options.get("scenario", unwrapped_crowdnav(env).config.scenario)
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


def add_render_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav render`` command."""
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
        "its .json beside it), the folder holding it, or a shipped model's name "
        "(crowdnav/room/seqgail: crowdnav models list)",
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
    add_shield_arguments(r)
    add_trusted_argument(r)
    r.set_defaults(func=render_episode)
