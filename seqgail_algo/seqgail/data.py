"""What SeqGAIL trains on, as functions of what they read: the demonstrations (checked against
the env's CrowdNav world, split into a training and a held-out set), the networks' input
normalisation, the rollout engines of both sets, and the held-out scores that
``val_selection`` ranks rounds by. :meth:`~seqgail_algo.seqgail.SeqGAIL.prepare` and
:meth:`~seqgail_algo.seqgail.SeqGAIL.val_scores` call them (:func:`training_data`) and keep the
result in a :class:`TrainingData`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.datasets import load_demonstrations
from crowdnav_env.detection import crowdnav_of
from crowdnav_env.env import CrowdNavEnv
from crowdnav_env.metrics import distance_metric
from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.demonstrations import Demonstration, load_episodes, split_episodes
from seqgail_algo.common.observations import as_observed
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.rewards import RewardConfig
from seqgail_algo.seqgail.rollouts import CopyRollouts, RolloutEngine, TapeRollouts

#: A CrowdNav env's world: its config and its horizon (steps).
World = tuple[CrowdNavConfig, int]


class TrainingData(NamedTuple):
    """What SeqGAIL trains on, from :meth:`SeqGAIL.prepare`."""

    train: list[Demonstration]  # MLE pre-training set; the engine's scenarios
    val: list[Demonstration]  # held out for early stopping and the choice of a round
    engine: RolloutEngine  # generates paths in the train scenarios and scores their steps
    #: generates paths in the held-out scenarios (None: no held-out demonstrations with
    #: robot paths, so ``val_selection`` has nothing to measure)
    val_engine: RolloutEngine | None = None


def crowdnav_world(env: Any) -> World | None:
    """(config, horizon) when ``env`` (a VecEnv) is CrowdNav, else None."""
    base = crowdnav_of(env)
    return None if base is None else (base.config, int(base.horizon))


def check_world(demonstrations: Any, config: CrowdNavConfig) -> None:
    """Raise ``ValueError`` when a CrowdNav dataset (a ``MinariDataset``; other forms carry no
    world options) was made with other world options."""
    from crowdnav_env.datasets import dataset_info

    if not hasattr(demonstrations, "storage"):
        return
    theirs = dataset_info(demonstrations).get("env_config")
    if not isinstance(theirs, dict):
        raise ValueError(
            "the demonstrations record no CrowdNav world (their metadata.json has no "
            "crowdnav.env_config), so nothing says they were recorded in the env's world; "
            "regenerate them with `crowdnav demos generate`"
        )
    diff = config.world_differences(theirs)
    if diff:
        lines = ", ".join(f"{k}: dataset {a!r} vs env {b!r}" for k, (a, b) in diff.items())
        raise ValueError(
            "the demonstrations were recorded in a different world than the env ("
            + lines
            + "); SeqGAIL resets the env to each demonstration's scenario seed, so they must "
            "agree: make the env with the dataset's env_kwargs"
        )


def split_demonstrations(
    demonstrations: Any,
    *,
    observation_space: spaces.Space,
    action_space: spaces.Space,
    env: Any,
    world: World | None,
    max_demos: int | None,
    val_fraction: float,
) -> tuple[list[Demonstration], list[Demonstration]]:
    """The (train, held-out) episodes of ``demonstrations`` (a Minari id or path, opened
    once, a ``MinariDataset`` or episodes) as ``observation_space`` observes them: the first
    ``max_demos``, split with seed 0.

    :raises ValueError: no demonstrations or no env; a CrowdNav dataset recorded in another
        world than ``world``'s; episodes that do not fit the spaces.
    """
    if demonstrations is None:
        raise ValueError(
            "this model has no demonstrations to learn from: pass demonstrations= to "
            "SeqGAIL(...) or to SeqGAIL.load(path, env=..., demonstrations=...)"
        )
    if env is None:
        raise ValueError("learn() needs an env: SeqGAIL.load(path, env=...)")
    if isinstance(demonstrations, str | os.PathLike):  # open the dataset once
        demonstrations = load_demonstrations(demonstrations)
    if world is not None:
        check_world(demonstrations, world[0])
    episodes = load_episodes(demonstrations, max_episodes=max_demos)
    episodes = as_observed(episodes, observation_space, action_space, env, "SeqGAIL")
    return split_episodes(episodes, val_fraction, seed=0)


def set_input_normalization(
    train: list[Demonstration],
    policies: Iterable[SeqGAILPolicy],
    discriminator: SequenceDiscriminator,
    *,
    mask: slice | None,
    n_actions: int,
) -> None:
    """Fix the input normalisation of ``policies`` and ``discriminator`` to the mean and
    standard deviation of ``train``'s observations (the 0/1 action-mask slots at ``mask``
    left as they are; the discriminator's one-hot actions too)."""
    obs = np.concatenate([e.observations[:-1] for e in train])
    mean, std = obs.mean(0), obs.std(0)
    if mask is not None:  # leave the 0/1 mask slots as they are
        mean[mask], std[mask] = 0.0, 1.0
    for policy in policies:
        policy.core.set_normalization(mean, std)
    discriminator.core.set_normalization(
        np.concatenate([mean, np.zeros(n_actions)]),
        np.concatenate([std, np.ones(n_actions)]),
    )


def single_env(world: World | None, env: Any) -> gym.Env:
    """A single env to copy for exact rollouts: a fresh CrowdNav env of ``world``, else the
    one env of ``env`` (a ``DummyVecEnv``)."""
    if world is not None:
        config, horizon = world
        base = CrowdNavEnv(config=config)
        base.set_horizon(horizon)
        return gym.wrappers.TimeLimit(base, horizon)
    if isinstance(env, DummyVecEnv):
        return env.envs[0]
    raise ValueError(
        "on non-CrowdNav envs SeqGAIL copies the env for its rollouts: pass a gym.Env or a "
        f"DummyVecEnv, not a {type(env).__name__}"
    )


def rollout_engine(
    demos: list[Demonstration],
    reward: RewardConfig,
    *,
    world: World | None,
    env: Any,
    seed: int,
    workers: int,
) -> RolloutEngine:
    """The engine that generates and completes paths in ``demos``' scenarios: the crowd
    tape on CrowdNav with an invisible robot, else copies of :func:`single_env`."""
    if world is not None and not world[0].robot_visible:
        return TapeRollouts(*world, demos, reward)
    return CopyRollouts(single_env(world, env), demos, reward, seed=seed, workers=workers)


def rollout_engines(
    train: list[Demonstration],
    val: list[Demonstration],
    reward: RewardConfig,
    *,
    world: World | None,
    env: Any,
    seed: int,
    workers: int,
) -> tuple[RolloutEngine, RolloutEngine | None]:
    """The :func:`rollout_engine` of ``train`` and that of ``val`` (None off CrowdNav, or
    when a held-out demonstration has no robot path)."""
    kwargs: dict[str, Any] = {"world": world, "env": env, "seed": seed, "workers": workers}
    engine = rollout_engine(train, reward, **kwargs)
    val_engine = None
    if world is not None and val and all(d.positions is not None for d in val):
        val_engine = rollout_engine(val, reward, **kwargs)
    return engine, val_engine


def training_data(
    demonstrations: Any,
    reward: RewardConfig,
    *,
    observation_space: spaces.Space,
    action_space: spaces.Discrete,
    env: Any,
    world: World | None,
    max_demos: int | None,
    val_fraction: float,
    seed: int,
    workers: int,
    normalize: tuple[Iterable[SeqGAILPolicy], SequenceDiscriminator, slice | None] | None,
) -> TrainingData:
    """:func:`split_demonstrations`, then (when ``normalize`` gives the policies, the
    discriminator and the mask slice) :func:`set_input_normalization` to the training set,
    then :func:`rollout_engines` scoring with ``reward`` (what :meth:`SeqGAIL.prepare` does
    once)."""
    train, val = split_demonstrations(
        demonstrations,
        observation_space=observation_space,
        action_space=action_space,
        env=env,
        world=world,
        max_demos=max_demos,
        val_fraction=val_fraction,
    )
    if normalize is not None:
        policies, discriminator, mask = normalize
        n_actions = int(action_space.n)
        set_input_normalization(train, policies, discriminator, mask=mask, n_actions=n_actions)
    engine, val_engine = rollout_engines(
        train, val, reward, world=world, env=env, seed=seed, workers=workers
    )
    return TrainingData(train, val, engine, val_engine)


def held_out_scores(
    policy: SeqGAILPolicy,
    discriminator: SequenceDiscriminator,
    data: TrainingData,
    shield: SafetyShield | None,
) -> dict[str, float]:
    """``policy``'s deterministic paths in ``data.val``'s scenarios (behind ``shield``)
    against the demonstrated paths: mean distance metric (m) and success rate.

    :raises ValueError: no held-out engine (``data.val_engine`` is None).
    """
    if data.val_engine is None:
        raise ValueError(
            "val_scores needs held-out demonstrations with robot paths (a CrowdNav "
            "dataset and val_fraction > 0)"
        )
    policy.set_training_mode(False)
    paths = data.val_engine.generate(
        policy,
        discriminator,
        np.arange(len(data.val)),
        deterministic=True,
        shield=shield,
        trace=False,
    )
    demos = [data.val[int(i)] for i in paths.demo_index]
    dist = [
        distance_metric(p, d.positions)
        for p, d in zip(paths.positions, demos, strict=True)
        if d.positions is not None
    ]
    return {
        "distance_metric": float(np.mean(dist)),
        "success_rate": float(np.mean(paths.success)),
    }
