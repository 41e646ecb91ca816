"""DAgger: the expert labels the states the learner visits; BC retrains on the aggregate."""

from seqgail_algo.dagger.dagger import DAgger

__all__ = ["DAgger"]
