"""A learned score for the planner: SeqGAIL's sequence discriminator trained to convergence.

:func:`train_critic` copies a recurrent generator's discriminator D (SeqGAIL's, or the one a
BC-LSTM model carries, pre-trained for a few epochs at most) and trains it by binary
cross-entropy on the model's demonstrations (label 1) against paths the model itself samples
on the same scenarios of the crowd tape (label 0, behind the safety layer, as the planner
samples), with a held-out split and early stopping on the held-out loss. By default it learns
to score every *prefix* of a sequence (a logit per step), since the planner scores what was
executed so far followed by a candidate that has rarely arrived yet. The result, a
:class:`SequenceCritic`, carries D's recurrent state along an episode and scores the
planner's candidates (:meth:`SequenceCritic.candidate_logits`).

>>> critic = train_critic(model, env)  # doctest: +SKIP
>>> critic.stats["val_accuracy"], critic.stats["start_val_accuracy"]  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from torch.nn import functional as F

from crowdnav_env.detection import crowdnav_of
from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.demonstrations import Demonstration, SequenceBatch, pad_episodes
from seqgail_algo.common.observations import pack
from seqgail_algo.planner.sampling import Candidates, tile_state
from seqgail_algo.seqgail.data import split_demonstrations
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.rollouts import GeneratedPaths, TapeRollouts

#: A recurrent state as numpy arrays, ``(h, c)`` each ``(layers, batch, size)``.
NumpyState = tuple[np.ndarray, np.ndarray]


@dataclass
class SequenceCritic:
    """A trained :class:`~seqgail_algo.seqgail.discriminator.SequenceDiscriminator` as a
    score of (observation, move) sequences: logit > 0 reads "a demonstration".

    :param discriminator: the trained D (kept in eval mode, on the CPU).
    :param stats: what its training measured (see :func:`train_critic`).
    """

    discriminator: SequenceDiscriminator
    stats: dict[str, float] = field(default_factory=dict)

    def initial_state(self, n: int = 1) -> NumpyState:
        """D's state before any step, ``n`` rows (numpy, SB3's ``(layers, n, size)``)."""
        h, c = self.discriminator.core.initial_state(n)
        return h.numpy(), c.numpy()

    def step(self, observations: Any, actions: np.ndarray, state: Any) -> NumpyState:
        """D's state after one more (observation, move) pair per row (observations as the
        env gives them, a batch; dicts are packed)."""
        obs = th.as_tensor(np.asarray(pack(observations), dtype=np.float32))
        act = th.as_tensor(np.asarray(actions, dtype=np.int64))
        s = tuple(th.as_tensor(np.asarray(x)) for x in state)
        with th.no_grad():
            h, c = self.discriminator.step(obs, act, (s[0], s[1]))
        return h.numpy(), c.numpy()

    def logits(self, state: Any) -> np.ndarray:
        """(B,) the logits of the sequences whose final state is ``state``."""
        with th.no_grad():
            h = th.as_tensor(np.asarray(state[0]))
            return self.discriminator.logit((h, th.as_tensor(np.asarray(state[1])))).numpy()

    def candidate_logits(self, candidates: Candidates, state: Any) -> np.ndarray:
        """(K,) the logit of what was executed (D's one-row ``state``) followed by each
        candidate's moves up to its ``n_steps``, one batched D step per candidate step.

        :raises ValueError: the candidates were sampled without their observations.
        """
        if candidates.observations is None:
            raise ValueError(
                "the critic needs the candidates' observations: sample them with "
                "record_observations=True"
            )
        k = len(candidates.n_steps)
        s = tile_state(state, k)
        out = self.logits(s)
        for h in range(int(candidates.n_steps.max(initial=0))):
            live = candidates.n_steps > h
            s = self.step(candidates.observations[:, h], np.maximum(candidates.actions[:, h], 0), s)
            out = np.where(live, self.logits(s), out)
        return out


def _step_logits(d: SequenceDiscriminator, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """(B, L) D's logit after every step of padded sequences."""
    return d.head(d.core.sequence(d.inputs(obs, actions)))[..., 0]


def critic_loss(
    d: SequenceDiscriminator,
    pos: SequenceBatch,
    neg: GeneratedPaths,
    pairs: np.ndarray,
    prefixes: bool,
) -> tuple[th.Tensor, float, float]:
    """Binary cross-entropy of negatives ``pairs`` (their indices in ``neg``; each against
    its own demonstration in ``pos``, ``neg.demo_index``): over every prefix (``prefixes``,
    each sequence's steps averaged) or the whole sequences. Returns the loss, the accuracy
    over both classes' whole sequences, and that over every prefix."""
    j = th.as_tensor(pairs)
    i = th.as_tensor(neg.demo_index[pairs])
    terms, whole, every = [], [], []
    for batch, rows, label in ((pos, i, 1.0), (neg, j, 0.0)):
        lengths = batch.lengths[rows]
        top = int(lengths.max())
        logits = _step_logits(d, batch.observations[rows, :top], batch.actions[rows, :top])
        valid = (th.arange(top)[None] < lengths[:, None]).float()
        target = th.full_like(logits, label)
        bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
        if prefixes:
            terms.append(((bce * valid).sum(1) / valid.sum(1)).mean())
        else:
            terms.append(bce[th.arange(len(rows)), lengths - 1].mean())
        right = ((logits > 0).float() == target).float()
        whole.append(float(right[th.arange(len(rows)), lengths - 1].mean()))
        every.append(float((right * valid).sum() / valid.sum()))
    return terms[0] + terms[1], float(np.mean(whole)), float(np.mean(every))


def _sides(
    model: Any,
    demos: list[Demonstration],
    engine: TapeRollouts,
    n_negatives: int,
    shield: SafetyShield | None,
    generator: th.Generator,
) -> tuple[SequenceBatch, GeneratedPaths]:
    """The demonstrations padded, and ``n_negatives`` paths of the model per demonstration."""
    n = int(model.action_space.n)
    pos = pad_episodes(demos, n, model.policy.mask_slice)
    model.policy.set_training_mode(False)
    index = np.repeat(np.arange(len(demos)), n_negatives)
    neg = engine.generate(
        model.policy, model.discriminator, index, generator=generator, shield=shield, trace=False
    )
    return pos, neg


def train_critic(
    model: Any,
    env: gym.Env,
    demonstrations: Any = None,
    *,
    max_demos: int | None = None,
    val_fraction: float = 0.2,
    n_negatives: int = 2,
    epochs: int = 100,
    patience: int = 8,
    learning_rate: float = 1e-3,
    batch_size: int = 32,
    prefixes: bool = True,
    shield: SafetyShield | None = None,
    seed: int = 0,
) -> SequenceCritic:
    """Train a copy of ``model``'s discriminator into a :class:`SequenceCritic`; see the
    module doc. The model is not changed.

    :param model: a SeqGAIL model (BC-LSTM or adversarially trained): its ``policy``
        generates the negatives, its ``discriminator`` is the starting point.
    :param env: a CrowdNav env of the model's world with ``robot_visible=False`` (the
        negatives are generated on its crowd tape).
    :param demonstrations: the expert's (a Minari id, dataset or episodes; None: the
        model's own ``demonstrations``).
    :param max_demos: use the first ``max_demos`` only (None: all).
    :param val_fraction: share held out (split with seed 0, as SeqGAIL splits) for early
        stopping and the reported accuracies.
    :param n_negatives: generated paths per demonstration (sampled, not argmax).
    :param epochs: the most passes over the training pairs.
    :param patience: stop after this many epochs without a lower held-out loss (the best
        epoch's weights kept).
    :param learning_rate: Adam's step size.
    :param batch_size: (demonstration, generated path) pairs per update.
    :param prefixes: train on every prefix of every sequence (what the planner scores);
        False: on whole sequences only (the thesis's D).
    :param shield: the layer the negatives are sampled behind (None: the action mask only).
    :param seed: seeds the negatives' sampling and the minibatches.
    :returns: the critic; its ``stats`` hold the held-out ``val_loss``, ``val_accuracy``
        (whole sequences, both classes), ``val_prefix_accuracy``, the same of the copy
        before training (``start_*``), the ``epochs`` run and the sequences used.
    :raises ValueError: bad settings, an env that is not CrowdNav with an invisible robot,
        no held-out demonstrations.
    """
    _check(val_fraction, n_negatives, epochs, patience, learning_rate, batch_size)
    demos = model.demonstrations if demonstrations is None else demonstrations
    train, val = _held_out_split(model, env, demos, max_demos, val_fraction)
    world = _tape_world(env)
    gen = th.Generator().manual_seed(int(seed))
    sides = [
        _sides(
            model, part, TapeRollouts(*world, part, model.reward_config), n_negatives, shield, gen
        )
        for part in (train, val)
    ]
    d = copy.deepcopy(model.discriminator).cpu()
    stats = _fit(
        d,
        sides[0],
        sides[1],
        epochs,
        patience,
        learning_rate,
        batch_size,
        prefixes,
        np.random.default_rng(seed),
    )
    stats.update(n_train=len(train), n_val=len(val), n_negatives=n_negatives)
    d.eval()
    return SequenceCritic(d, stats)


def _tape_world(env: gym.Env) -> tuple[Any, int]:
    """(config, horizon) of a CrowdNav ``env`` with an invisible robot, else ``ValueError``."""
    base = crowdnav_of(env)
    if base is None or base.config.robot_visible:
        raise ValueError(
            "train_critic generates on the crowd tape: give a CrowdNav env with robot_visible=False"
        )
    return base.config, int(base.horizon)


def _held_out_split(
    model: Any, env: gym.Env, demos: Any, max_demos: int | None, val_fraction: float
) -> tuple[list[Demonstration], list[Demonstration]]:
    """The (train, held-out) demonstrations as the model observes them (SeqGAIL's split)."""
    train, val = split_demonstrations(
        demos,
        observation_space=model.observation_space,
        action_space=model.action_space,
        env=env,
        world=_tape_world(env),
        max_demos=max_demos,
        val_fraction=val_fraction,
    )
    if not val:
        raise ValueError(
            f"no held-out demonstrations: val_fraction={val_fraction} of {len(train)} leaves none"
        )
    return train, val


def _fit(
    d: SequenceDiscriminator,
    train: tuple[SequenceBatch, GeneratedPaths],
    val: tuple[SequenceBatch, GeneratedPaths],
    epochs: int,
    patience: int,
    learning_rate: float,
    batch_size: int,
    prefixes: bool,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Adam epochs of :func:`critic_loss` with early stopping on the held-out loss."""
    optimizer = th.optim.Adam(d.parameters(), lr=learning_rate)
    all_val = np.arange(len(val[1].lengths))

    def held_out() -> tuple[float, float, float]:
        d.eval()
        with th.no_grad():
            loss, whole, every = critic_loss(d, *val, all_val, prefixes)
        return float(loss), whole, every

    start = held_out()
    best, best_state, since, done = start, copy.deepcopy(d.state_dict()), 0, 0
    for epoch in range(1, epochs + 1):
        done = epoch
        d.train()
        order = rng.permutation(len(train[1].lengths))
        for k in range(0, len(order), batch_size):
            loss = critic_loss(d, *train, order[k : k + batch_size], prefixes)[0]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        now = held_out()
        if now[0] < best[0] - 1e-4:
            best, best_state, since = now, copy.deepcopy(d.state_dict()), 0
        else:
            since += 1
            if since >= patience:
                break
    d.load_state_dict(best_state)
    names = ("val_loss", "val_accuracy", "val_prefix_accuracy")
    out = {f"start_{k}": v for k, v in zip(names, start, strict=True)}
    return {**out, **dict(zip(names, best, strict=True)), "epochs": float(done)}


def _check(
    val_fraction: float,
    n_negatives: int,
    epochs: int,
    patience: int,
    learning_rate: float,
    batch_size: int,
) -> None:
    """Raise one ``ValueError`` naming every bad setting of :func:`train_critic`."""
    bad = [
        f"{name} must be {rule}, got {value!r}"
        for name, value, ok, rule in (
            ("val_fraction", val_fraction, 0 < val_fraction < 1, "in (0, 1)"),
            ("n_negatives", n_negatives, _int(n_negatives, 1), "an int >= 1"),
            ("epochs", epochs, _int(epochs, 1), "an int >= 1"),
            ("patience", patience, _int(patience, 1), "an int >= 1"),
            (
                "learning_rate",
                learning_rate,
                learning_rate > 0 and math.isfinite(learning_rate),
                "> 0",
            ),
            ("batch_size", batch_size, _int(batch_size, 1), "an int >= 1"),
        )
        if not ok
    ]
    if bad:
        raise ValueError("; ".join(bad))


def _int(v: Any, low: int) -> bool:
    return bool(isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= low)
