"""The benchmark's report: per-set tables (mean ± std over training seeds), budgets,
machine and timings (``report.md``), and one csv row per method/set/seed/episode."""

from __future__ import annotations

import csv
import math
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crowdnav_env.evaluation import summarize_comparison
from seqgail_algo.benchmark.budget import Budget, flat_items
from seqgail_algo.benchmark.highway import HIGHWAY_COLUMNS, summarize_highway
from seqgail_algo.benchmark.jobs import Job, read_metrics
from seqgail_algo.benchmark.methods import METHODS, TRAINERS
from seqgail_algo.benchmark.sets import TEST_SETS

#: Table columns: (key of the per-seed summary, header, scale, decimals).
COLUMNS: tuple[tuple[str, str, float, int], ...] = (
    ("success_rate", "success", 1.0, 2),
    ("collision_rate", "collision", 1.0, 2),
    ("timeout_rate", "timeout", 1.0, 2),
    ("mean_time_to_goal", "time to goal (s)", 1.0, 1),
    ("mean_path_length", "path length (m)", 1.0, 1),
    ("mean_min_human_distance", "min dist. people (m)", 1.0, 2),
    ("mean_discomfort_frequency", "discomfort", 1.0, 3),
    ("mean_heading_change", "heading change (rad)", 1.0, 1),
    ("mean_distance_metric", "distance metric (m)", 1.0, 2),
    ("mean_f1_error", "f1 error", 1.0, 2),
    ("mean_feature_count_error", "feature-count error", 1.0, 2),
    ("mean_wall_time_s", "wall / path (ms)", 1000.0, 0),
)


@dataclass
class JobResult:
    """One finished job's rows and summary."""

    job: Job
    rows: list[dict[str, Any]]
    summary: dict[str, Any]


def load_results(out: Path, jobs: Sequence[Job], seeds: Sequence[int]) -> list[JobResult]:
    """The finished ``jobs``' rows on the test ``seeds`` (unfinished jobs are left out)."""
    wanted = set(int(s) for s in seeds)
    results = []
    for job in jobs:
        done = read_metrics(job, out)
        if done is None:
            continue
        rows = [r for r in done["rows"] if int(r["seed"]) in wanted]
        results.append(JobResult(job, rows, done["summary"]))
    return results


def columns_of(set_name: str) -> tuple[tuple[str, str, float, int], ...]:
    """The table columns of a set: CrowdNav's (:data:`COLUMNS`) or highway-env's."""
    return COLUMNS if TEST_SETS[set_name].crowdnav else HIGHWAY_COLUMNS


def aggregate(results: Sequence[JobResult]) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """(set, method) -> column -> per-training-seed values."""
    per: dict[tuple[str, str], dict[str, list[float]]] = {}
    for r in results:
        if not r.rows:
            continue
        crowdnav = TEST_SETS[r.job.set].crowdnav
        s = summarize_comparison(r.rows) if crowdnav else summarize_highway(r.rows)
        cell = per.setdefault((r.job.set, r.job.method), {})
        for key, *_ in columns_of(r.job.set):
            cell.setdefault(key, []).append(float(s[key]))
    return {k: {c: np.asarray(v) for c, v in cols.items()} for k, cols in per.items()}


def _cell(values: np.ndarray, scale: float, decimals: int) -> str:
    v = values[np.isfinite(values)] * scale
    if not len(v):
        return "-"
    if len(values) == 1:
        return f"{v[0]:.{decimals}f}"
    return f"{v.mean():.{decimals}f} ± {v.std(ddof=1) if len(v) > 1 else 0.0:.{decimals}f}"


def set_table(agg: dict[tuple[str, str], dict[str, np.ndarray]], set_name: str) -> str:
    """The markdown table of one set (methods in registry order)."""
    columns = columns_of(set_name)
    head = "| method | seeds | " + " | ".join(h for _, h, _, _ in columns) + " |"
    rule = "|---|---:|" + "---:|" * len(columns)
    lines = [head, rule]
    for name in METHODS:
        cols = agg.get((set_name, name))
        if cols is None:
            continue
        n = len(cols[columns[0][0]])
        seeds = str(n) if METHODS[name].learned else "-"
        cells = " | ".join(_cell(cols[k], sc, d) for k, _, sc, d in columns)
        lines.append(f"| {name} | {seeds} | {cells} |")
    return "\n".join(lines)


def length_table(results: Sequence[JobResult], set_name: str) -> str:
    """Distance metric on the shortest and the longest quarter of the set's scenarios (by
    the expert's path length), and their ratio: how a method degrades on long paths (the
    thesis's Fig. 4.5 weakness). Episodes of all training seeds are pooled. Empty for a set
    without paths to compare (``highway``)."""
    if not TEST_SETS[set_name].crowdnav:
        return ""
    by_method: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        if r.job.set == set_name:
            by_method.setdefault(r.job.method, []).extend(r.rows)
    lengths = {
        int(row["seed"]): float(row["expert_path_length"])
        for rows in by_method.values()
        for row in rows
    }
    if len(lengths) < 4:
        return ""
    lo, hi = np.quantile(list(lengths.values()), [0.25, 0.75])
    lines = [
        f"| method | distance metric, shortest quarter (expert path <= {lo:.1f} m) | "
        f"longest quarter (>= {hi:.1f} m) | longest / shortest |",
        "|---|---:|---:|---:|",
    ]
    for name in METHODS:
        rows = by_method.get(name)
        if not rows or name == "expert":
            continue
        short = [float(x["distance_metric"]) for x in rows if lengths[int(x["seed"])] <= lo]
        long = [float(x["distance_metric"]) for x in rows if lengths[int(x["seed"])] >= hi]
        a, b = float(np.mean(short)), float(np.mean(long))
        ratio = f"{b / a:.2f}" if a > 0 else "-"
        lines.append(f"| {name} | {a:.2f} | {b:.2f} | {ratio} |")
    return "\n".join(lines)


def rows_table(named_rows: dict[str, list[dict[str, Any]]]) -> str:
    """A markdown table of per-episode rows of named policies (means over the episodes)."""
    head = "| policy | episodes | " + " | ".join(h for _, h, _, _ in COLUMNS) + " |"
    lines = [head, "|---|---:|" + "---:|" * len(COLUMNS)]
    for name, rows in named_rows.items():
        s = summarize_comparison(rows)
        cells = " | ".join(_cell(np.array([float(s[k])]), sc, d) for k, _, sc, d in COLUMNS)
        lines.append(f"| {name} | {len(rows)} | {cells} |")
    return "\n".join(lines)


def shield_table(results: Sequence[JobResult], set_names: Sequence[str]) -> str:
    """Share of steps the safety layer changed, per ``+shield`` method and set (mean ± std
    over training seeds); empty when no shielded method ran."""
    per: dict[tuple[str, str], list[float]] = {}
    for r in results:
        stats = r.summary.get("shield")
        if stats and stats["steps"]:
            per.setdefault((r.job.method, r.job.set), []).append(stats["changed"] / stats["steps"])
    names = [m for m in METHODS if any((m, s) in per for s in set_names)]
    if not names:
        return ""
    lines = [
        "| method | " + " | ".join(TEST_SETS[s].title for s in set_names) + " |",
        "|---|" + "---:|" * len(set_names),
    ]
    for m in names:
        cells = [
            _cell(np.asarray(per[(m, s)]), 1.0, 3) if (m, s) in per else "-" for s in set_names
        ]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def budget_table(results: Sequence[JobResult], budget: Budget) -> str:
    """Per method: what it learns from, its budget, measured env steps and train time."""
    lines = [
        "| method | learns from | budget | env steps generated | MC completion steps "
        "| train time (s) | eval time per job (s) |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    by_method: dict[str, list[JobResult]] = {}
    for r in results:
        by_method.setdefault(r.job.method, []).append(r)
    for name, m in METHODS.items():
        rs = by_method.get(name)
        if not rs:
            continue
        if m.trainer is not None:
            learns = TRAINERS[m.trainer].learns_from
        elif m.needs is not None:
            learns = f"acts with {m.needs}'s model"
        else:
            learns = "nothing (planner / fixed rule)"
        keys = m.budget_keys()
        spent = ", ".join(f"{k}={v}" for k, v in flat_items(budget.subset(keys))) or "-"
        models = [r.summary.get("model") or {} for r in rs]
        trainer = TRAINERS[m.trainer] if m.trainer is not None else None
        steps = mc = train = "-"
        if trainer is not None:
            train = f"{np.mean([mi.get('train_wall_s', 0.0) for mi in models]):.1f}"
            steps = "offline"
            if trainer.online:
                steps = f"{np.mean([mi.get('env_steps', 0) for mi in models]):,.0f}"
                mc = f"{np.mean([mi.get('mc_steps', 0) for mi in models]):,.0f}"
        elif m.needs is not None:
            train = f"({m.needs}'s)"
        evals = [r.summary.get("eval_s", 0.0) for r in rs]
        lines.append(
            f"| {name} | {learns} | {spent} | {steps} | {mc} | {train} | {np.mean(evals):.1f} |"
        )
    return "\n".join(lines)


def sets_table(
    set_names: Sequence[str], seeds: Sequence[int], demo_episodes: int | None = None
) -> str:
    """The test sets, their scenario seeds and the demonstrations learners trained on (the
    shipped ones, or ``demo_episodes`` generated into the benchmark's cache)."""
    from seqgail_algo.benchmark.data import GENERATED_EPISODES, cached_id

    lines = [
        "| set | env id | test scenario seeds | demonstrations (training seeds) |",
        "|---|---|---|---|",
    ]
    for name in set_names:
        s = TEST_SETS[name]
        n = GENERATED_EPISODES if demo_episodes is None and not s.crowdnav else demo_episodes
        lines.append(
            f"| {s.title} (`{name}`) | {s.env_id} | {len(seeds)}: {seeds[0]}..{seeds[-1]} "
            + (
                f"| `{s.demos}` (shipped, 200) |"
                if n is None
                else f"| `{cached_id(s, n)}` ({n} of the `{s.expert}` expert, the cache) |"
            )
        )
    return "\n".join(lines)


def machine_info() -> dict[str, Any]:
    import os

    import stable_baselines3
    import torch

    return {
        "platform": platform.platform(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
    }


def _write_csv(path: Path, labelled: list[tuple[dict[str, Any], list[dict[str, Any]]]]) -> None:
    keys: list[str] = []
    for label, _rows in labelled:
        keys += [k for k in label if k not in keys]
    first = len(keys)
    for _, rows in labelled:
        for row in rows:
            keys += [k for k in row if k not in keys and k != "seed"]
    fields = [*keys[:first], "test_seed", *keys[first:]]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for label, rows in labelled:
            for row in rows:
                values = {k: ("" if v is None else v) for k, v in row.items() if k != "seed"}
                w.writerow({**label, "test_seed": row["seed"], **values})


def write_csv(path: Path, results: Sequence[JobResult]) -> None:
    """One row per method / set / training seed / test episode."""
    _write_csv(
        path,
        [
            (
                {
                    "method": r.job.method,
                    "set": r.job.set,
                    "train_seed": "" if r.job.seed is None else r.job.seed,
                },
                r.rows,
            )
            for r in results
        ],
    )


def write_rows_csv(path: Path, named_rows: dict[str, list[dict[str, Any]]]) -> None:
    """One row per named policy and test episode."""
    _write_csv(path, [({"policy": name}, rows) for name, rows in named_rows.items()])


def _intro(
    header: dict[str, Any],
    test_seeds: Sequence[int],
    train_seeds: Sequence[int],
    crowd: bool,
    roads: bool,
) -> list[str]:
    """The report's title, command line and what its numbers are."""
    return [
        "# CrowdNav benchmark",
        "",
        f"`{header.get('command', '')}` — {time.strftime('%Y-%m-%d %H:%M')}",
        "",
        f"Preset **{header.get('preset')}**: {len(test_seeds)} test scenarios per set, "
        f"training seeds {list(train_seeds)}. Learned methods: mean ± std (sample) of the "
        "per-seed means over the training seeds."
        + (
            " On the CrowdNav sets every method plays the same test scenarios as the RRT* "
            "expert, whose executed paths are the reference of the distance metric (m) and the "
            "feature-count errors. Time to goal is over successes; min distance over episodes "
            "with people; smoothness is the total heading change of the path."
            if crowd
            else ""
        )
        + (
            " On the highway set (highway-env) each method drives the test seeds: crash rate, "
            "mean speed (m/s), lane changes and return per episode, and its agreement with "
            "the IDM expert (the share of its own steps where it takes the expert's action)."
            if roads
            else ""
        )
        + (f" {header['ablation_scope']}" if header.get("ablation_scope") else ""),
        "",
    ]


def planner_table(results: Sequence[JobResult], set_names: Sequence[str]) -> str:
    """Per ``+plan`` method and set: its planning time per decision and per plan (ms) and
    the share of decisions that planned (mean over training seeds); empty without one."""
    per: dict[tuple[str, str], list[dict[str, float]]] = {}
    for r in results:
        stats = r.summary.get("planner")
        if stats and stats["decisions"]:
            per.setdefault((r.job.method, r.job.set), []).append(stats)
    names = [m for m in METHODS if any((m, s) in per for s in set_names)]
    if not names:
        return ""
    lines = [
        "| method | set | ms / decision | median ms / plan | plans / decision | vetoed / plan |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for m in names:
        for s in set_names:
            if (m, s) not in per:
                continue
            st = per[(m, s)]
            dec = float(np.mean([x["ms_per_decision"] for x in st]))
            med = float(np.mean([x["median_plan_ms"] for x in st]))
            share = float(np.mean([x["plans"] / x["decisions"] for x in st]))
            veto = float(np.mean([x["vetoed"] / max(x["plans"], 1) for x in st]))
            lines.append(f"| {m} | {s} | {dec:.1f} | {med:.1f} | {share:.2f} | {veto:.2f} |")
    return "\n".join(lines)


def _planner_section(planners: str) -> list[str]:
    """The planner's section ([] when no row plans)."""
    if not planners:
        return []
    return [
        "## The planner",
        "",
        "`METHOD+plan` rows sample candidate paths from METHOD's model on the people "
        "predicted at constant velocity from what the robot sees, execute the cheapest "
        "one's first moves behind the safety layer and replan (`seqgail_algo.planner`); "
        "`METHOD+plan-rrt` rows follow instead an RRT* (the expert's planner and cost) "
        "whose samples are drawn partly near the candidates. Their planning time (wall, one "
        "core, the machine's load included):",
        "",
        planners,
        "",
    ]


def _shield_section(shields: str, budget: Budget) -> list[str]:
    """The safety layer's section ([] when no row acts behind it)."""
    if not shields:
        return []
    return [
        "## The safety layer",
        "",
        f"`METHOD+shield` rows act with METHOD's model behind the safety layer "
        f"(`crowdnav_env.safety`, margin {budget.shield_margin:g} m, look-ahead "
        f"{budget.shield_lookahead} steps). Share of steps it changed:",
        "",
        shields,
        "",
    ]


def _long_paths_section(results: Sequence[JobResult], crowd: Sequence[str]) -> list[str]:
    """The distance metric on short against long expert paths, per CrowdNav set ([]: none)."""
    long_paths = [
        f"### {TEST_SETS[name].title}\n\n{length_table(results, name)}\n"
        for name in crowd
        if length_table(results, name)
    ]
    if not long_paths:
        return []
    return [
        "## Long paths",
        "",
        "The distance metric (m) on the quarter of each set's scenarios with the "
        "shortest expert paths against the quarter with the longest ones.",
        "",
        *long_paths,
    ]


def _budget_section(results: Sequence[JobResult], budget: Budget, roads: bool) -> list[str]:
    """What each learner trained on and for how long."""
    return [
        "## Budgets",
        "",
        "Demonstration learners train on the set's expert's dataset (its training seeds, in "
        "the dataset's env); PPO and MaskablePPO learn from the env reward in the same world. "
        "Env steps are the steps the learner generated (SeqGAIL's Monte-Carlo completions, "
        "on the crowd tape in CrowdNav and on env copies elsewhere, are counted apart); "
        "SeqGAIL continues from BC-LSTM's saved pre-training, so its train time is the "
        "adversarial part only."
        + (
            " Off CrowdNav, GAIL's generator is PPO (no action masks) and SeqGAIL has no "
            "feature-count objective (lambda = 1)."
            if roads
            else ""
        ),
        "",
        budget_table(results, budget),
        "",
    ]


def _machine_section(
    results: Sequence[JobResult], header: dict[str, Any], info: dict[str, Any]
) -> list[str]:
    """The machine (``info``: :func:`machine_info`), this run's wall time and the jobs'."""
    job_train = sum(r.summary.get("train_s", 0.0) for r in results)
    job_eval = sum(r.summary.get("eval_s", 0.0) for r in results)
    return [
        "## Machine and wall time",
        "",
        "| item | value |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in info.items()],
        f"| workers | {header.get('workers')} (1 torch thread each)"
        f"{', Ray tasks' if header.get('backend') == 'ray' else ''} |",
        f"| this run | {header.get('wall_s', math.nan):.0f} s wall, "
        f"{header.get('n_ran', 0)} jobs run, {header.get('n_skipped', 0)} skipped (finished) |",
        f"| all jobs' time (one worker) | train {job_train:.0f} s + eval {job_eval:.0f} s |",
        "",
    ]


def write_report(
    out: Path,
    results: Sequence[JobResult],
    set_names: Sequence[str],
    test_seeds: Sequence[int],
    train_seeds: Sequence[int],
    budget: Budget,
    header: dict[str, Any],
    figures: Sequence[Path] = (),
) -> str:
    """Write ``report.md`` and ``metrics.csv`` under ``out``; return the comparison tables."""
    out = Path(out)
    agg = aggregate(results)
    tables = []
    for name in set_names:
        tables.append(f"### {TEST_SETS[name].title}\n\n{set_table(agg, name)}")
    comparison = "\n\n".join(tables)
    shields = shield_table(results, set_names)
    info = machine_info()
    crowd = [n for n in set_names if TEST_SETS[n].crowdnav]
    roads = [n for n in set_names if not TEST_SETS[n].crowdnav]
    lines = [
        *_intro(header, test_seeds, train_seeds, bool(crowd), bool(roads)),
        "## Test sets",
        "",
        sets_table(set_names, list(test_seeds), budget.demo_episodes),
        "",
        "## Results",
        "",
        comparison,
        "",
        *_shield_section(shields, budget),
        *_planner_section(planner_table(results, set_names)),
        *_long_paths_section(results, crowd),
        *_budget_section(results, budget, bool(roads)),
        *_machine_section(results, header, info),
    ]
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figures]
        lines.append("")
    (out / "report.md").write_text("\n".join(lines))
    write_csv(out / "metrics.csv", results)
    return comparison
