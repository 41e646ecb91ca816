"""Imported first by the learners' command modules: raises
:class:`~seqgail_algo.common.algos.AlgosNotInstalled`, naming ``pip install
'crowdnav-seqgail[algos]'``, when torch, Stable-Baselines3 or sb3-contrib is missing."""

from seqgail_algo.common.algos import require_algos

require_algos()
