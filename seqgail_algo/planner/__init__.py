"""Any trained generator as a receding-horizon path planner on the predicted crowd.

Modules: :mod:`.planner` (:class:`PathPlanner`, the candidates' score), :mod:`.sampling`
(K candidate paths in one batched pass), :mod:`.critic` (a learned score: the sequence
discriminator trained to convergence, :func:`train_critic`) and :mod:`.config` (its
settings). The exports are lazy, so the benchmark's budgets read the config without loading
the planner.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__all__ = [
    "Candidates",
    "PathPlanner",
    "PlanState",
    "PlannerConfig",
    "SequenceCritic",
    "sample_candidates",
    "score_candidates",
    "selection_scores",
    "train_critic",
]

if TYPE_CHECKING:
    from seqgail_algo.planner.config import PlannerConfig
    from seqgail_algo.planner.critic import SequenceCritic, train_critic
    from seqgail_algo.planner.planner import (
        PathPlanner,
        PlanState,
        score_candidates,
        selection_scores,
    )
    from seqgail_algo.planner.sampling import Candidates, sample_candidates

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Candidates": "seqgail_algo.planner.sampling",
        "PathPlanner": "seqgail_algo.planner.planner",
        "PlanState": "seqgail_algo.planner.planner",
        "PlannerConfig": "seqgail_algo.planner.config",
        "SequenceCritic": "seqgail_algo.planner.critic",
        "sample_candidates": "seqgail_algo.planner.sampling",
        "score_candidates": "seqgail_algo.planner.planner",
        "selection_scores": "seqgail_algo.planner.planner",
        "train_critic": "seqgail_algo.planner.critic",
    },
    globals(),
)
