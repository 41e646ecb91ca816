"""The ``crowdnav`` command line. Env commands (render, demos, quickstart) import no torch."""

from seqgail_algo.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
