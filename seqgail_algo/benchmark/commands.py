"""``crowdnav train`` and ``crowdnav evaluate``: one model at a time, the benchmark's way."""

from __future__ import annotations

# First: without the learners' extra, an error naming its install command.
import seqgail_algo.common.need_algos  # noqa: F401

# isort: split
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from crowdnav_env.episodes import Policy
from crowdnav_env.evaluation import compare, play
from seqgail_algo.benchmark.budget import PRESETS, SLOT_OPTIONS
from seqgail_algo.benchmark.jobs import (
    Job,
    clean_row,
    expert_runs_for,
    job_status,
    load_reference,
    run_job,
)
from seqgail_algo.benchmark.methods import (
    ModelInfo,
    TrainContext,
    get_trainer,
    read_info,
    train_model,
)
from seqgail_algo.benchmark.models import evaluation_set, resolve_model_path, train_setup
from seqgail_algo.benchmark.report import rows_table, write_rows_csv
from seqgail_algo.benchmark.sets import get_set
from seqgail_algo.models import looks_like_name


def train(
    kind: str,
    out: Path,
    demos: str | None = None,
    env_id: str | None = None,
    timesteps: int | None = None,
    seed: int = 0,
    preset: str = "quick",
    budget_items: tuple[str, ...] = (),
    progress_bar: bool = True,
    slim: bool = False,
) -> tuple[Path, ModelInfo]:
    """Train one model of ``kind`` and save it as ``out/model.zip`` (``.pt``) + ``.json``.

    :param timesteps: the kind's main budget (see ``Trainer.steps_help``); None: the preset's.
    :param budget_items: ``KEY=VALUE`` budget overrides.
    :param slim: save only what ``predict`` needs (SeqGAIL's kinds: ``save(path, slim=True)``).
    """
    setup = train_setup(kind, demos, env_id, timesteps, preset, budget_items, slim)
    trainer = setup.trainer
    out = Path(out)
    torch.set_num_threads(1)
    ctx = TrainContext(
        setup.world_id,
        setup.env_kwargs,
        demos if trainer.needs_demos else None,
        seed,
        setup.budget,
        log_dir=out,
        progress_bar=progress_bar,
    )
    path = out / f"model{trainer.suffix}"
    _, info = train_model(trainer, ctx, path, slim)
    return path, info


def model_policy(
    model_path: Path,
    env: gym.Env,
    fcn_rrtstar: bool = False,
    fcn_bias: float = 0.5,
    shield: tuple[float, int] | None = None,
    trusted: bool = False,
    plan: dict[str, Any] | None = None,
) -> tuple[Policy, ModelInfo]:
    """A saved model as a policy acting in ``env`` (FCN-RRT* on an FCN if asked).

    :param shield: (margin m, look-ahead steps) of the safety layer to act behind, or None.
    :param trusted: also load a file that needs unpickling (which can run code from it).
    :param plan: plan whole paths with the model (:class:`~seqgail_algo.planner.PathPlanner`)
        with these planner settings ({}: its defaults; ``shield`` sets its layer's margin and
        look-ahead), or None.
    """
    info = read_info(model_path)
    trainer = get_trainer(info.kind)
    model = trainer.load(model_path, env, trusted=trusted)
    if fcn_rrtstar:
        if info.kind != "fcn":
            raise ValueError(f"--fcn-rrtstar needs an FCN model, {model_path} is {info.kind}")
        if shield is not None:
            raise ValueError("--shield is for learned policies; FCN-RRT* plans its own moves")
        from crowdnav_env.planning import OTHER_SEED
        from seqgail_algo.fcn import FCNRRTStarExpert

        # Not the reference expert's seed (evaluate compares with it): see OTHER_SEED.
        return FCNRRTStarExpert(model, env, fcn_bias=fcn_bias, seed=OTHER_SEED), info
    if plan is not None:
        from seqgail_algo.planner import PathPlanner

        if fcn_rrtstar or info.kind == "fcn":
            raise ValueError(f"--plan needs a generator of paths (SeqGAIL, BC), not {info.kind}")
        layer = (
            {} if shield is None else {"shield_margin": shield[0], "shield_lookahead": shield[1]}
        )
        return PathPlanner(model, env, **{**layer, **plan}), info
    policy = trainer.policy(model, env)
    if shield is not None:
        from seqgail_algo.common.shield import shielded

        policy = shielded(policy, env, margin=shield[0], lookahead=shield[1], model=model)
    return policy, info


def model_env(model_path: Path, env_id: str | None = None, **extra: Any) -> gym.Env:
    """An env for a saved model: ``env_id`` (or the model's own) with the observation the
    model reads."""
    info = read_info(model_path)
    trainer = get_trainer(info.kind)
    if trainer.observation == "dict":
        extra["observation"] = "dict"
    if env_id is None:
        return gym.make(info.env_id, **{**info.env_kwargs, **extra})
    reads = (*SLOT_OPTIONS, "gap_lookahead")
    slots = {k: v for k, v in info.env_kwargs.items() if k in reads}  # what it reads
    return gym.make(env_id, **{**slots, **extra})


@dataclass(frozen=True)
class Evaluation:
    """A saved model's episodes on test scenarios beside the expert's (:func:`evaluation`).

    :param name: the row's name (``seqgail``, ``seqgail+plan``, ...).
    :param path: the model file.
    :param info: its json.
    :param rows: one per test scenario (:func:`~crowdnav_env.evaluation.compare`'s).
    :param expert_rows: the expert's on the same scenarios.
    """

    name: str
    path: Path
    info: ModelInfo
    rows: list[dict[str, Any]]
    expert_rows: list[dict[str, Any]]


def evaluation(
    model_path: str | Path,
    set_name: str,
    seeds: list[int],
    cache: Path,
    fcn_rrtstar: bool = False,
    progress_bar: bool = True,
    shield: tuple[float, int] | None = None,
    trusted: bool = False,
    plan: dict[str, Any] | None = None,
) -> Evaluation:
    """Play a saved model (a file, a folder or a shipped model's name) on the test ``seeds``
    of a set against the expert, whose runs are kept under ``cache`` (and run first when they
    are missing). ``plan``, ``shield``, ``trusted``: see :func:`model_policy`."""
    path = resolve_model_path(model_path)
    tset = get_set(set_name)
    torch.set_num_threads(1)
    env = model_env(path, tset.env_id)
    policy, info = model_policy(path, env, fcn_rrtstar, shield=shield, trusted=trusted, plan=plan)
    expert_job = Job("expert", set_name)  # after the model loaded: its errors come first
    budget = PRESETS["quick"]["budget"]  # the expert has no budget
    if job_status(expert_job, cache, budget, seeds) != "done":
        run_job(expert_job, cache, budget, seeds)
    runs = play(env, policy, seeds, desc=f"{info.kind} on {set_name}", progress_bar=progress_bar)
    env.close()
    rows = [
        clean_row(r) for r in compare(runs, expert_runs_for(runs, load_reference(cache, set_name)))
    ]
    expert_rows = json.loads((expert_job.dir(cache) / "metrics.json").read_text())["rows"]
    expert_rows = [r for r in expert_rows if r["seed"] in set(seeds)]
    name = f"{info.kind}" + (" (FCN-RRT*)" if fcn_rrtstar else "")
    name += "+plan" if plan is not None else "+shield" if shield else ""
    return Evaluation(name, path, info, rows, expert_rows)


def default_out(model: str | Path, set_name: str) -> Path:
    """Where ``crowdnav evaluate`` writes by default: ``eval_<set>`` beside a model file, and
    ``eval/<name with dashes>/<set>`` in the current folder for a shipped model's name (the
    package's folder is not written)."""
    if looks_like_name(model) and not Path(model).exists():
        return Path("eval") / str(model).replace("/", "-") / set_name
    return resolve_model_path(model).parent / f"eval_{set_name}"


def evaluate(
    model_path: str | Path,
    set_name: str | None,
    episodes: int,
    out: Path | None = None,
    fcn_rrtstar: bool = False,
    progress_bar: bool = True,
    shield: tuple[float, int] | None = None,
    trusted: bool = False,
    plan: dict[str, Any] | None = None,
) -> tuple[str, Path]:
    """Play a saved model on the set's first ``episodes`` test seeds against the expert
    (whose runs are cached under ``out``); write ``metrics.json`` and ``metrics.csv``.

    :param model_path: a model file, its folder, or a shipped model's name
        (``crowdnav/room/seqgail``).
    :param set_name: the test set (None: a shipped model's own; see :func:`evaluation_set`).
    :param out: the output folder (None: :func:`default_out`).
    :param trusted: also load a model file that needs unpickling (which can run code from it).
    :param plan: act as the planner with these settings (see :func:`model_policy`), or None.
    :return: the printed table and the output folder.
    """
    set_name = evaluation_set(model_path, set_name)
    seeds = get_set(set_name).seeds(episodes)
    out = Path(out) if out is not None else default_out(model_path, set_name)
    out.mkdir(parents=True, exist_ok=True)
    e = evaluation(
        model_path, set_name, seeds, out, fcn_rrtstar, progress_bar, shield, trusted, plan
    )
    (out / "metrics.json").write_text(
        json.dumps(
            {"model": str(e.path), "info": e.info.__dict__, "set": set_name, "rows": e.rows},
            indent=1,
        )
    )
    named = {e.name: e.rows, "expert": e.expert_rows}
    write_rows_csv(out / "metrics.csv", named)
    return rows_table(named), out
