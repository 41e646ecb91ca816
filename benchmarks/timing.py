"""Timing helper shared by the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable


def per_call(fn: Callable[[], object], min_time: float = 0.5) -> float:
    """Mean seconds per call of ``fn`` (after one warm-up call) over at least ``min_time`` s."""
    fn()
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < min_time:
        fn()
        n += 1
    return elapsed / n
