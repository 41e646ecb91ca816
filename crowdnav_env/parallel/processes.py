"""The local backend's worker processes: their start method."""

from __future__ import annotations

import multiprocessing as mp


def mp_context(preload: str) -> mp.context.BaseContext:
    """forkserver, whose server imports the module ``preload`` once (its workers fork from it
    with that module, and numba's cache, loaded), else spawn."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([preload])
        return ctx
    return mp.get_context("spawn")
