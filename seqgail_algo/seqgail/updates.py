"""SeqGAIL's network updates, as functions of what they change and what they read: the
generator's maximum-likelihood pre-training and policy-gradient step, the rollout network's
delayed copy, and the discriminator's epochs. :class:`~seqgail_algo.seqgail.SeqGAIL` calls
them with its networks, its settings and its random streams (in the same order, so a seed
gives the same model)."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
from torch.nn import functional as F
from tqdm.auto import tqdm

from seqgail_algo.common.demonstrations import Demonstration, SequenceBatch, pad_episodes
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.rollouts import GeneratedPaths

Record = Callable[[str, Any], None]


def set_lr(optimizer: th.optim.Optimizer, lr: float) -> None:
    for group in optimizer.param_groups:
        group["lr"] = lr


def sequence_nll(policy: SeqGAILPolicy, batch: SequenceBatch) -> tuple[th.Tensor, th.Tensor]:
    """Mean masked NLL and accuracy of the demonstrated actions of ``batch``."""
    logits = policy.sequence_logits(batch.observations, batch.masks)
    logp = F.log_softmax(logits, -1).gather(-1, batch.actions[..., None])[..., 0]
    valid = batch.valid.float()
    nll = -(logp * valid).sum() / valid.sum()
    acc = ((logits.argmax(-1) == batch.actions).float() * valid).sum() / valid.sum()
    return nll, acc


def mle_pretraining(
    policy: SeqGAILPolicy,
    train: Sequence[Demonstration],
    val: Sequence[Demonstration],
    *,
    n_actions: int,
    lr: float,
    epochs: int,
    batch_size: int,
    patience: int,
    max_grad_norm: float,
    rng: np.random.Generator,
    device: th.device,
    record: Record,
    dump: Callable[[int], object] | None = None,
    progress_bar: bool = False,
) -> dict[str, float]:
    """Maximum-likelihood epochs of ``policy`` on ``train`` with early stopping on the
    validation NLL (the best epoch's weights kept). Returns the final ``train_nll``,
    ``val_nll``, ``val_accuracy`` and ``epochs``; records each epoch's under ``pretrain/``,
    then calls ``dump(epoch)`` (1, 2, ...: one logged row per epoch) when given; the
    progress bar shows the epoch's NLLs."""
    obs_mask = policy.mask_slice
    val_batch = pad_episodes(val, n_actions, obs_mask, device) if val else None
    set_lr(policy.optimizer, lr)
    best, best_state, since = math.inf, None, 0
    stats: dict[str, float] = {}
    bar = tqdm(range(epochs), desc="SeqGAIL MLE", disable=not progress_bar)
    for epoch in bar:
        policy.set_training_mode(True)
        order = rng.permutation(len(train))
        losses = []
        for i in range(0, len(order), batch_size):
            batch = pad_episodes([train[j] for j in order[i : i + batch_size]], n_actions, obs_mask)
            nll, _ = sequence_nll(policy, batch)
            policy.optimizer.zero_grad()
            nll.backward()
            th.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
            policy.optimizer.step()
            losses.append(nll.item())
        stats = {"train_nll": float(np.mean(losses)), "epochs": epoch + 1}
        if val_batch is not None:
            policy.set_training_mode(False)
            with th.no_grad():
                v_nll, v_acc = sequence_nll(policy, val_batch)
            stats.update(val_nll=float(v_nll), val_accuracy=float(v_acc))
            if float(v_nll) < best - 1e-4:
                best, since = float(v_nll), 0
                best_state = copy.deepcopy(policy.state_dict())
            else:
                since += 1
                if since >= patience:
                    break
        bar.set_postfix({k: f"{stats[k]:.3f}" for k in ("train_nll", "val_nll") if k in stats})
        for k, v in stats.items():
            record(f"pretrain/{k}", v)
        if dump is not None:
            dump(epoch + 1)
    if best_state is not None:
        policy.load_state_dict(best_state)
        stats["val_nll"] = best
    return stats


def policy_gradient(
    policy: SeqGAILPolicy,
    paths: GeneratedPaths,
    advantage: th.Tensor,
    *,
    lr: float,
    epochs: int,
    clip: float,
    ent_coef: float,
    mle_coef: float,
    max_grad_norm: float,
    mle_batch: Callable[[], SequenceBatch],
) -> tuple[float, float]:
    """``epochs`` passes over the batch on the clipped surrogate ``min(rho A, clip(rho,
    1 - clip, 1 + clip) A)`` (rho = pi / pi_generating; the first pass is REINFORCE's
    gradient), plus ``mle_coef`` times the NLL of a fresh ``mle_batch()`` per pass and minus
    ``ent_coef`` times the entropy. Returns the last loss and the approximate KL from the
    generating policy."""
    valid = paths.valid.float()
    set_lr(policy.optimizer, lr)
    policy.set_training_mode(True)
    old_logp: th.Tensor | None = None
    loss = th.zeros(())
    for _ in range(epochs):
        logits = policy.sequence_logits(paths.observations, paths.masks)
        logp_all = F.log_softmax(logits, -1)
        logp = logp_all.gather(-1, paths.actions[..., None])[..., 0]
        if old_logp is None:
            old_logp = logp.detach()
        ratio = th.exp(logp - old_logp)
        surrogate = th.min(ratio * advantage, ratio.clamp(1 - clip, 1 + clip) * advantage)
        loss = -(surrogate * valid).sum() / valid.sum()
        if mle_coef:
            loss = loss + mle_coef * sequence_nll(policy, mle_batch())[0]
        if ent_coef:
            entropy = -(logp_all.exp() * logp_all).sum(-1)
            loss = loss - ent_coef * (entropy * valid).sum() / valid.sum()
        policy.optimizer.zero_grad()
        loss.backward()
        th.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
        policy.optimizer.step()
    assert old_logp is not None
    with th.no_grad():
        logits = policy.sequence_logits(paths.observations, paths.masks)
        logp = F.log_softmax(logits, -1).gather(-1, paths.actions[..., None])[..., 0]
        approx_kl = float(((old_logp - logp) * valid).sum() / valid.sum())
    return float(loss.item()), approx_kl


def follow(rollout_policy: SeqGAILPolicy, policy: SeqGAILPolicy, rate: float) -> None:
    """The rollout network's delayed copy: ``theta_roll <- rate * theta_roll + (1 - rate) *
    theta_G``."""
    with th.no_grad():
        for roll, new in zip(rollout_policy.parameters(), policy.parameters(), strict=True):
            roll.mul_(rate).add_(new, alpha=1 - rate)


def discriminator_epochs(
    discriminator: SequenceDiscriminator,
    optimizer: th.optim.Optimizer,
    pos: SequenceBatch,
    neg: GeneratedPaths,
    *,
    epochs: int,
    batch_size: int,
    clip_value: float | None,
    rng: np.random.Generator,
) -> dict[str, float]:
    """``epochs`` of binary cross-entropy: the demonstrations ``pos`` (label 1) against one
    generated path each in ``neg`` (label 0), D's weights clamped after every update. Returns
    the mean ``loss``, ``accuracy_expert`` and ``accuracy_generated``."""
    losses, acc_e, acc_g = [], [], []
    n = len(pos.lengths)
    for _ in range(epochs):
        order = rng.permutation(n)
        for i in range(0, len(order), batch_size):
            j = th.as_tensor(order[i : i + batch_size])
            le, lg = pos.lengths[j], neg.lengths[j]
            top_e, top_g = int(le.max()), int(lg.max())
            logit_e = discriminator(pos.observations[j, :top_e], pos.actions[j, :top_e], le)
            logit_g = discriminator(neg.observations[j, :top_g], neg.actions[j, :top_g], lg)
            loss = F.binary_cross_entropy_with_logits(
                logit_e, th.ones_like(logit_e)
            ) + F.binary_cross_entropy_with_logits(logit_g, th.zeros_like(logit_g))
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            discriminator.clamp_(clip_value)
            losses.append(loss.item())
            acc_e.append(float((logit_e > 0).float().mean()))
            acc_g.append(float((logit_g < 0).float().mean()))
    return {
        "loss": float(np.mean(losses)),
        "accuracy_expert": float(np.mean(acc_e)),
        "accuracy_generated": float(np.mean(acc_g)),
    }
