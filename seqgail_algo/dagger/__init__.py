"""DAgger: the expert labels the states the learner visits; BC retrains on the aggregate.

Modules: :mod:`.dagger` (the algorithm) and :mod:`.config` (its settings, importable without
torch). The export is lazy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

__all__ = ["DAgger"]

if TYPE_CHECKING:
    from seqgail_algo.dagger.dagger import DAgger

__getattr__, __dir__ = lazy_exports(__name__, {"DAgger": "seqgail_algo.dagger.dagger"}, globals())
