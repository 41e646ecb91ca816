"""SeqGAIL: an LSTM generator of path points, an LSTM discriminator, Monte-Carlo rollouts.

Modules: :mod:`.seqgail` (the algorithm), :mod:`.policies` (the generator),
:mod:`.discriminator`, :mod:`.rewards` (scoring a completed path) and :mod:`.rollouts` (the
engines that generate paths and their Monte-Carlo rewards).
"""

from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILMlpPolicy, SeqGAILPolicy
from seqgail_algo.seqgail.seqgail import RoundStats, SeqGAIL, TrainingData

__all__ = [
    "RoundStats",
    "SeqGAIL",
    "SeqGAILMlpPolicy",
    "SeqGAILPolicy",
    "SequenceDiscriminator",
    "TrainingData",
]
