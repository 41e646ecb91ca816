"""The thesis's FCN baseline: a costmap U-Net path map, greedy following and FCN-RRT*."""

from seqgail_algo.fcn.fcn import FCN, FCNRRTStarExpert

__all__ = ["FCN", "FCNRRTStarExpert"]
