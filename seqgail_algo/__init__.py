"""Learning from demonstrations for CrowdNav: SeqGAIL, GAIL and BC (Stable-Baselines3 style).

The algorithms arrive with their issues; today this package holds the ``crowdnav`` command
line (:mod:`seqgail_algo.cli`).
"""

__version__ = "0.1.0"
