"""The UPO benchmark's runner and report (``crowdnav upo-benchmark``).

For each fold of each named set, the rows (:mod:`~seqgail_algo.benchmark.upo_rows`) make a
path for every test image (or the first ``max_test`` of each fold, spread evenly) and
:func:`~seqgail_algo.benchmark.upo.score_path` scores it. The learners are trained per fold
and training seed. ``results.csv`` holds one line per (row, seed, image); ``report.md`` the
per-fold and overall means +- standard errors over test images (learned rows: over images
and seeds pooled, plus the spread of the seeds' means); ``fig_paths.png`` a handful of scenes
as the thesis's Fig. 4.1.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seqgail_algo.benchmark.budget import PRESETS, Budget
from seqgail_algo.benchmark.upo import (
    HUMAN_SETS,
    Scene,
    UpoFold,
    check_disjoint,
    folds,
    make_upo_env,
    reset_to,
    score_path,
    write_rows,
)
from seqgail_algo.benchmark.upo_rows import (
    Row,
    expert_row,
    fcn_row,
    fcn_rrtstar_row,
    irl_weights,
    label_row,
    policy_row,
    scan_fcn_row,
    straight,
    train_fold,
)

#: The rows a run can have, in the report's order.
ROW_KINDS = (
    "straight",
    "label",
    "fcn",
    "fcn-rrtstar",
    "fcn-ours",
    "rrtstar",
    "rrtstar-irl",
    "bc",
    "bc-lstm",
    "seqgail",
    "seqgail+plan",
    "seqgail+plan-rrt",
    "seqgail+plan-rrt-irl",
    "room-seqgail",
)
#: The rows that plan with RRT* weights fitted by IRL on the fold's training labels.
IRL_ROWS = {"rrtstar-irl", "seqgail+plan-rrt-irl"}
#: The rows that need the fold's demonstration learners trained, per training seed.
LEARNED_ROWS = {"bc", "bc-lstm", "seqgail", "seqgail+plan", "seqgail+plan-rrt",
                "seqgail+plan-rrt-irl"}  # fmt: skip
#: The row of our FCN, trained per fold and training seed on the fold's scans.
SCAN_FCN_ROW = "fcn-ours"
#: The rows run when none are named.
DEFAULT_ROWS = ROW_KINDS


@dataclass
class UpoRun:
    """What to run: sets, rows, training seeds, the learners' budget, test images per fold."""

    sets: Sequence[str] = ("upo-human", "upo-rrt")
    rows: Sequence[str] = DEFAULT_ROWS
    seeds: Sequence[int] = (0,)
    budget: Budget = field(default_factory=lambda: PRESETS["quick"]["budget"])
    max_test: int | None = None
    fold_indices: Sequence[int] | None = None
    irl_demos: int = 40
    irl_iterations: int = 6
    #: The env options the learners train and act with (``{}``: the plain env and its flat
    #: observation; ``upo_rows.CANDIDATE_SLOTS``: the candidate slots too).
    learner_env: Mapping[str, Any] = field(default_factory=dict)
    command: str = ""
    #: What the run logged (IRL weights, training times, fold times), for the report.
    notes: list[str] = field(default_factory=list)

    def check(self) -> None:
        unknown = sorted(set(self.rows) - set(ROW_KINDS))
        if unknown:
            raise ValueError(f"unknown UPO rows {unknown}; valid: {list(ROW_KINDS)}")
        if self.max_test is not None and self.max_test < 1:
            raise ValueError(f"max_test must be >= 1 or None, got {self.max_test!r}")
        if not self.seeds:
            raise ValueError("need at least one training seed")
        for s in self.sets:
            folds(s)  # raises for an unknown set
        if self.learner_env:  # an unknown or bad option fails here, before any work
            make_upo_env(HUMAN_SETS[0], **dict(self.learner_env)).close()


def test_images(fold: UpoFold, max_test: int | None) -> list[Any]:
    """The fold's test images, or ``max_test`` of them evenly spread in file order."""
    test = list(fold.test)
    if max_test is None or max_test >= len(test):
        return test
    pick = np.linspace(0, len(test) - 1, max_test).round().astype(int)
    return [test[i] for i in sorted(set(pick.tolist()))]


def _fixed_rows(run: UpoRun, fold: UpoFold, irl: np.ndarray | None) -> list[Row]:
    """The rows that need no training seed (the FCN, the expert with the default weights
    and with the fold's IRL weights ``irl``)."""
    rows = []
    if "straight" in run.rows:
        rows.append(Row("straight line", straight))
    if "label" in run.rows:
        rows.append(label_row())
    if "fcn" in run.rows:
        rows.append(fcn_row(fold.network))
    if "fcn-rrtstar" in run.rows:
        rows.append(fcn_rrtstar_row(fold.network))
    if "rrtstar" in run.rows:
        rows.append(expert_row("RRT* (default weights)"))
    if "rrtstar-irl" in run.rows:
        rows.append(expert_row("RRT* (IRL weights)", weights=irl))
    if "room-seqgail" in run.rows and fold.benchmark == "upo-human":
        from seqgail_algo.seqgail.seqgail import SeqGAIL

        rows.append(
            policy_row(
                "SeqGAIL room (sim-to-real)",
                SeqGAIL.load("crowdnav/room/seqgail", device="cpu"),
                learned=False,
            )
        )
    return rows


def _learned_rows(
    run: UpoRun, fold: UpoFold, seed: int, irl: np.ndarray | None, out: Path, log: Any
) -> list[Row]:
    """The rows of the learners trained on the fold with training seed ``seed``; the
    ``+plan-rrt`` rows plan as the benchmark's rows of that name do (``PLAN_RRT_SETTINGS``),
    with the default weights or the fold's IRL weights ``irl``."""
    from seqgail_algo.benchmark.methods import PLAN_RRT_SETTINGS

    folder = out / "models" / fold.name / f"seed{seed}"
    rows = []
    if SCAN_FCN_ROW in run.rows:
        row, seconds = scan_fcn_row(fold, seed, folder, run.budget)
        log(f"{fold.name} seed {seed}: trained our FCN in {seconds:.0f} s")
        rows.append(row)
    if not LEARNED_ROWS & set(run.rows):
        return rows
    env = dict(run.learner_env)
    models = train_fold(fold, seed, run.budget, folder, with_bc="bc" in run.rows, env_options=env)
    times = ", ".join(f"{k} {v:.0f} s" for k, v in models["seconds"].items())
    log(f"{fold.name} seed {seed}: trained {times}")
    seqgail = models["seqgail"]
    if "bc" in run.rows:
        rows.append(policy_row("BC", models["bc"], env_options=env))
    if "bc-lstm" in run.rows:
        rows.append(policy_row("BC-LSTM", models["bc-lstm"], env_options=env))
    if "seqgail" in run.rows:
        rows.append(policy_row("SeqGAIL", seqgail, env_options=env))
    if "seqgail+plan" in run.rows:
        rows.append(policy_row("SeqGAIL+plan", seqgail, planner={}, env_options=env))
    if "seqgail+plan-rrt" in run.rows:
        rows.append(
            policy_row(
                "SeqGAIL+plan-rrt", seqgail, planner=dict(PLAN_RRT_SETTINGS), env_options=env
            )
        )
    if "seqgail+plan-rrt-irl" in run.rows:
        settings = {**PLAN_RRT_SETTINGS, "weights": irl}
        rows.append(
            policy_row("SeqGAIL+plan-rrt (IRL weights)", seqgail, planner=settings, env_options=env)
        )
    return rows


def score_rows(
    rows: list[Row], fold: UpoFold, images: list[Any], seed: int | None
) -> tuple[list[dict[str, Any]], dict[tuple[str, Any], Any]]:
    """Every row's path on every image, scored: ``(results, paths)``, a result dict per row
    and image and the paths by ``(row name, image)``. One env of the test images' sets per
    set of env options the rows ask for; each image's scene is read once, from the plain one."""
    pool = "+".join(dict.fromkeys(s for s, _ in fold.test))
    envs = {
        options: make_upo_env(pool, **dict(options))
        for options in {(), *(r.env_options for r in rows)}
    }
    out: list[dict[str, Any]] = []
    paths: dict[tuple[str, Any], Any] = {}
    for image in images:
        reset_to(envs[()], pool, image)
        scene = Scene.of(envs[()], image)
        for row in rows:
            env = envs[row.env_options]
            reset_to(env, pool, image)
            t0 = time.perf_counter()
            path = row.generate(env, scene)
            r = score_path(path, scene, time.perf_counter() - t0)
            r.update(benchmark=fold.benchmark, fold=fold.index, row=row.name, seed=seed)
            out.append(r)
            paths[(row.name, image)] = np.asarray(path).tolist()
    for env in envs.values():
        env.close()
    return out, paths


def _run_fold(
    run: UpoRun, fold: UpoFold, out: Path, log: Callable[[str], None]
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """One fold: the fixed rows, then the learned rows of each training seed (the paths of
    the first seed's kept for the figure)."""
    check_disjoint(fold)
    images = test_images(fold, run.max_test)
    t0 = time.perf_counter()
    irl = None
    if IRL_ROWS & set(run.rows):
        irl, sec = irl_weights(fold, run.irl_demos, run.irl_iterations)
        log(f"{fold.name}: IRL weights {np.round(irl, 3).tolist()} in {sec:.0f} s")
    results, p = score_rows(_fixed_rows(run, fold, irl), fold, images, None)
    paths = {_key(fold, k): v for k, v in p.items()}
    for seed in run.seeds:
        learned = _learned_rows(run, fold, seed, irl, out, log)
        if learned:
            rows, p = score_rows(learned, fold, images, seed)
            results += rows
            if seed == run.seeds[0]:
                paths.update({_key(fold, k): v for k, v in p.items()})
    log(f"{fold.name}: {len(images)} test images, {time.perf_counter() - t0:.0f} s")
    return results, paths


def _key(fold: UpoFold, key: tuple[str, Any]) -> str:
    """paths.json's key of a (row, image) path: ``fold|row|set/file``."""
    row, (s, f) = key
    return f"{fold.name}|{row}|{s}/{f}"


def run_upo(run: UpoRun, out: Path, log: Callable[..., None] = print) -> Path:
    """Run the benchmark into ``out`` (results.csv, paths.json, report.md, fig_paths.png)."""
    from seqgail_algo.benchmark.upo_report import machine, write_report

    run.check()
    out.mkdir(parents=True, exist_ok=True)

    def note(line: str) -> None:
        run.notes.append(line)
        log(line)

    results: list[dict[str, Any]] = []
    paths: dict[str, Any] = {}
    t_start = time.perf_counter()
    for bench in run.sets:
        for fold in folds(bench):
            if run.fold_indices is None or fold.index in run.fold_indices:
                rows, p = _run_fold(run, fold, out, note)
                results += rows
                paths.update(p)
    write_rows(results, out / "results.csv")
    (out / "paths.json").write_text(json.dumps(paths))
    seconds = time.perf_counter() - t_start
    machine_line = machine()
    meta = {
        "sets": list(run.sets),
        "rows": list(run.rows),
        "seeds": list(run.seeds),
        "max_test": run.max_test,
        "fold_indices": None if run.fold_indices is None else list(run.fold_indices),
        "budget": run.budget.to_dict(),
        "learner_env": dict(run.learner_env),
        "command": run.command,
        "notes": run.notes,
        "seconds": seconds,
        "machine": machine_line,
    }
    (out / "run.json").write_text(json.dumps(meta, indent=1))
    write_report(run, results, paths, out, seconds, machine_line)
    return out / "report.md"


def rewrite_report(out: Path) -> Path:
    """report.md again from a finished run's run.json, results.csv and paths.json."""
    from seqgail_algo.benchmark.upo_report import read_results, write_report

    meta = json.loads((out / "run.json").read_text())
    budget = Budget(**{**meta["budget"], "settings": meta["budget"].get("settings", {})})
    run = UpoRun(
        sets=tuple(meta["sets"]),
        rows=tuple(meta["rows"]),
        seeds=tuple(meta["seeds"]),
        budget=budget,
        max_test=meta["max_test"],
        fold_indices=meta.get("fold_indices"),
        # runs before 2026-12-24 did not record it: their learners had the plain env
        learner_env=meta.get("learner_env", {}),
        command=meta["command"],
        notes=list(meta["notes"]),
    )
    results, paths = read_results(out)
    # runs before 2026-12-24 did not record their machine
    machine_line = meta.get("machine", "not recorded")
    write_report(run, results, paths, out, float(meta["seconds"]), machine_line)
    return out / "report.md"
