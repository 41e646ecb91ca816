"""``crowdnav models list``: the trained models that ship with the package."""

from __future__ import annotations

import argparse


def _models_list(args: argparse.Namespace) -> None:
    """``crowdnav models list``: each shipped model, how it was trained, its figures."""
    from seqgail_algo.models import MANIFEST, summary_lines

    lines = summary_lines()
    print("\n".join(lines) if lines else f"no shipped models ({MANIFEST} is missing)")


def add_models_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav models`` command: ``list``."""
    m = sub.add_parser("models", help="list the trained models that ship with the package")
    msub = m.add_subparsers(dest="models_command", required=True)
    ls = msub.add_parser(
        "list",
        help="list the shipped models and their test-set figures",
        description="List the shipped models by name (crowdnav/<set>/<learner>: load one with "
        "SeqGAIL.load(NAME), evaluate it with crowdnav evaluate NAME), with the command that "
        "trained each and its recorded test-set figures (success, collision rate, distance "
        "metric to the RRT* expert's path) with the command that measured them.",
    )
    ls.set_defaults(func=_models_list)
