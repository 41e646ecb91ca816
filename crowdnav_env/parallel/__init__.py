"""Moved: the parallel backends are the top-level package :mod:`crowdnav_parallel`.

This shim re-exports it for code written against the old path (``crowdnav_env.parallel``,
``crowdnav_env.parallel.ray_backend``, ...), with a ``DeprecationWarning``; import
``crowdnav_parallel`` instead.
"""

import sys
import warnings

import crowdnav_parallel
from crowdnav_parallel import *  # noqa: F403
from crowdnav_parallel import backends, processes, ray_backend

warnings.warn(
    "crowdnav_env.parallel moved to crowdnav_parallel; import it from there",
    DeprecationWarning,
    stacklevel=2,
)
for _name, _module in (
    ("backends", backends),
    ("processes", processes),
    ("ray_backend", ray_backend),
):
    sys.modules[f"{__name__}.{_name}"] = _module

__all__ = crowdnav_parallel.__all__
