"""GAIL: a per-transition discriminator rewarding a PPO / MaskablePPO generator."""

from seqgail_algo.gail.gail import GAIL

__all__ = ["GAIL"]
