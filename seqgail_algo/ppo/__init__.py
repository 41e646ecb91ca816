"""SB3's PPO and sb3-contrib's MaskablePPO, saved and loaded without running code from the file
(:class:`PPO`, :class:`MaskablePPO`; see :mod:`seqgail_algo.common.saving`)."""

from seqgail_algo.ppo.ppo import PPO, MaskablePPO

__all__ = ["PPO", "MaskablePPO"]
