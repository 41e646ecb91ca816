"""What a :class:`~seqgail_algo.seqgail.SeqGAIL` is built from, as functions of its settings
and its env: the checks of the settings against the env and the policy's keywords
(:func:`check_settings`, :func:`check_policy_name`), the networks (:func:`build_networks`),
the reward of completed paths (:func:`reward_config`) and the safety layer
(:func:`safety_shield`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces

from crowdnav_env.env import mask_slice_of
from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.observations import is_dict_space, packed_layout
from seqgail_algo.seqgail.config import SeqGAILConfig
from seqgail_algo.seqgail.data import World
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.rewards import RewardConfig

#: The keywords the generator policies take (``policy_kwargs``).
POLICY_KWARGS = frozenset(
    {
        "lstm_hidden_size",
        "n_lstm_layers",
        "head",
        "obs_skip",
        "optimizer_class",
        "optimizer_kwargs",
        "image_features",
    }
)


def check_settings(
    config: SeqGAILConfig,
    *,
    learning_rate: Any,
    policy_kwargs: dict[str, Any],
    env: Any,
    world: World | None,
    observation_space: spaces.Space | None,
) -> None:
    """What the config cannot check alone: the settings against the env (``world``: its
    CrowdNav world, None off CrowdNav; ``env`` and ``observation_space`` None while a saved
    model loads) and the policy's keywords (the config validated itself).

    :raises ValueError: the first check that fails.
    """

    def need(ok: bool, message: str) -> None:
        if not ok:
            raise ValueError(message)

    lr = learning_rate
    need(callable(lr) or (_finite(lr) and lr > 0), f"learning_rate must be > 0, got {lr!r}")
    need(
        not config.reward.path_coef or env is None or world is not None,
        "path_coef > 0 needs a CrowdNav env (the path term compares robot paths)",
    )
    space = observation_space
    if space is not None:
        try:
            packed_layout(space)
        except ValueError as e:
            raise ValueError(f"SeqGAIL: {e}") from None
        if is_dict_space(space) and env is not None and world is None:
            raise ValueError(
                "SeqGAIL takes dict observations on CrowdNav only (it renders the "
                "demonstrations' costmaps in their scenarios)"
            )
        if is_dict_space(space) and world is not None:
            need(
                not world[0].robot_visible,
                "SeqGAIL's dict observations need robot_visible=False (the crowd tape)",
            )
    unknown = sorted(set(policy_kwargs) - POLICY_KWARGS)
    need(not unknown, f"unknown policy_kwargs {unknown}; valid: {sorted(POLICY_KWARGS)}")


def check_policy_name(policy: str | type, observation_space: spaces.Space | None) -> None:
    """Raise ``ValueError`` for an ``Mlp*`` policy name on dict observations (they take
    the ``MultiInput*`` names: a CNN reads the costmap; ``observation_space`` None while a
    saved model loads)."""
    if (
        isinstance(policy, str)
        and policy.startswith("Mlp")
        and observation_space is not None
        and is_dict_space(observation_space)
    ):
        raise ValueError(
            f"dict observations take 'MultiInputLstmPolicy' or 'MultiInputPolicy' (a CNN "
            f"reads the costmap), not {policy!r}"
        )


class Networks(NamedTuple):
    """SeqGAIL's networks (:func:`build_networks`)."""

    policy: SeqGAILPolicy  # the generator G
    rollout_policy: SeqGAILPolicy  # its delayed copy, which runs the completions
    discriminator: SequenceDiscriminator  # D
    d_optimizer: th.optim.Optimizer  # D's Adam


def build_networks(
    policy_class: type[SeqGAILPolicy],
    observation_space: spaces.Box | spaces.Dict,
    action_space: spaces.Discrete,
    lr_schedule: Callable[[float], float],
    policy_kwargs: dict[str, Any],
    config: SeqGAILConfig,
    *,
    world: World | None,
    device: th.device,
) -> Networks:
    """The generator (reading CrowdNav's action masks from the observations' mask slots on
    ``world``), its rollout copy, the discriminator (sharing the generator's image
    features) and its optimiser, on ``device``, initialised from torch's global seed in
    that order."""
    n = int(action_space.n)
    dim, image = packed_layout(observation_space)
    mask = mask_slice_of(world[0]) if world is not None else None
    obs_mask = (mask.start, mask.stop) if mask is not None else None
    policy = policy_class(
        observation_space,
        action_space,
        lr_schedule,
        obs_mask=obs_mask,
        **policy_kwargs,
    ).to(device)
    rollout_policy = copy.deepcopy(policy)
    nets = config.networks
    discriminator = SequenceDiscriminator(
        dim,
        n,
        nets.d_hidden_size,
        nets.d_layers,
        image=image,
        image_features=policy.image_features,
    ).to(device)
    d_optimizer = th.optim.Adam(discriminator.parameters(), lr=config.optimisation.d_learning_rate)
    return Networks(policy, rollout_policy, discriminator, d_optimizer)


def reward_config(config: SeqGAILConfig) -> RewardConfig:
    """How completed paths are scored under ``config``'s reward settings."""
    r = config.reward
    return RewardConfig(
        lambda_=float(r.lambda_),
        baseline=float(r.baseline),
        invalid_penalty=float(r.invalid_penalty),
        refinement=bool(r.refinement),
        q_scale=float(r.q_scale),
        max_turn=math.radians(r.max_turn_deg),
        goal_tolerance=float(r.goal_tolerance),
        path_coef=float(r.path_coef),
        path_scale=float(r.path_scale),
    )


def safety_shield(config: SeqGAILConfig, world: World | None) -> SafetyShield | None:
    """The safety layer of ``world`` with ``config``'s margin and look-ahead (None off
    CrowdNav)."""
    if world is None:
        return None
    return SafetyShield(
        world[0], float(config.shield.shield_margin), int(config.shield.shield_lookahead)
    )


def _finite(v: Any) -> bool:
    return (
        isinstance(v, int | float | np.floating | np.integer)
        and not isinstance(v, bool)
        and (math.isfinite(float(v)))
    )
