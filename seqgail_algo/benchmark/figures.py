"""The benchmark's figures (matplotlib, object-oriented API, no display needed): thesis
Fig. 4.1/4.2 (generated vs expert paths), 4.3/4.4 (distance metric and feature-count error
per set), 4.5 (distance metric vs expert path length) and learning curves; on the highway
set, the drivers' crash rate, return and agreement with the expert."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.rendering import plot_episode
from seqgail_algo.benchmark.jobs import Job, load_paths
from seqgail_algo.benchmark.methods import METHODS
from seqgail_algo.benchmark.report import JobResult, aggregate
from seqgail_algo.benchmark.sets import TEST_SETS

#: Methods drawn in the path grids, in order of preference.
PATH_METHODS = ("seqgail", "bc-lstm", "gail", "fcn-rrtstar", "bc", "maskable-ppo", "fcn")


def _methods_in(results: Sequence[JobResult]) -> list[str]:
    present = {r.job.method for r in results}
    return [m for m in METHODS if m in present]


def _over_seeds(
    agg: dict[tuple[str, str], dict[str, np.ndarray]], s: str, methods: Sequence[str], key: str
) -> tuple[list[float], list[float]]:
    """Per method, the mean and the std over training seeds of column ``key`` on set ``s``
    (NaN and 0 where it has no value)."""
    vals = [agg.get((s, m), {}).get(key, np.array([np.nan])) for m in methods]
    mean = [float(np.nanmean(v)) if np.isfinite(v).any() else np.nan for v in vals]
    std = [float(np.nanstd(v, ddof=1)) if np.isfinite(v).sum() > 1 else 0.0 for v in vals]
    return mean, std


def error_bars(results: Sequence[JobResult], sets: Sequence[str], path: Path) -> Path:
    """Per set, bars of the distance metric and the feature-count error per method (mean
    over test scenarios, error bars: std over training seeds), with the expert's noise floor
    (the expert with another planner seed) as a dashed line."""
    agg = aggregate(results)
    floor = "expert-other-seed"
    methods = [m for m in _methods_in(results) if m not in ("expert", floor)]
    fig = Figure(figsize=(3.2 * len(sets) + 1, 5.5), layout="constrained")
    axes = fig.subplots(2, len(sets), squeeze=False)
    keys = (
        ("mean_distance_metric", "distance metric (m)"),
        ("mean_feature_count_error", "FC error"),
    )
    x = np.arange(len(methods))
    for j, s in enumerate(sets):
        for i, (key, label) in enumerate(keys):
            ax = axes[i, j]
            mean, std = _over_seeds(agg, s, methods, key)
            ax.bar(x, mean, yerr=std, color="tab:blue", alpha=0.8, capsize=3)
            if (s, floor) in agg:
                level = float(np.nanmean(agg[(s, floor)][key]))
                ax.axhline(level, color="tab:red", ls="--", lw=1, label="expert noise floor")
                ax.legend(fontsize="x-small", loc="upper left")
            ax.set_xticks(x, methods, rotation=60, ha="right", fontsize="small")
            ax.set_ylabel(label)
            if i == 0:
                ax.set_title(TEST_SETS[s].title, fontsize="small")
    fig.savefig(path, dpi=110)
    return path


def path_grid(
    out: Path,
    results: Sequence[JobResult],
    set_name: str,
    test_seeds: Sequence[int],
    path: Path,
    n_scenarios: int = 3,
    n_methods: int = 3,
) -> Path | None:
    """Rows: the first test scenarios; columns: a few learned methods (first training
    seed) against the expert's executed path (dashed)."""
    here = [r for r in results if r.job.set == set_name]
    present = {r.job.method: r.job for r in sorted(here, key=lambda r: r.job) if r.rows}
    methods = [m for m in PATH_METHODS if m in present][:n_methods]
    if not methods and "straight" in present:
        methods = ["straight"]
    if not methods or "expert" not in present:
        return None
    expert = load_paths(Job("expert", set_name), out)
    seeds = [s for s in test_seeds if s in expert][:n_scenarios]
    paths = {m: load_paths(present[m], out) for m in methods}
    env = TEST_SETS[set_name].make_env()
    fig = Figure(figsize=(4.6 * len(methods), 3.6 * len(seeds)), layout="constrained")
    axes = fig.subplots(len(seeds), len(methods), squeeze=False)
    for i, s in enumerate(seeds):
        env.reset(seed=s, options={"scenario_seed": s})
        u = unwrapped_crowdnav(env)
        for j, m in enumerate(methods):
            robot = paths[m].get(s)
            if robot is None:
                axes[i, j].set_axis_off()
                continue
            last = max(len(robot), len(expert[s])) - 1
            u.world.tape.ensure(last)
            people = np.array(u.world.tape.positions[: last + 1])
            plot_episode(
                u.scenario,
                robot,
                people,
                demo_path=expert[s],
                ax=axes[i, j],
                title=f"{m}, seed {s}",
                path_label="generated",
                demo_label="RRT* expert",
            )
            if j < len(methods) - 1:
                axes[i, j].get_legend().remove()
    env.close()
    fig.suptitle(TEST_SETS[set_name].title)
    fig.savefig(path, dpi=90)
    return path


def distance_vs_length(results: Sequence[JobResult], sets: Sequence[str], path: Path) -> Path:
    """Distance metric of each episode against the expert's path length, per set."""
    fig = Figure(figsize=(4.0 * len(sets), 3.6), layout="constrained")
    axes = fig.subplots(1, len(sets), squeeze=False)[0]
    markers = "osd^v<>ph*X"
    methods = [m for m in _methods_in(results) if m != "expert"]
    for ax, s in zip(axes, sets, strict=True):
        for k, m in enumerate(methods):
            rows = [row for r in results if r.job.set == s and r.job.method == m for row in r.rows]
            if not rows:
                continue
            xy = np.array([[row["expert_path_length"], row["distance_metric"]] for row in rows])
            ax.scatter(*xy.T, s=12, marker=markers[k % len(markers)], alpha=0.7, label=m)
        ax.set_xlabel("expert path length (m)")
        ax.set_ylabel("distance metric (m)")
        ax.set_title(TEST_SETS[s].title, fontsize="small")
    axes[-1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=110)
    return path


def _read_curve(csv_path: Path, x_key: str, y_key: str) -> np.ndarray:
    """(N, 2) points of two columns of an SB3 progress.csv (rows with both set)."""
    if not csv_path.is_file():
        return np.zeros((0, 2))
    pts = []
    with open(csv_path, newline="") as f:
        for row in csv.DictReader(f):
            try:
                x, y = float(row.get(x_key) or "nan"), float(row.get(y_key) or "nan")
            except ValueError:
                continue
            if math.isfinite(x) and math.isfinite(y):
                pts.append((x, y))
    return np.array(pts).reshape(-1, 2)


def learning_curves(
    out: Path, results: Sequence[JobResult], sets: Sequence[str], path: Path
) -> Path | None:
    """Training success rate (SB3's ``rollout/success_rate``) against env steps for the
    learners that log it (SeqGAIL on its generated paths, GAIL and the PPOs on rollouts)."""
    fig = Figure(figsize=(4.0 * len(sets), 3.4), layout="constrained")
    axes = fig.subplots(1, len(sets), squeeze=False)[0]
    colors = {m: f"C{i}" for i, m in enumerate(METHODS)}
    drawn = False
    for ax, s in zip(axes, sets, strict=True):
        labelled: set[str] = set()
        for r in sorted(results, key=lambda r: r.job):
            if r.job.set != s or r.job.seed is None:
                continue
            pts = _read_curve(
                r.job.dir(out) / "progress.csv", "time/total_timesteps", "rollout/success_rate"
            )
            if not len(pts):
                continue
            m = r.job.method
            ax.plot(
                *pts.T,
                color=colors[m],
                alpha=0.8,
                marker="." if len(pts) < 20 else None,
                label=None if m in labelled else m,
            )
            labelled.add(m)
            drawn = True
        ax.set_xlabel("env steps")
        ax.set_ylabel("training success rate")
        ax.set_title(TEST_SETS[s].title, fontsize="small")
        if labelled:
            ax.legend(fontsize="x-small")
    if not drawn:
        return None
    fig.savefig(path, dpi=110)
    return path


def highway_bars(results: Sequence[JobResult], sets: Sequence[str], path: Path) -> Path:
    """Per highway set, bars of the crash rate, the return and the agreement with the
    expert per method (mean over test seeds; error bars: std over training seeds)."""
    agg = aggregate(results)
    methods = _methods_in(results)
    keys = (
        ("crash_rate", "crash rate"),
        ("mean_return", "return"),
        ("agreement", "agreement with the expert"),
    )
    fig = Figure(figsize=(3.4 * len(keys) + 0.5, 3.4 * len(sets)), layout="constrained")
    axes = fig.subplots(len(sets), len(keys), squeeze=False)
    x = np.arange(len(methods))
    for i, s in enumerate(sets):
        for j, (key, label) in enumerate(keys):
            ax = axes[i, j]
            mean, std = _over_seeds(agg, s, methods, key)
            colors = ["tab:red" if m == "expert" else "tab:blue" for m in methods]
            ax.bar(x, mean, yerr=std, color=colors, alpha=0.8, capsize=3)
            ax.set_xticks(x, methods, rotation=45, ha="right", fontsize="small")
            ax.set_ylabel(label)
            if j == 1:
                ax.set_title(TEST_SETS[s].title, fontsize="small")
    fig.savefig(path, dpi=110)
    return path


def write_figures(
    out: Path, results: Sequence[JobResult], sets: Sequence[str], test_seeds: Sequence[int]
) -> list[Path]:
    """All figures under ``out/figures/``; returns the files written."""
    d = Path(out) / "figures"
    d.mkdir(parents=True, exist_ok=True)
    crowd = [s for s in sets if TEST_SETS[s].crowdnav]
    roads = [s for s in sets if not TEST_SETS[s].crowdnav]
    written = []
    if crowd:
        written += [
            error_bars(results, crowd, d / "distance_and_fc_error.png"),
            distance_vs_length(results, crowd, d / "distance_vs_expert_length.png"),
        ]
    for s in crowd:
        p = path_grid(out, results, s, test_seeds, d / f"paths_{s}.png")
        if p is not None:
            written.append(p)
    if crowd:
        curves = learning_curves(out, results, crowd, d / "learning_curves.png")
        if curves is not None:
            written.append(curves)
    if roads:
        written.append(highway_bars(results, roads, d / "highway.png"))
    return written
