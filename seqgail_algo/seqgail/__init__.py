"""SeqGAIL: an LSTM generator of path points, an LSTM discriminator, Monte-Carlo rollouts.

Modules: :mod:`.seqgail` (the algorithm), :mod:`.policies` (the generator),
:mod:`.discriminator`, :mod:`.rewards` (scoring a completed path) and :mod:`.rollouts` (the
engines that generate paths and their Monte-Carlo rewards); the algorithm's pieces, as
functions of what they read and change: :mod:`.build` (checks, networks, reward, safety
layer), :mod:`.data` (demonstrations, normalisation, engines, held-out scores),
:mod:`.updates` (the network updates), :mod:`.steps` (a g-step and a discriminator phase),
:mod:`.rounds` (a round's bookkeeping) and :mod:`.saved` (save and load, the class's base);
:mod:`.config` (its settings) imports without torch.
The exports are lazy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

_EXPORTS = {
    "SequenceDiscriminator": "seqgail_algo.seqgail.discriminator",
    "SeqGAILMlpPolicy": "seqgail_algo.seqgail.policies",
    "SeqGAILPolicy": "seqgail_algo.seqgail.policies",
    "RoundStats": "seqgail_algo.seqgail.rounds",
    "SeqGAIL": "seqgail_algo.seqgail.seqgail",
    "TrainingData": "seqgail_algo.seqgail.data",
}

if TYPE_CHECKING:
    from seqgail_algo.seqgail.data import TrainingData
    from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
    from seqgail_algo.seqgail.policies import SeqGAILMlpPolicy, SeqGAILPolicy
    from seqgail_algo.seqgail.rounds import RoundStats
    from seqgail_algo.seqgail.seqgail import SeqGAIL

__all__ = [
    "RoundStats",
    "SeqGAIL",
    "SeqGAILMlpPolicy",
    "SeqGAILPolicy",
    "SequenceDiscriminator",
    "TrainingData",
]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
