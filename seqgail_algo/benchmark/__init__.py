"""The CrowdNav benchmark (``crowdnav benchmark``): every method on four fixed test sets
against the RRT* expert, with resumable parallel jobs, a report and figures.

- :mod:`~seqgail_algo.benchmark.sets`: the test sets; :mod:`~seqgail_algo.benchmark.budget`:
  training budgets and the quick / full presets;
- :mod:`~seqgail_algo.benchmark.methods`: trainers and methods (dict registries), saved
  models with their json;
- :mod:`~seqgail_algo.benchmark.runner`: jobs, caching and the worker pool;
- :mod:`~seqgail_algo.benchmark.report` and :mod:`~seqgail_algo.benchmark.figures`: outputs;
- :mod:`~seqgail_algo.benchmark.commands`: ``crowdnav train`` / ``crowdnav evaluate``.
"""

from seqgail_algo.benchmark.budget import PRESETS, Budget, parse_budget
from seqgail_algo.benchmark.methods import METHODS, TRAINERS
from seqgail_algo.benchmark.run import BenchmarkConfig, BenchmarkOutcome, run_benchmark
from seqgail_algo.benchmark.sets import TEST_SETS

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
