"""Path generation and Monte-Carlo rewards R_t for SeqGAIL (METHOD.md eq. 3.6-3.7).

Two engines, one contract (:class:`RolloutEngine`, in :mod:`.base`):

- :class:`TapeRollouts` (:mod:`.tape`; CrowdNav with ``robot_visible=False``): generation
  and all completions batched on the crowd tape.
- :class:`CopyRollouts` (:mod:`.copies`; any env with a Discrete action space, and CrowdNav
  with ``robot_visible=True``): every completion steps a deep copy of the env. Exact and slow.

Both score a completed path with :class:`~seqgail_algo.seqgail.rewards.RewardConfig` and return
the same quantities, so they are interchangeable (a test checks they agree exactly with
greedy completions). ``generate`` returns :class:`GeneratedPaths` carrying their ``trace``
(:class:`TapeTrace` or :class:`CopyTrace`), which ``step_rewards(paths, ...)`` completes
from: an engine holds no state between the two calls.
"""

from seqgail_algo.seqgail.rollouts.base import (
    GeneratedPaths,
    RolloutEngine,
    StepRewards,
)
from seqgail_algo.seqgail.rollouts.copies import CopyRollouts, CopyTrace
from seqgail_algo.seqgail.rollouts.tape import TapeRollouts, TapeTrace

__all__ = [
    "CopyRollouts",
    "CopyTrace",
    "GeneratedPaths",
    "RolloutEngine",
    "StepRewards",
    "TapeRollouts",
    "TapeTrace",
]
