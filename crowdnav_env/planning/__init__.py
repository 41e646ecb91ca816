"""The RRT* expert: a time-aware planner over the cost features, its replanning policy, and
weight fitting by inverse RL."""

from crowdnav_env.planning.expert import OTHER_SEED, REFERENCE_SEED, RRTStarExpert, point_along
from crowdnav_env.planning.irl import (
    IRLResult,
    PathDemonstration,
    expert_demonstrations,
    fit_weights,
    pedestrian_demonstrations,
)
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, plan

__all__ = [
    "OTHER_SEED",
    "REFERENCE_SEED",
    "IRLResult",
    "PathDemonstration",
    "Plan",
    "RRTStarConfig",
    "RRTStarExpert",
    "expert_demonstrations",
    "fit_weights",
    "pedestrian_demonstrations",
    "plan",
    "point_along",
]
