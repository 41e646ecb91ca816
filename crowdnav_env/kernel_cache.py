"""Whether numba's on-disk cache holds the kernels a first episode needs.

The kernels are compiled with ``cache=True``: the first process that runs one compiles it
(about 40 s for a first env step on 2 cores) and writes it to numba's cache (``__pycache__``
beside the source, or ``NUMBA_CACHE_DIR``); later processes load it in about a second.
``scripts/compile_kernels.py`` (``make setup``) fills the cache ahead. :func:`kernels_cold`
lets a command say why its first step is slow.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence

#: The modules whose kernels a first reset and step of every scenario family compile.
FIRST_STEP_MODULES: tuple[str, ...] = (
    "crowdnav_env.geometry_kernels",
    "crowdnav_env.scenarios.kernels",
    "crowdnav_env.scenarios.room_kernels",
    "crowdnav_env.scenarios.seeds",
    "crowdnav_env.sim.chipmunk_kernels",
    "crowdnav_env.sim.crowd_kernels",
    "crowdnav_env.sim.world_kernels",
)


def _cached_index_paths(module_name: str) -> list[str]:
    """The cache index file of each caching numba kernel defined in the module."""
    from numba.core.registry import CPUDispatcher

    module = importlib.import_module(module_name)
    paths = []
    for value in vars(module).values():
        if isinstance(value, CPUDispatcher) and value.__module__ == module_name:
            cache = getattr(value, "_cache", None)
            cache_file = getattr(cache, "_cache_file", None)  # None: not cached
            if cache_file is not None:
                paths.append(cache_file._index_path)
    return paths


def kernels_cold(modules: Sequence[str] = FIRST_STEP_MODULES) -> bool:
    """True when one of ``modules`` has kernels none of which numba's cache holds yet
    (their first use compiles them). A cheap check, a few file lookups: a partly filled
    cache counts as warm; numba's internals changing make it answer False."""
    try:
        for name in modules:
            paths = _cached_index_paths(name)
            if paths and not any(os.path.exists(p) for p in paths):
                return True
    except (AttributeError, ImportError):
        return False
    return False
