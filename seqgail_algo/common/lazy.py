"""Lazy package exports: a name is imported from its module on first access (PEP 562).

A module that needs the learners' extra (torch, SB3, sb3-contrib) when it is missing raises
:class:`~seqgail_algo.common.algos.AlgosNotInstalled` with its install command."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: Mapping[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` for ``exports`` (name -> module).

    :param namespace: the package's ``globals()``, listed by ``__dir__`` beside the exports.
    """

    def getattr_(name: str) -> Any:
        if name in exports:
            try:
                module = importlib.import_module(exports[name])
            except ModuleNotFoundError as e:  # the learners' extra missing: say which
                from seqgail_algo.common.algos import as_algos_error  # imports gymnasium

                raise as_algos_error(e) from e
            return getattr(module, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_() -> list[str]:
        return sorted([*namespace, *exports])

    return getattr_, dir_
