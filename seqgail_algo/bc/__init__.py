"""Behavioural cloning: masked maximum likelihood on (observation, action) pairs.

Modules: :mod:`.bc` (the algorithm) and :mod:`.config` (its settings, importable without
torch). The export is lazy, so the command line can read the config without loading torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__all__ = ["BC"]

if TYPE_CHECKING:
    from seqgail_algo.bc.bc import BC

__getattr__, __dir__ = lazy_exports(__name__, {"BC": "seqgail_algo.bc.bc"}, globals())
