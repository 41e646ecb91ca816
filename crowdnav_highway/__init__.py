"""A second domain: highway-env's driving tasks with discrete meta-actions.

Needs the optional extra (``pip install "crowdnav-seqgail[highway]"``); importing
:mod:`crowdnav_highway` imports ``highway_env``, which registers its ids (e.g.
``highway-fast-v0``) with Gymnasium.

This package is the whole of the second domain: its demonstrators and its episode figures. It
is a top-level package of its own, beside :mod:`crowdnav_env` rather than inside it, because it
is another domain with another optional dependency: every module of it needs highway-env, and
nothing of CrowdNav's world (scenarios, crowd, lattice, features) applies to it. It uses the
env package's domain-free parts: the episode loop (:func:`crowdnav_env.episodes.play_policy`)
and the dataset :class:`~crowdnav_env.agents.demonstrators.Demonstrator` interface. The
demonstrator registry of :mod:`crowdnav_env.agents` names its experts lazily
(``"highway-idm"``, ``"highway-lookahead"``: ``"crowdnav_highway.expert:..."``), so CrowdNav
never imports highway-env unless one is asked for. ``crowdnav_env.highway`` (its path before)
still imports, as an alias of this package.

- :mod:`crowdnav_highway.expert`: experts built on highway-env's own behaviour models
  (IDM for speed, MOBIL for lane changes, mapped to ``DiscreteMetaAction``) and a short
  look-ahead search over env copies, both as dataset demonstrators.
- :mod:`crowdnav_highway.metrics`: per-episode crash, speed, lane-change and return
  figures.
"""

from __future__ import annotations

try:
    import highway_env  # noqa: F401  (registers highway-env's ids)
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        'crowdnav_highway needs highway-env: pip install "crowdnav-seqgail[highway]"'
    ) from exc

from crowdnav_highway.expert import IDMExpert, LookaheadExpert
from crowdnav_highway.metrics import EpisodeStats, drive, play_episode, summarize

__all__ = ["EpisodeStats", "IDMExpert", "LookaheadExpert", "drive", "play_episode", "summarize"]
