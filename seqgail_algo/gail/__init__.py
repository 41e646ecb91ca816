"""GAIL: a per-transition discriminator rewarding a PPO / MaskablePPO generator.

Modules: :mod:`.gail` (the algorithm) and :mod:`.config` (its settings, importable without
torch). The export is lazy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__all__ = ["GAIL"]

if TYPE_CHECKING:
    from seqgail_algo.gail.gail import GAIL

__getattr__, __dir__ = lazy_exports(__name__, {"GAIL": "seqgail_algo.gail.gail"}, globals())
