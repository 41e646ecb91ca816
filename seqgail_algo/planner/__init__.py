"""Any trained generator as a receding-horizon path planner on the predicted crowd
(:class:`~seqgail_algo.planner.planner.PathPlanner`)."""

from seqgail_algo.planner.config import PlannerConfig
from seqgail_algo.planner.planner import PathPlanner, PlanState, score_candidates
from seqgail_algo.planner.sampling import Candidates, sample_candidates

__all__ = [
    "Candidates",
    "PathPlanner",
    "PlanState",
    "PlannerConfig",
    "sample_candidates",
    "score_candidates",
]
