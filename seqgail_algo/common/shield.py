"""The safety layer (:mod:`crowdnav_env.safety`) around the learners: each model's own ranking
of the moves (its :class:`~seqgail_algo.common.scoring.ActionScorer` protocol, whatever its
class), and :func:`shielded`, which puts the layer around any of them.

>>> from seqgail_algo import BC, shielded  # doctest: +SKIP
>>> model = BC.load("bc.zip", env=env)  # doctest: +SKIP
>>> policy = shielded(model, env, margin=0.1, lookahead=2)  # doctest: +SKIP
>>> action, state = policy.predict(obs)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from crowdnav_env.safety import SafetyShield, ScoredStep, Scores, ShieldedPolicy
from seqgail_algo.common.scoring import scorer_of


def action_scores(model: Any) -> Scores | None:
    """``scores(observation, state, episode_start)`` -> (B, n) scores of a model's moves (its
    ranking: the first part of its :meth:`~seqgail_algo.common.scoring.ActionScorer.scored_step`),
    or None for a model without the protocol (the layer then ranks by closeness)."""
    scorer = scorer_of(model)
    if scorer is None:
        return None
    step = scorer.scored_step
    return lambda obs, state, start: step(obs, state, start)[0]


def shielded(
    policy: Any,
    env: gym.Env,
    margin: float = 0.1,
    lookahead: int = 2,
    model: Any = None,
) -> ShieldedPolicy:
    """``policy`` behind the safety layer, ranking moves by ``model``'s scores.

    :param policy: anything with SB3's ``predict`` (a model, or a wrapper of one).
    :param env: the (wrapped) CrowdNav env it acts in.
    :param margin: predicted surface gap a move must keep to every observed person, m.
    :param lookahead: steps of constant-velocity prediction.
    :param model: the model whose scores rank the moves (default: ``policy`` itself).
    """
    shield = SafetyShield.for_env(env, margin=margin, lookahead=lookahead)
    ranker = policy if model is None else model
    return ShieldedPolicy(
        policy,
        env,
        shield,
        action_scores(ranker),
        # one LSTM pass per step when the policy is the ranking model itself
        scored_step(ranker) if ranker is policy else None,
    )


def scored_step(model: Any) -> ScoredStep | None:
    """``scored_step(observation, state, episode_start)`` -> (the scores of
    :func:`action_scores`, the next state) from one pass, for models whose deterministic
    action is the argmax of those scores (``argmax_acts``: SeqGAIL); None for the others."""
    scorer = scorer_of(model)
    if scorer is None or not scorer.argmax_acts:
        return None
    return scorer.scored_step
