"""The ``crowdnav`` command line (also ``python -m seqgail_algo.cli``). Env commands (render,
demos, quickstart) import no learner."""

from seqgail_algo.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
