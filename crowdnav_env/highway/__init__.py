"""The old path of :mod:`crowdnav_highway` (highway-env's domain, the ``highway`` extra).

``crowdnav_env.highway``, ``crowdnav_env.highway.expert`` and ``crowdnav_env.highway.metrics``
are the modules of :mod:`crowdnav_highway` under their earlier names (the same module objects),
so code written against them and the demonstrator factories that earlier datasets record
(``"crowdnav_env.highway.expert:IDMExpert"`` in their metadata) still resolve.
"""

from __future__ import annotations

import sys

from crowdnav_highway import (
    EpisodeStats,
    IDMExpert,
    LookaheadExpert,
    drive,
    expert,
    metrics,
    play_episode,
    summarize,
)

sys.modules[f"{__name__}.expert"] = expert
sys.modules[f"{__name__}.metrics"] = metrics

__all__ = ["EpisodeStats", "IDMExpert", "LookaheadExpert", "drive", "play_episode", "summarize"]
