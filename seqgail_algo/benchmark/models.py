"""Saved models and the world they are trained in: a saved model is ``<dir>/model.zip``
(``model.pt`` for the FCN) with ``<dir>/model.json`` beside it (:class:`ModelInfo`: its kind,
the env id and options it was trained in, the demonstrations, the seed, the budget and the
measured training time and env steps; :func:`train_model`, :func:`save_model`,
:func:`load_model`); :func:`training_world` and :func:`learner_world` choose the env to train
in.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import crowdnav_env
from seqgail_algo.benchmark.budget import PRESETS, Budget, parse_budget
from seqgail_algo.benchmark.sets import ensure_registered
from seqgail_algo.benchmark.trainers import (
    TRAINERS,
    TrainContext,
    Trainer,
    get_trainer,
    is_crowdnav_id,
)
from seqgail_algo.models import looks_like_name, shipped_model


@dataclass
class ModelInfo:
    """The json saved next to a model."""

    kind: str
    env_id: str
    env_kwargs: dict[str, Any]
    demos: str | None
    seed: int
    budget: dict[str, Any]
    train_wall_s: float
    env_steps: int
    mc_steps: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def info_path(model_path: Path) -> Path:
    return Path(model_path).with_suffix(".json")


def resolve_model_path(path: str | Path) -> Path:
    """A model file, the ``model.zip`` / ``model.pt`` inside a folder, or a shipped model's
    file from its name (``crowdnav/room/seqgail``: :mod:`seqgail_algo.models`) when no file
    or folder has that name."""
    if looks_like_name(path) and not Path(path).exists():
        return shipped_model(str(path)).path
    p = Path(path)
    if p.is_dir():
        found = [p / n for n in ("model.zip", "model.pt") if (p / n).is_file()]
        if not found:
            raise ValueError(f"{p} holds no model.zip or model.pt")
        return found[0]
    if not p.is_file():
        raise ValueError(f"no model file {p}")
    return p


def evaluation_set(model: str | Path, set_name: str | None) -> str:
    """The test set to evaluate ``model`` on: ``set_name`` when given, else a shipped model's
    own set (``ValueError`` for a model file without one)."""
    if set_name is not None:
        return set_name
    if looks_like_name(model) and not Path(model).exists():
        return shipped_model(str(model)).set
    raise ValueError(
        f"give the test set (--set) to evaluate {model} on (a shipped model's name, "
        "crowdnav models list, defaults to its own set)"
    )


@dataclass(frozen=True)
class TrainSetup:
    """What ``crowdnav train`` trains (:func:`train_setup`): the trainer, its budget and the
    env id and options to train in."""

    trainer: Trainer
    budget: Budget
    world_id: str
    env_kwargs: dict[str, Any]


def train_setup(
    kind: str,
    demos: str | None = None,
    env_id: str | None = None,
    timesteps: int | None = None,
    preset: str = "quick",
    budget_items: tuple[str, ...] = (),
    slim: bool = False,
) -> TrainSetup:
    """The checked arguments of one training run (``ValueError`` for a bad one; imports no
    learner, so the command line checks them before torch loads).

    :param timesteps: the kind's main budget (see ``Trainer.steps_help``); None: the preset's.
    :param budget_items: ``KEY=VALUE`` budget overrides.
    :param slim: a slim save (``ValueError`` for a kind without one).
    """
    trainer = get_trainer(kind)
    if slim and not trainer.slims:
        slims = [k for k, t in TRAINERS.items() if t.slims]
        raise ValueError(f"--slim is for SeqGAIL's models ({', '.join(slims)}), not {kind}")
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; valid: {sorted(PRESETS)}")
    budget = parse_budget(list(budget_items), PRESETS[preset]["budget"])
    if timesteps is not None:
        if trainer.timesteps_key is None:
            if timesteps != 0:
                raise ValueError(f"{kind}: --timesteps {trainer.steps_help}, got {timesteps}")
        else:
            budget = budget.replace(**{trainer.timesteps_key: timesteps})
    if trainer.needs_demos and demos is None:
        raise ValueError(f"{kind} learns from demonstrations: give --demos ID")
    world_id, kwargs = learner_world(demos, env_id, budget)
    return TrainSetup(trainer, budget, world_id, kwargs)


def learner_world(
    demos: str | None, env_id: str | None, budget: Budget
) -> tuple[str, dict[str, Any]]:
    """:func:`training_world` with what the budget's learners observe
    (:meth:`Budget.env_options`, CrowdNav's; none for another env)."""
    world_id, kwargs = training_world(demos, env_id)
    return world_id, {**kwargs, **learner_options(world_id, budget)}


def learner_options(env_id: str, budget: Budget) -> dict[str, Any]:
    """The env options of what the learned methods observe in ``env_id`` (the budget's
    candidate slots in CrowdNav; none in another env)."""
    return budget.env_options() if is_crowdnav_id(env_id) else {}


def training_world(demos: str | None, env_id: str | None) -> tuple[str, dict[str, Any]]:
    """The env id and options to train in: the dataset's when ``demos`` is given (checked
    against ``env_id`` if that is given too), else ``env_id``'s registered ones."""
    if demos is not None:
        from crowdnav_env.datasets import dataset_info, load_demonstrations

        info = dataset_info(load_demonstrations(demos, verify="none"))
        did, kwargs = info["env_id"], dict(info["env_kwargs"])
        if env_id is not None and env_id != did:
            world = {**crowdnav_env.ENV_IDS.get(env_id, {})}
            if any(kwargs.get(k) != v for k, v in world.items()):
                raise ValueError(f"{demos} was recorded in {did} {kwargs}, not in {env_id} {world}")
        return did, kwargs
    if env_id is None:
        raise ValueError("give the demonstrations (--demos) or an env id (--env)")
    if env_id not in crowdnav_env.ENV_IDS:
        ensure_registered(env_id)
        try:
            gym.spec(env_id)
        except gym.error.Error:
            raise ValueError(
                f"unknown env id {env_id!r}; valid: {sorted(crowdnav_env.ENV_IDS)} or another "
                "registered Gymnasium id (highway-env's with the highway extra)"
            ) from None
    return env_id, {}


def train_model(
    trainer: Trainer, ctx: TrainContext, path: Path, slim: bool = False
) -> tuple[Any, ModelInfo]:
    """Train with ``trainer`` and save the model to ``path`` (+ its json, both atomically;
    ``slim``: the weights ``predict`` needs only, see :attr:`Trainer.slims`)."""
    if trainer.needs_demos and ctx.demos is None:
        raise ValueError(f"{trainer.kind} learns from demonstrations: give their id (--demos)")
    t0 = time.perf_counter()
    model = trainer.fit(ctx)
    wall = time.perf_counter() - t0
    info = ModelInfo(
        kind=trainer.kind,
        env_id=ctx.env_id,
        env_kwargs=ctx.env_kwargs,
        demos=ctx.demos,
        seed=ctx.seed,
        budget=ctx.budget.subset(trainer.budget_keys),
        train_wall_s=wall,
        env_steps=int(getattr(model, "num_timesteps", 0) or 0),
        mc_steps=int(getattr(model, "mc_timesteps", 0) or 0),
        extra={"init": str(ctx.init) if ctx.init else None},
    )
    save_model(model, info, path, slim)
    if ctx.log_dir is not None:  # close progress.csv now, not whenever the model is collected
        _close_logger(model)
    return model, info


def _close_logger(model: Any) -> None:
    """Close an SB3 model's logger (its csv file); models without one (the FCN) have none."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    if isinstance(model, BaseAlgorithm) and getattr(model, "_logger", None) is not None:
        model.logger.close()


def save_model(model: Any, info: ModelInfo, path: Path, slim: bool = False) -> None:
    """``model`` to ``path`` and ``info`` beside it, both atomically (``slim``: a slim save)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    if slim:
        model.save(tmp, slim=True)
    else:
        model.save(tmp)
    os.replace(tmp, path)
    tmp_info = path.with_name(f".tmp-{path.stem}.json")
    tmp_info.write_text(json.dumps(info.__dict__, indent=2))
    os.replace(tmp_info, info_path(path))


def read_info(model_path: Path) -> ModelInfo:
    """The json next to a saved model (``ValueError`` when there is none)."""
    p = info_path(model_path)
    if not Path(model_path).is_file():
        raise ValueError(f"no model file {model_path}")
    if not p.is_file():
        raise ValueError(
            f"{model_path} has no {p.name} beside it: save models with `crowdnav train` "
            "or `crowdnav benchmark`"
        )
    try:
        data = json.loads(p.read_text())
        info = ModelInfo(**data)
    except (TypeError, RecursionError, json.JSONDecodeError) as e:
        raise ValueError(f"{p} is not a model description: {type(e).__name__}: {e}") from None
    wrong = [
        f"{name} must be {kind.__name__}, got {type(getattr(info, name)).__name__}"
        for name, kind in (("kind", str), ("env_id", str), ("env_kwargs", dict))
        if not isinstance(getattr(info, name), kind)
    ]
    if wrong:
        raise ValueError(f"{p} is not a model description: {'; '.join(wrong)}")
    get_trainer(info.kind)  # a known kind
    return info


def load_model(
    model_path: Path, env: gym.Env | None = None, trusted: bool = False
) -> tuple[Any, ModelInfo]:
    """A saved model and its :class:`ModelInfo` (``env``: the env to act in; ``trusted``: see
    :attr:`Trainer.load`)."""
    info = read_info(model_path)
    return get_trainer(info.kind).load(Path(model_path), env, trusted=trusted), info
