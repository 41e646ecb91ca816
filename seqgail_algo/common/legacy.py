"""Loading model zips saved by earlier layouts of this package.

SB3 zips pickle a model's classes by module path; when a class moved, the old path is aliased
to the new module for the duration of the load only (nothing stays registered afterwards).
The module that holds the classes now names its old path itself
(:func:`register_moved_module`), so this shared module names no learner.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
from collections.abc import Iterator

#: Old module path -> the module that holds its classes now (filled by
#: :func:`register_moved_module`, e.g. SeqGAIL's policies for ``seqgail_algo.networks``).
MOVED_MODULES: dict[str, str] = {}


def register_moved_module(old: str, new: str) -> None:
    """Let :func:`moved_modules` give module ``new`` (a module path) to an ``import`` of
    ``old``, the path its classes had in an earlier layout."""
    MOVED_MODULES[old] = new


@contextlib.contextmanager
def moved_modules() -> Iterator[None]:
    """While open, ``import`` of an old module path gives the module its classes live in."""
    added = [old for old in MOVED_MODULES if old not in sys.modules]
    for old in added:
        sys.modules[old] = importlib.import_module(MOVED_MODULES[old])
    try:
        yield
    finally:
        for old in added:
            sys.modules.pop(old, None)
