"""A second domain: highway-env's driving tasks with discrete meta-actions.

Needs the optional extra (``pip install "crowdnav-seqgail[highway]"``); importing
:mod:`crowdnav_env.highway` imports ``highway_env``, which registers its ids (e.g.
``highway-fast-v0``) with Gymnasium.

This subpackage is the whole of the second domain: its demonstrators and its episode figures.
It stays apart from :mod:`crowdnav_env.agents` (CrowdNav's policies and the demonstrator
registry) because every module of it needs highway-env; the registry names its demonstrators
lazily (``"highway-idm"``, ``"highway-lookahead"``: ``"crowdnav_env.highway.expert:..."``), so
CrowdNav never imports highway-env unless one is asked for.

- :mod:`crowdnav_env.highway.expert`: experts built on highway-env's own behaviour models
  (IDM for speed, MOBIL for lane changes, mapped to ``DiscreteMetaAction``) and a short
  look-ahead search over env copies, both as dataset demonstrators.
- :mod:`crowdnav_env.highway.metrics`: per-episode crash, speed, lane-change and return
  figures.
"""

from __future__ import annotations

try:
    import highway_env  # noqa: F401  (registers highway-env's ids)
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        'crowdnav_env.highway needs highway-env: pip install "crowdnav-seqgail[highway]"'
    ) from exc

from crowdnav_env.highway.expert import IDMExpert, LookaheadExpert
from crowdnav_env.highway.metrics import EpisodeStats, drive, play_episode, summarize

__all__ = ["EpisodeStats", "IDMExpert", "LookaheadExpert", "drive", "play_episode", "summarize"]
