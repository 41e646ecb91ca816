"""The one protocol code that works on any learned policy calls: :class:`ActionScorer`.

The safety layer (:mod:`seqgail_algo.common.shield`), the evaluation and the benchmark never
ask which class a model is; they call SB3's ``predict`` and, to rank the moves, the
learner's :meth:`ActionScorer.scored_step`. Every learner of this package implements it:
:class:`~seqgail_algo.SeqGAIL` (and BC-LSTM, a SeqGAIL) with its LSTM step,
:class:`~seqgail_algo.BC` (and so DAgger's learner), :class:`~seqgail_algo.GAIL` (its
generator's actor), :class:`~seqgail_algo.ppo.PPO` and :class:`~seqgail_algo.ppo.MaskablePPO`
(their actor logits) and :class:`~seqgail_algo.FCN` (its path-map scores). A policy without
it (a reference policy, an expert) is still a policy: the layer then ranks moves by closeness
to its own.

>>> import numpy as np
>>> class Greedy:  # the protocol in full: a memoryless policy with its own ranking
...     argmax_acts = True
...     def scored_step(self, observation, state=None, episode_start=None):
...         return np.atleast_2d(observation), state
...     def predict(self, observation, state=None, episode_start=None, deterministic=True):
...         scores, state = self.scored_step(observation, state, episode_start)
...         return scores.argmax(1), state
>>> scorer_of(Greedy()) is not None, scorer_of(object())
(True, None)
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class ActionScorer(Protocol):
    """A learned policy that ranks its moves.

    ``argmax_acts`` is True when ``predict(observation, state, episode_start,
    deterministic=True)`` without ``action_masks`` returns the argmax of
    :meth:`scored_step`'s scores and its next state (SeqGAIL): one pass then serves both
    (the layer's one-pass step, :data:`crowdnav_env.safety.ScoredStep`).
    """

    argmax_acts: bool

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: (actions, the next recurrent state)."""
        ...

    def scored_step(
        self, observation: Any, state: Any = None, episode_start: Any = None
    ) -> tuple[np.ndarray, Any]:
        """((n_envs, n_actions) scores of the moves for one observation or a VecEnv's batch
        (higher first; -inf or masked values rank last), the next recurrent state (``state``
        itself for a memoryless model)), for the same arguments as ``predict``."""
        ...


def scorer_of(model: Any) -> ActionScorer | None:
    """``model`` when it implements :class:`ActionScorer` (it has ``scored_step``, looked up
    as SB3 looks up ``action_masks``), else None."""
    return model if callable(getattr(model, "scored_step", None)) else None
