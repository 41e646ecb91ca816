"""PPO and MaskablePPO whose ``save`` also writes the plain data (the spec) and whose ``load``
rebuilds the zip's pickled entries from it, as SeqGAIL, BC and GAIL do
(:class:`~seqgail_algo.common.saving.SafeLoadingAlgorithm`): the benchmark's reward learners.

>>> import gymnasium as gym, crowdnav_env
>>> from seqgail_algo.ppo import PPO
>>> model = PPO("MlpPolicy", gym.make("CrowdNav-v0"), n_steps=64, batch_size=64).learn(64)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sb3_contrib import MaskablePPO as _MaskablePPO
from stable_baselines3 import PPO as _PPO

from seqgail_algo.bc.bc import actor_scores
from seqgail_algo.common.saving import SafeLoadingAlgorithm, attach_spec, spec_names


class _SpecSaving(SafeLoadingAlgorithm):
    """Saves the spec beside an SB3 algorithm's own entries (put before the SB3 class), and
    ranks the moves by the actor's logits (:class:`~seqgail_algo.common.scoring.ActionScorer`)."""

    def _excluded_save_params(self) -> list[str]:
        excluded = super()._excluded_save_params()
        attach_spec(self, excluded)  # the plain data load() rebuilds pickled entries from
        return excluded

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, *spec_names(self)], variables

    #: The :class:`~seqgail_algo.common.scoring.ActionScorer` protocol's flag: ``predict``'s
    #: action is not the unmasked logits' argmax wherever a mask applies.
    argmax_acts = False

    def scored_step(
        self, observation: Any, state: Any = None, episode_start: Any = None
    ) -> tuple[np.ndarray, Any]:
        """(N, n) the actor's unmasked logits (the ranking of the moves, see
        :class:`~seqgail_algo.common.scoring.ActionScorer`) and ``state`` (no recurrence)."""
        return actor_scores(self.policy, observation), state


class PPO(_SpecSaving, _PPO):
    """SB3's ``PPO`` (every argument as there); ``load`` runs no code from the file unless
    ``trusted=True`` (needed for zips saved by SB3's own ``PPO``)."""


class MaskablePPO(_SpecSaving, _MaskablePPO):
    """sb3-contrib's ``MaskablePPO`` (every argument as there); ``load`` runs no code from the
    file unless ``trusted=True`` (needed for zips saved by sb3-contrib's own class)."""
