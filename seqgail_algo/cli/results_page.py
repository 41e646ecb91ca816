"""The ``crowdnav results-page`` command: a docs results page from a benchmark run."""

from __future__ import annotations

import argparse
from pathlib import Path


def _results_page(args: argparse.Namespace) -> int:
    from seqgail_algo.benchmark.results_page import write_results_page

    path = write_results_page(Path(args.run), args.name, Path(args.docs))
    print(f"wrote {path} (and its row in {Path(args.docs) / 'results' / 'index.md'})")
    return 0


def add_results_page_parser(sub: argparse._SubParsersAction) -> None:
    """The ``crowdnav results-page`` command."""
    p = sub.add_parser(
        "results-page",
        help="make a docs results page from a benchmark run's report",
        description="Copy a `crowdnav benchmark --out RUN` folder to DOCS/benchmark/NAME/ and "
        "write DOCS/results/NAME.md from its report.md: the command, date and machine, a "
        "summary table per set, the run's notes.md (optional, hand-written: its first '# ' "
        "line is the title), the figures; then add the run to DOCS/results/index.md and to "
        "mkdocs.yml's nav. Running it again regenerates the page.",
    )
    p.add_argument("run", help="the benchmark's output folder (holds report.md)")
    p.add_argument("--name", required=True, help="the page's name: YYYY-MM-DD-what")
    p.add_argument("--docs", default="docs", help="the docs folder (default: docs)")
    p.set_defaults(func=_results_page)
