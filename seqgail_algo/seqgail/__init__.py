"""SeqGAIL: an LSTM generator of path points, an LSTM discriminator, Monte-Carlo rollouts."""

from seqgail_algo.seqgail.policies import SeqGAILMlpPolicy, SeqGAILPolicy, SequenceDiscriminator
from seqgail_algo.seqgail.seqgail import SeqGAIL

__all__ = ["SeqGAIL", "SeqGAILMlpPolicy", "SeqGAILPolicy", "SequenceDiscriminator"]
