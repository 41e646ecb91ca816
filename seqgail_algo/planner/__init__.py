"""Any trained generator as a receding-horizon path planner on the predicted crowd.

Modules: :mod:`.planner` (:class:`PathPlanner`, the candidates' score), :mod:`.sampling`
(K candidate paths in one batched pass) and :mod:`.config` (its settings). The exports are
lazy, so the benchmark's budgets read the config without loading the planner.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__all__ = [
    "Candidates",
    "PathPlanner",
    "PlanState",
    "PlannerConfig",
    "sample_candidates",
    "score_candidates",
]

if TYPE_CHECKING:
    from seqgail_algo.planner.config import PlannerConfig
    from seqgail_algo.planner.planner import PathPlanner, PlanState, score_candidates
    from seqgail_algo.planner.sampling import Candidates, sample_candidates

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Candidates": "seqgail_algo.planner.sampling",
        "PathPlanner": "seqgail_algo.planner.planner",
        "PlanState": "seqgail_algo.planner.planner",
        "PlannerConfig": "seqgail_algo.planner.config",
        "sample_candidates": "seqgail_algo.planner.sampling",
        "score_candidates": "seqgail_algo.planner.planner",
    },
    globals(),
)
