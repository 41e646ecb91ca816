"""The two phases of an adversarial round, as functions of the networks they change, the
:class:`~seqgail_algo.seqgail.data.TrainingData`, the settings and the random streams: one
generator step (generate, score every step, policy-gradient update; :func:`generator_step`)
and one discriminator phase (:func:`discriminator_phase`), each with the values it logs
(:func:`g_step_stats`). :meth:`~seqgail_algo.seqgail.SeqGAIL.train_round` calls them with
its networks and random streams (in the same order, so a seed gives the same model).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import torch as th

from crowdnav_env.metrics import directed_distance
from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.demonstrations import Demonstration, pad_episodes
from seqgail_algo.seqgail import updates
from seqgail_algo.seqgail.config import SeqGAILConfig
from seqgail_algo.seqgail.data import TrainingData
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.rollouts import GeneratedPaths, StepRewards


class GeneratorStep(NamedTuple):
    """One g-step's outcome (:func:`generator_step`)."""

    paths: GeneratedPaths  # the generated batch (its steps count as env steps)
    mc_steps: int  # Monte-Carlo completion steps simulated to score them
    stats: dict[str, float]  # the values to log (train/, rollout/, time/)


def generator_step(
    policy: SeqGAILPolicy,
    rollout_policy: SeqGAILPolicy,
    discriminator: SequenceDiscriminator,
    data: TrainingData,
    config: SeqGAILConfig,
    *,
    shields: tuple[SafetyShield | None, SafetyShield | None],
    rng: np.random.Generator,
    sampler: th.Generator,
    n_actions: int,
    device: th.device,
) -> GeneratorStep:
    """One g-step: ``batch_size`` paths of ``policy`` in random training scenarios (behind
    ``shields[0]``), every step scored by ``n_rollouts`` completions of ``rollout_policy``
    (behind ``shields[1]``; the whole path's reward without ``monte_carlo``), a
    policy-gradient update of ``policy``, then ``rollout_policy``'s delayed copy.

    :param shields: the safety layers of generation and of the completions (None: off).
    :param rng: draws the scenarios and the MLE term's minibatches.
    :param sampler: samples the actions of generation and completions.
    :param n_actions: the action space's size.
    :param device: where the MLE term's minibatches go.
    """
    opt, rollouts = config.optimisation, config.rollouts
    train, engine = data.train, data.engine
    t0 = time.perf_counter()
    idx = rng.integers(0, len(train), opt.batch_size)
    policy.set_training_mode(False)
    gen_shield, roll_shield = shields
    paths = engine.generate(policy, discriminator, idx, generator=sampler, shield=gen_shield)
    t1 = time.perf_counter()
    if rollouts.monte_carlo:
        scored = engine.step_rewards(
            paths,
            rollout_policy,
            discriminator,
            rollouts.n_rollouts,
            generator=sampler,
            shield=roll_shield,
            state_values=bool(rollouts.state_baseline),
        )
    else:
        scored = engine.sequence_rewards(paths)
    t2 = time.perf_counter()
    advantage = advantages(scored, paths, normalize=bool(opt.normalize_rewards))
    loss, approx_kl = updates.policy_gradient(
        policy,
        paths,
        advantage,
        lr=opt.pg_learning_rate,
        epochs=int(opt.pg_epochs),
        clip=float(opt.pg_clip),
        ent_coef=opt.ent_coef,
        mle_coef=opt.mle_coef,
        max_grad_norm=opt.max_grad_norm,
        mle_batch=lambda: pad_episodes(
            [train[i] for i in rng.integers(0, len(train), opt.batch_size)],
            n_actions,
            policy.mask_slice,
            device,
        ),
    )
    updates.follow(rollout_policy, policy, rollouts.rollout_update_rate)
    stats = g_step_stats(
        policy, paths, scored, advantage, train, loss=loss, approx_kl=approx_kl, times=(t0, t1, t2)
    )
    return GeneratorStep(paths, scored.mc_steps, stats)


def advantages(scored: StepRewards, paths: GeneratedPaths, normalize: bool) -> th.Tensor:
    """The policy gradient's per-step weights: R_t, minus V_t when the rewards carry state
    values; standardised over the valid steps when ``normalize``."""
    advantage = scored.rewards
    if scored.values is not None:
        advantage = scored.rewards - scored.values
    if normalize:
        r = advantage[paths.valid]
        advantage = (advantage - r.mean()) / (r.std() + 1e-8)
    return advantage


def g_step_stats(
    policy: SeqGAILPolicy,
    paths: GeneratedPaths,
    scored: StepRewards,
    advantage: th.Tensor,
    train: list[Demonstration],
    *,
    loss: float,
    approx_kl: float,
    times: tuple[float, float, float],
) -> dict[str, float]:
    """The values a g-step logs: its update (``train/``), its paths (``rollout/``) and its
    phases' durations (``time/``; ``times`` are the ``perf_counter`` readings at its start,
    after generation and after scoring; the update's duration ends now)."""
    t0, t1, t2 = times
    valid = paths.valid.float()
    lengths = paths.lengths.float()
    path_len = [float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in paths.positions]
    adv = advantage[paths.valid]
    demo_dist = [
        directed_distance(p, demo)
        for p, i in zip(paths.positions, paths.demo_index, strict=True)
        if len(p) and (demo := train[int(i)].positions) is not None
    ]
    return {
        "train/pg_loss": loss,
        "train/approx_kl": approx_kl,
        "train/mean_reward": float((scored.rewards * valid).sum() / valid.sum()),
        "train/advantage_std": float(adv.std()) if len(adv) > 1 else 0.0,
        "train/mean_q": scored.mean_q,
        "train/penalty_rate": scored.invalid_rate,
        "train/all_failed_rate": scored.all_failed_rate,
        "rollout/shield_restricted": shield_restricted(policy, paths),
        "rollout/success_rate": float(paths.success.mean()),
        "rollout/collision_rate": float(paths.collision.mean()),
        "rollout/completion_success_rate": scored.success_rate,
        "rollout/mean_d": float(paths.d_prob.mean()),
        "rollout/ep_len_mean": float(lengths.mean()),
        "rollout/path_length_m": float(np.mean(path_len)) if path_len else float("nan"),
        # D(P, P_demo), m: the path term's distance (logged with or without the term)
        "rollout/demo_path_distance_m": (float(np.mean(demo_dist)) if demo_dist else float("nan")),
        "time/generate_s": t1 - t0,
        "time/mc_s": t2 - t1,
        "time/g_update_s": time.perf_counter() - t2,
    }


def shield_restricted(policy: SeqGAILPolicy, paths: GeneratedPaths) -> float:
    """Share of generated steps at which the safety layer ruled out the policy's own argmax
    (0 without shielded generation)."""
    if paths.masks is None:
        return 0.0
    with th.no_grad():
        best = policy.sequence_logits(paths.observations).argmax(-1)
    kept = paths.masks.gather(-1, best[..., None])[..., 0]
    return float((~kept & paths.valid).sum() / paths.valid.sum())


def discriminator_phase(
    policy: SeqGAILPolicy,
    discriminator: SequenceDiscriminator,
    optimizer: th.optim.Optimizer,
    data: TrainingData,
    config: SeqGAILConfig,
    *,
    epochs: int,
    tag: str,
    shield: SafetyShield | None,
    rng: np.random.Generator,
    sampler: th.Generator,
    n_actions: int,
) -> dict[str, float]:
    """Train ``discriminator`` for ``epochs`` on the training demonstrations (label 1)
    against one fresh path of ``policy`` per demonstration (label 0, generated behind
    ``shield``); clamp its weights to ``clip_value`` after every update. Returns the values
    to log under ``tag`` (empty for 0 epochs).

    :param rng: draws the minibatches.
    :param sampler: samples the generated paths' actions.
    :param n_actions: the action space's size.
    """
    if epochs == 0:
        return {}
    opt = config.optimisation
    train, engine = data.train, data.engine
    t0 = time.perf_counter()
    policy.set_training_mode(False)
    neg = engine.generate(
        policy,
        discriminator,
        np.arange(len(train)),
        generator=sampler,
        shield=shield,
        trace=False,  # no completions from D's paths
    )
    d = updates.discriminator_epochs(
        discriminator,
        optimizer,
        pad_episodes(train, n_actions, policy.mask_slice),
        neg,
        epochs=epochs,
        batch_size=opt.batch_size,
        clip_value=opt.clip_value,
        rng=rng,
    )
    stats = {f"{tag}/{k}": v for k, v in d.items()}
    stats[f"time/{tag}_s"] = time.perf_counter() - t0
    return stats
