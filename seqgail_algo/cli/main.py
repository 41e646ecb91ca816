"""The ``crowdnav`` command line.

crowdnav render goal-seeking --scenario room --seed 3 --out episode.gif
crowdnav quickstart --out results/quickstart
crowdnav benchmark --preset quick
crowdnav train seqgail --demos crowdnav/room/rrtstar-v0 --timesteps 5000 --out models/seqgail
crowdnav evaluate models/seqgail/model.zip --set room --episodes 20
crowdnav evaluate crowdnav/room/seqgail --plan   (a shipped model: crowdnav models list)
crowdnav tune seqgail --demos crowdnav/room/rrtstar-v0 --search-space space.json --out sweep
crowdnav results-page results/quick --name 2026-12-23-quick
crowdnav upo-benchmark --sets upo-human upo-rrt --out results/upo


Each command lives in its own module; the env commands (render, quickstart, demos) import
no learner package (nor torch), and the learning commands import them only when they run
(``crowdnav train``'s options, when it is chosen: they list the trainers). Building the
parser, and so ``crowdnav --help``, imports no learner (tests/test_imports.py). A command
may set a ``check`` default: it runs first, before Ray starts and before the command imports
torch, so that a bad argument is rejected at once.
"""

from __future__ import annotations

import argparse
import sys

from gymnasium.error import DependencyNotInstalled

from seqgail_algo import __version__
from seqgail_algo.cli.benchmark import add_benchmark_parser
from seqgail_algo.cli.deferred import DeferredParser
from seqgail_algo.cli.demos import add_demos_parser
from seqgail_algo.cli.models import add_models_parser
from seqgail_algo.cli.options import ray_backend
from seqgail_algo.cli.quickstart import add_quickstart_parser
from seqgail_algo.cli.render import add_render_parser
from seqgail_algo.cli.results_page import add_results_page_parser
from seqgail_algo.cli.train import add_evaluate_parser, add_train_parser
from seqgail_algo.cli.tune import add_tune_parser
from seqgail_algo.cli.upo import add_upo_parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crowdnav", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the full traceback of an error (default: one 'crowdnav: error:' line)",
    )
    # A command's options may wait until it is chosen (DeferredParser's ``arguments``).
    sub = parser.add_subparsers(dest="command", required=True, parser_class=DeferredParser)
    add_render_parser(sub)
    add_quickstart_parser(sub)
    add_demos_parser(sub)
    add_benchmark_parser(sub)
    add_train_parser(sub)
    add_evaluate_parser(sub)
    add_models_parser(sub)
    add_tune_parser(sub)
    add_results_page_parser(sub)
    add_upo_parser(sub)
    return parser


#: The commands that step envs (and so run the numba kernels): (command, demos subcommand).
_STEPPING = {
    "render",
    "quickstart",
    "benchmark",
    "train",
    "evaluate",
    "tune",
    "generate",
    "upo-benchmark",
}


def _announce_compilation(args: argparse.Namespace) -> None:
    """One stderr line when a command that steps envs starts with numba's cache cold (its
    first step compiles the kernels: about 40 s on 2 cores)."""
    if not {args.command, getattr(args, "demos_command", None)} & _STEPPING:
        return
    if args.command == "benchmark" and args.list:
        return
    from crowdnav_env.kernel_cache import kernels_cold

    if kernels_cold():
        print(
            "crowdnav: compiling kernels, first run only (about 40 s on 2 cores; "
            "scripts/compile_kernels.py does it ahead)",
            file=sys.stderr,
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if getattr(args, "check", None) is not None:  # its arguments, before heavy imports
            args.check(args)
        _announce_compilation(args)
        with ray_backend(args):  # --backend ray: one Ray session for the command
            code = args.func(args)
    # bad input, or a missing extra (pygame for render, ...): what is wrong, no traceback
    except (ValueError, TypeError, OSError, DependencyNotInstalled) as e:
        if args.debug:
            raise
        print(f"crowdnav: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("crowdnav: interrupted (a dataset generation resumes when rerun)", file=sys.stderr)
        return 130
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
