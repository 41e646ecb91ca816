"""The UPO benchmark's report.md and its figure (input, label, FCN path, SeqGAIL path)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from seqgail_algo.benchmark.upo import METRICS, folds, mean_se


def machine() -> str:
    """One line on the machine (CPU count, Python, torch and its threads)."""
    import os
    import platform

    import torch as th

    threads = th.get_num_threads()
    return (
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, torch {th.__version__} "
        f"({threads} thread{'s' if threads != 1 else ''})"
    )


def _cell(values: Sequence[float], decimals: int) -> str:
    m, se = mean_se(values)
    if np.isnan(m):
        return "-"
    return f"{m:.{decimals}f}" if np.isnan(se) else f"{m:.{decimals}f} ± {se:.{decimals}f}"


def _row_order(results: Sequence[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(r["row"] for r in results))


def metric_table(results: Sequence[dict[str, Any]]) -> list[str]:
    """A markdown table: one line per row, mean ± SE over its (image, seed) results."""
    head = "| row | n | " + " | ".join(h for _, h, _ in METRICS) + " |"
    lines = [head, "|---|---:|" + "---:|" * len(METRICS)]
    for name in _row_order(results):
        mine = [r for r in results if r["row"] == name]
        cells = [_cell([float(r[k]) for r in mine], d) for k, _, d in METRICS]
        lines.append(f"| {name} | {len(mine)} | " + " | ".join(cells) + " |")
    return lines


def seed_spread(results: Sequence[dict[str, Any]]) -> list[str]:
    """For the learned rows with several seeds: each seed's mean mu."""
    lines = []
    for name in _row_order(results):
        seeds = sorted({r["seed"] for r in results if r["row"] == name and r["seed"] is not None})
        if len(seeds) < 2:
            continue
        means = [
            np.mean([r["mu"] for r in results if r["row"] == name and r["seed"] == s])
            for s in seeds
        ]
        lines.append(
            f"- {name}: mean mu per seed "
            + ", ".join(f"{s}: {m:.3f}" for s, m in zip(seeds, means, strict=True))
        )
    return lines


def paired_against(
    results: Sequence[dict[str, Any]], row: str, other: str, key: str
) -> tuple[float, float, int]:
    """Mean and SE of ``row - other`` on ``key`` over the images both scored (a row's seeds
    averaged per image first)."""

    def per_image(name: str) -> dict[tuple[str, str], float]:
        acc: dict[tuple[str, str], list[float]] = {}
        for r in results:
            if r["row"] == name:
                acc.setdefault((r["set"], r["file"]), []).append(float(r[key]))
        return {k: float(np.mean(v)) for k, v in acc.items()}

    a, b = per_image(row), per_image(other)
    common = sorted(set(a) & set(b))
    m, se = mean_se([a[k] - b[k] for k in common])
    return m, se, len(common)


def _comparisons(results: Sequence[dict[str, Any]], bench: str) -> list[str]:
    """Paired differences of the learned rows against the authors' FCN (and the RRT*)."""
    rows = _row_order(results)
    from seqgail_algo.benchmark.upo_rows import FCN_ROW

    fcn = FCN_ROW if FCN_ROW in rows else None
    lines = []
    irl = "RRT* (IRL weights)"
    for name in (
        r for r in rows if r.startswith(("SeqGAIL", "BC", "RRT* (IRL", "FCN-RRT*", "FCN (ours"))
    ):
        # the IRL-weighted planners also against the IRL-weighted RRT* alone
        against = (fcn, "RRT* (default weights)", *([irl] if "IRL" in name else []))
        for other in [o for o in against if o in rows and o != name]:
            for key in ("mu", "f1_error"):
                parts = []
                for fold in folds(bench):
                    sub = [r for r in results if r["fold"] == fold.index]
                    if any(r["row"] == name for r in sub):
                        m, se, _ = paired_against(sub, name, other, key)
                        parts.append(f"fold {fold.index}: {m:+.3f} ± {se:.3f}")
                m, se, n = paired_against(results, name, other, key)
                lines.append(
                    f"| {name} - {other} | {key} | {m:+.3f} ± {se:.3f} (n={n}) | "
                    + "; ".join(parts)
                    + " |"
                )
    if not lines:
        return []
    return ["| difference | metric | overall | per fold |", "|---|---|---|---|", *lines]


def read_results(out: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A run's results.csv (typed again) and paths.json, its FCN rows under one name."""
    import csv
    import json

    from seqgail_algo.benchmark.upo_rows import FCN_ROW

    rows: list[dict[str, Any]] = []
    with open(out / "results.csv", newline="") as f:
        for r in csv.DictReader(f):
            typed: dict[str, Any] = dict(r)
            for k in ("mu", "f1_error", "weighted_error", "length", "seconds"):
                typed[k] = float(r[k])
            typed["success"] = r["success"] == "True"
            typed["fold"] = int(r["fold"])
            typed["seed"] = int(r["seed"]) if r["seed"] not in ("", "None") else None
            typed["row"] = FCN_ROW if r["row"].startswith(FCN_ROW[:-1]) else r["row"]
            rows.append(typed)
    paths = json.loads((out / "paths.json").read_text())
    renamed = {}
    for k, v in paths.items():
        fold, row, image = k.split("|")
        renamed[f"{fold}|{FCN_ROW if row.startswith(FCN_ROW[:-1]) else row}|{image}"] = v
    return rows, renamed


def write_report(
    run: Any,
    results: list[dict[str, Any]],
    paths: dict[str, Any],
    out: Path,
    seconds: float,
    machine_line: str | None = None,
) -> None:
    """report.md (and fig_paths.png) of a finished run; ``machine_line``: the machine the run
    had (None: this process's, :func:`machine`)."""
    lines = [
        "# UPO benchmark",
        "",
        f"Command: `{run.command}`" if run.command else "",
        f"Machine: {machine_line or machine()}. Wall time: {seconds:.0f} s.",
        f"Training seeds: {list(run.seeds)}; test images per fold: {run.max_test or 'all'}; "
        f"budget: seqgail_timesteps={run.budget.seqgail_timesteps}, "
        f"seqgail settings {run.budget.learner_settings('seqgail')}"
        + (
            f", scan_fcn settings {run.budget.learner_settings('scan_fcn')}."
            if run.budget.learner_settings("scan_fcn")
            else "."
        ),
        "The learners' env options: "
        + (
            ", ".join(f"{k}={v}" for k, v in sorted(run.learner_env.items()))
            + " (the candidate slots)."
            if run.learner_env
            else "none (the flat observation)."
        ),
        "",
        "Metrics (mean ± SE over test images; learned rows over images x seeds): mu, the "
        "thesis's distance metric to the label (m); f1 error, |F1(path) - F1(label)|; weighted "
        "error, |w.F(path) - w.F(label)| at the default weights; success, the path reaches the "
        "goal and the robot's disc touches no laser point and no person; s / path, wall time.",
    ]
    for bench in run.sets:
        mine = [r for r in results if r["benchmark"] == bench]
        if not mine:
            continue
        lines += ["", f"## {bench}", "", "### Overall", "", *metric_table(mine)]
        lines += ["", *seed_spread(mine)]
        comp = _comparisons(mine, bench)
        if comp:
            lines += [
                "",
                "### Paired differences (negative: the first row is closer to the label)",
                "",
                *comp,
            ]
        for fold in folds(bench):
            sub = [r for r in mine if r["fold"] == fold.index]
            if sub:
                lines += [
                    "",
                    f"### {fold.name} (train {len(fold.train)}, test {len(fold.test)} images; "
                    f"the authors' network {fold.network})",
                    "",
                    *metric_table(sub),
                ]
    if run.notes:
        lines += ["", "## Log", "", *(f"- {n}" for n in run.notes)]
    if _figure(results, paths, out / "fig_paths.png"):
        lines += ["", "## Paths", "", "![input, label, FCN and SeqGAIL paths](fig_paths.png)"]
    (out / "report.md").write_text("\n".join(lines) + "\n")


#: The rows the figure draws, with their colours (the label is green).
_FIGURE_ROWS = {
    "FCN (authors)": "tab:orange",
    "FCN (ours, trained on the fold)": "tab:red",
    "SeqGAIL": "tab:cyan",
    "SeqGAIL+plan": "magenta",
    "SeqGAIL+plan-rrt (IRL weights)": "tab:blue",
}


def _figure(
    results: Sequence[dict[str, Any]], paths: dict[str, Any], file: Path, n: int = 4
) -> bool:
    """Fig. 4.1 of the thesis, redrawn: for ``n`` test scenes, the input with the label, the
    FCN's path and SeqGAIL's. False when there is nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crowdnav_env.scenarios import upo, upo_labels

    keys = sorted({(k.split("|")[0], k.split("|")[2]) for k in paths})
    if not keys:
        return False
    picked = [keys[i] for i in np.linspace(0, len(keys) - 1, min(n, len(keys))).round().astype(int)]
    fig, axes = plt.subplots(1, len(picked), figsize=(3.2 * len(picked), 3.7), squeeze=False)
    for ax, (fold, image) in zip(axes[0], picked, strict=False):
        s, f = image.split("/")
        ax.imshow(
            upo.read_image(upo_labels.image_path(s, f)),
            cmap="gray",
            extent=(-5, 5, -5, 5),
            origin="upper",
        )
        lab = upo_labels.label_polyline(s, f)
        ax.plot(lab[:, 0], lab[:, 1], color="lime", lw=2, label="label")
        for k, v in paths.items():
            kf, row, ki = k.split("|")
            if kf == fold and ki == image and row in _FIGURE_ROWS:
                p = np.asarray(v)
                ax.plot(p[:, 0], p[:, 1], lw=1.5, color=_FIGURE_ROWS[row], label=row)
        ax.set_title(f"{fold}\n{f[:22]}", fontsize=7)
        ax.set_xticks([]), ax.set_yticks([])
    axes[0][0].legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
    return True
