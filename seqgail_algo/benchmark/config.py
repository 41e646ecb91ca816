"""One benchmark run's settings (:class:`BenchmarkConfig`), checked when made; light to
import (no runner, no torch), so that ``crowdnav benchmark`` checks its arguments first."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from crowdnav_parallel.backends import check_backend
from seqgail_algo.benchmark.budget import PRESETS, Budget
from seqgail_algo.benchmark.methods import METHODS, get_methods
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS, get_set


@dataclass(frozen=True)
class BenchmarkConfig:
    """One benchmark run (:meth:`from_preset` fills in a preset's defaults).

    :param preset: the preset's name, for the report.
    :param methods: method names (registry order).
    :param sets: test set names.
    :param seeds: training seeds of the learned methods.
    :param episodes: test scenarios per set (the first test seeds).
    :param budget: training budget.
    :param workers: worker processes (1: run in this process); with the Ray backend, the
        CPUs of the local Ray instance it starts (on a cluster, its CPUs).
    :param out: output folder.
    :param overwrite: redo jobs finished with another budget.
    :param progress: show a progress bar.
    :param figures: draw the figures.
    :param command: the command line, for the report.
    :param ablation_sets: the SeqGAIL ablation rows run on these of ``sets`` only (None: all).
    :param ablation_seeds: ... and with these of ``seeds`` only (None: all).
    :param backend: ``"local"`` (processes) or ``"ray"`` (each job a Ray task).
    :param address: the Ray cluster (``"auto"``, ``host:port``; None: a local instance).
    """

    preset: str
    methods: tuple[str, ...]
    sets: tuple[str, ...]
    seeds: tuple[int, ...]
    episodes: int
    budget: Budget
    workers: int
    out: Path
    overwrite: bool = False
    progress: bool = True
    figures: bool = True
    command: str = ""
    ablation_sets: tuple[str, ...] | None = None
    ablation_seeds: tuple[int, ...] | None = None
    backend: str = "local"
    address: str | None = None

    def __post_init__(self) -> None:
        check_backend(self.backend, self.address)
        if not self.methods:
            raise ValueError(f"choose at least one method; valid: {list(METHODS)}")
        get_methods(list(self.methods))
        if not self.sets:
            raise ValueError(f"choose at least one test set; valid: {list(TEST_SETS)}")
        for name in self.sets:
            get_set(name)
        if not self.seeds or any(
            isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in self.seeds
        ):
            raise ValueError(f"seeds must be ints >= 0, got {list(self.seeds)}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct, got {list(self.seeds)}")
        TEST_SETS[self.sets[0]].seeds(self.episodes)  # validates episodes
        for name in self.ablation_sets or ():
            get_set(name)
        if self.ablation_seeds is not None and not self.ablation_seeds:
            raise ValueError("ablation_seeds must be None or name at least one seed")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {self.workers!r}")

    @classmethod
    def from_preset(
        cls,
        preset: str = "quick",
        methods: Sequence[str] | None = None,
        sets: Sequence[str] | None = None,
        seeds: Sequence[int] | None = None,
        episodes: int | None = None,
        budget: Budget | None = None,
        out: str | Path | None = None,
        **kwargs: Any,
    ) -> BenchmarkConfig:
        """The preset's settings, with the given ones instead (None: the preset's; methods:
        all but the preset's ``leave_out`` rows, the ablation rows only where the preset has
        them; sets: the four CrowdNav sets (``DEFAULT_SETS``; ``"highway"`` by name only);
        out: ``results/<preset>``)."""
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; valid: {sorted(PRESETS)}")
        p = PRESETS[preset]
        scope = p.get("ablations", True)
        if methods is None and isinstance(scope, dict):
            kwargs.setdefault("ablation_sets", tuple(scope["sets"]))
            kwargs.setdefault("ablation_seeds", tuple(scope["seeds"]))
        chosen = get_methods(None if methods is None else list(methods), bool(scope))
        if methods is None:
            left_out = p.get("leave_out", ())
            chosen = [
                m for m in chosen if not any(fnmatchcase(m.name, pattern) for pattern in left_out)
            ]
        return cls(
            preset=preset,
            methods=tuple(m.name for m in chosen),
            sets=tuple(DEFAULT_SETS if sets is None else sets),
            seeds=tuple(p["seeds"] if seeds is None else seeds),
            episodes=p["episodes"] if episodes is None else episodes,
            budget=p["budget"] if budget is None else budget,
            out=Path(f"results/{preset}" if out is None else out),
            **kwargs,
        )
