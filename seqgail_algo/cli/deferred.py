"""Subcommand parsers whose options are added when the command is used.

``crowdnav --help`` and every other command build the whole parser, so a command whose options
come from heavy modules (``crowdnav train`` lists the trainers, whose table imports the learners'
configs) would make all of them import those modules. A :class:`DeferredParser` given
``arguments`` adds its options (and may set its description) only when it parses or prints its
help or usage, that is when its own command was chosen.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any


class DeferredParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that calls ``arguments(self)`` once, before it is first used.

    :param arguments: adds the parser's options (``None``: a plain parser).
    """

    def __init__(
        self,
        *args: Any,
        arguments: Callable[[argparse.ArgumentParser], None] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self._arguments = arguments

    def _complete(self) -> None:
        arguments, self._arguments = self._arguments, None
        if arguments is not None:
            arguments(self)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: Any = None
    ) -> tuple[Any, list[str]]:
        self._complete()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._complete()
        return super().format_usage()

    def format_help(self) -> str:
        self._complete()
        return super().format_help()
