"""Loading model zips saved by earlier layouts of this package.

SB3 zips pickle a model's classes by module path; when a class moved, the old path is aliased
to the new module for the duration of the load only (nothing stays registered afterwards).
"""

from __future__ import annotations

import contextlib
import importlib
import sys
from collections.abc import Iterator

#: Old module path -> the module that holds its classes now.
MOVED_MODULES = {
    "seqgail_algo.networks": "seqgail_algo.seqgail.policies",
}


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
