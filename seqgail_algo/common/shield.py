"""The safety layer (:mod:`crowdnav_env.safety`) around the learners: each model's own ranking
of the moves, and :func:`shielded`, which puts the layer around any of them.

>>> from seqgail_algo import BC, shielded  # doctest: +SKIP
>>> model = BC.load("bc.zip", env=env)  # doctest: +SKIP
>>> policy = shielded(model, env, margin=0.1, lookahead=2)  # doctest: +SKIP
>>> action, state = policy.predict(obs)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.safety import SafetyShield, ScoredStep, Scores, ShieldedPolicy


def action_scores(model: Any) -> Scores | None:
    """``scores(observation, state, episode_start)`` -> (B, n) logits of a model's moves (its
    ranking), or None for a model without one (the layer then ranks by closeness).

    Knows SeqGAIL (its LSTM step from ``state``), the FCN (its path-map scores), BC, PPO,
    MaskablePPO and GAIL (the actor logits of their SB3 actor-critic policy).
    """
    from seqgail_algo.fcn.fcn import FCN
    from seqgail_algo.gail.gail import GAIL
    from seqgail_algo.seqgail.policies import SeqGAILPolicy

    policy = getattr(model, "policy", None)
    if isinstance(policy, SeqGAILPolicy):
        generator: SeqGAILPolicy = policy
        return lambda obs, state, start: generator.action_logits(obs, state, start)
    if isinstance(model, FCN):
        return lambda obs, state, start: model.action_scores(obs)
    if isinstance(model, GAIL):
        policy = model.generator.policy
    if policy is None or not all(
        hasattr(policy, part) for part in ("pi_features_extractor", "mlp_extractor", "action_net")
    ):
        return None
    return _actor_logits(policy)


def _actor_logits(policy: Any) -> Scores:
    """The actor logits of an SB3 actor-critic policy (``ActorCriticPolicy`` or sb3-contrib's
    ``MaskableActorCriticPolicy``)."""
    from seqgail_algo.bc.bc import policy_logits

    def scores(observation: Any, state: Any, episode_start: Any) -> np.ndarray:
        obs_t, _ = policy.obs_to_tensor(observation)
        n = int(policy.action_space.n)
        everything = th.ones((len(obs_t), n), dtype=th.bool, device=policy.device)
        with th.inference_mode():
            return policy_logits(policy, obs_t, everything).cpu().numpy()

    return scores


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
    """``scored_step(observation, state, episode_start)`` -> (the logits of
    :func:`action_scores`, the next state) from one pass, for models whose deterministic
    action is the argmax of those logits (SeqGAIL); None for the others."""
    from seqgail_algo.seqgail.policies import SeqGAILPolicy

    policy = getattr(model, "policy", None)
    if isinstance(policy, SeqGAILPolicy):
        generator: SeqGAILPolicy = policy
        return lambda obs, state, start: generator.scored_step(obs, state, start)
    return None
