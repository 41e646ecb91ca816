"""Learning from demonstrations for CrowdNav: SeqGAIL, GAIL and BC (Stable-Baselines3 style).

``from seqgail_algo import SeqGAIL``; the ``crowdnav`` command line is :mod:`seqgail_algo.cli`.
"""

from seqgail_algo.networks import SeqGAILPolicy
from seqgail_algo.seqgail import SeqGAIL

__version__ = "0.1.0"

__all__ = ["SeqGAIL", "SeqGAILPolicy"]
