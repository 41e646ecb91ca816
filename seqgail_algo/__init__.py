"""Learning from demonstrations for CrowdNav: SeqGAIL, BC, GAIL and FCN (Stable-Baselines3 style).

``from seqgail_algo import SeqGAIL`` (also ``BC``, ``GAIL``, ``FCN``, ``SeqGAILPolicy`` and
``shielded``, the safety layer around any of them, and ``PathPlanner``, any of them planning
whole paths on the predicted crowd). The
exports are lazy, so ``import seqgail_algo`` (and the ``crowdnav`` command line,
:mod:`seqgail_algo.cli`) does not import torch until a learner is asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {
    "SeqGAIL": "seqgail_algo.seqgail.seqgail",
    "SeqGAILPolicy": "seqgail_algo.seqgail.policies",
    "BC": "seqgail_algo.bc.bc",
    "GAIL": "seqgail_algo.gail.gail",
    "FCN": "seqgail_algo.fcn.fcn",
    "DAgger": "seqgail_algo.dagger.dagger",
    "shielded": "seqgail_algo.common.shield",
    "PathPlanner": "seqgail_algo.planner.planner",
}

__all__ = ["BC", "FCN", "GAIL", "DAgger", "PathPlanner", "SeqGAIL", "SeqGAILPolicy", "shielded"]

if TYPE_CHECKING:
    from seqgail_algo.bc.bc import BC
    from seqgail_algo.common.shield import shielded
    from seqgail_algo.dagger.dagger import DAgger
    from seqgail_algo.fcn.fcn import FCN
    from seqgail_algo.gail.gail import GAIL
    from seqgail_algo.planner.planner import PathPlanner
    from seqgail_algo.seqgail.policies import SeqGAILPolicy
    from seqgail_algo.seqgail.seqgail import SeqGAIL


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
