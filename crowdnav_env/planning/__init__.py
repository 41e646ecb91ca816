"""The RRT* expert: a time-aware planner over the cost features, and its replanning policy."""

from crowdnav_env.planning.expert import RRTStarExpert, point_along
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, plan

__all__ = ["Plan", "RRTStarConfig", "RRTStarExpert", "plan", "point_along"]
