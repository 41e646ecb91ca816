"""Behavioural cloning: masked maximum likelihood on (observation, action) pairs."""

from seqgail_algo.bc.bc import BC

__all__ = ["BC"]
