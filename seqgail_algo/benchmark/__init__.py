"""The CrowdNav benchmark (``crowdnav benchmark``): every method on four fixed test sets
against the RRT* expert, with resumable parallel jobs, a report and figures.

- :mod:`~seqgail_algo.benchmark.sets`: the test sets; :mod:`~seqgail_algo.benchmark.budget`:
  training budgets and the quick / full presets;
- :mod:`~seqgail_algo.benchmark.methods`: the methods, :mod:`~seqgail_algo.benchmark.trainers`:
  how each model is trained (both dict registries), :mod:`~seqgail_algo.benchmark.models`:
  saved models with their json;
- :mod:`~seqgail_algo.benchmark.jobs`: one job (train or load, play, write its results);
  :mod:`~seqgail_algo.benchmark.runner`: running them, resumably, in worker processes or as
  Ray tasks (a backend of :mod:`crowdnav_parallel`);
- :mod:`~seqgail_algo.benchmark.report` and :mod:`~seqgail_algo.benchmark.figures`: outputs;
- :mod:`~seqgail_algo.benchmark.commands`: ``crowdnav train`` / ``crowdnav evaluate``.

The exports are lazy: the command line reads the presets, methods and sets for its help
without importing the runner (and torch).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

#: Public name -> the module that defines it.
_EXPORTS = {
    "PRESETS": "seqgail_algo.benchmark.budget",
    "Budget": "seqgail_algo.benchmark.budget",
    "parse_budget": "seqgail_algo.benchmark.budget",
    "METHODS": "seqgail_algo.benchmark.methods",
    "TRAINERS": "seqgail_algo.benchmark.trainers",
    "BenchmarkConfig": "seqgail_algo.benchmark.config",
    "BenchmarkOutcome": "seqgail_algo.benchmark.run",
    "run_benchmark": "seqgail_algo.benchmark.run",
    "TEST_SETS": "seqgail_algo.benchmark.sets",
}

__all__ = [
    "METHODS",
    "PRESETS",
    "TEST_SETS",
    "TRAINERS",
    "BenchmarkConfig",
    "BenchmarkOutcome",
    "Budget",
    "parse_budget",
    "run_benchmark",
]

if TYPE_CHECKING:
    from seqgail_algo.benchmark.budget import PRESETS, Budget, parse_budget
    from seqgail_algo.benchmark.config import BenchmarkConfig
    from seqgail_algo.benchmark.methods import METHODS
    from seqgail_algo.benchmark.run import BenchmarkOutcome, run_benchmark
    from seqgail_algo.benchmark.sets import TEST_SETS
    from seqgail_algo.benchmark.trainers import TRAINERS


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
