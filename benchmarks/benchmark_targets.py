"""SeqGAIL against the targets of a finished benchmark run (its ``metrics.csv``).

Prints, per test set:

- SeqGAIL minus BC-LSTM (same data, same input; plain and behind the layer): the distance
  metric and success, as the mean over training seeds of the per-seed differences (SeqGAIL
  continues from BC-LSTM's pre-training of the same seed, so the seeds pair) +- the standard
  error, and whether the gap exceeds twice it;
- the learners without a planner inside ranked by distance metric and feature-count error;
- SeqGAIL behind the layer against the expert: success ratio, distance metric over the
  expert's noise floor (``expert-other-seed``), planning time per path;
- the distance metric of the longest quarter of scenarios (by the expert's path length) over
  the shortest quarter's.

    python benchmarks/benchmark_targets.py --bench results/full
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

#: The learners without a planner inside (at test time).
LEARNERS = ("bc", "bc-lstm", "dagger", "seqgail", "gail", "maskable-ppo", "ppo", "fcn")


def load(path: Path) -> dict[tuple[str, str], dict[int, list[dict[str, float]]]]:
    """(method, set) -> training seed (-1: none) -> per-episode rows."""
    out: dict[tuple[str, str], dict[int, list[dict[str, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    with path.open() as f:
        for row in csv.DictReader(f):
            seed = int(row["train_seed"]) if row["train_seed"] else -1
            vals = {}
            for k in ("success", "distance_metric", "feature_count_error", "wall_time_s"):
                vals[k] = float(row[k] == "True") if k == "success" else float(row[k] or "nan")
            vals["expert_path_length"] = float(row["expert_path_length"] or "nan")
            out[(row["method"], row["set"])][seed].append(vals)
    return out


def seed_means(runs: dict[int, list[dict[str, float]]], key: str) -> dict[int, float]:
    return {s: float(np.nanmean([r[key] for r in rows])) for s, rows in runs.items()}


def paired(a: dict[int, float], b: dict[int, float]) -> tuple[float, float, int]:
    """Mean and standard error over the shared seeds of a - b, and their number."""
    seeds = sorted(set(a) & set(b))
    d = np.array([a[s] - b[s] for s in seeds])
    se = float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")
    return float(d.mean()), se, len(d)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bench", type=Path, default=Path("results/full"), help="benchmark folder")
    args = p.parse_args()
    data = load(args.bench / "metrics.csv")
    sets = sorted({s for _, s in data}, key=["open", "room", "dense", "corridor"].index)
    for s in sets:
        print(f"== {s}")
        for suffix in ("", "+shield"):
            a, b = data.get((f"seqgail{suffix}", s)), data.get((f"bc-lstm{suffix}", s))
            if not a or not b:
                continue
            for key, better in (("distance_metric", -1), ("success", 1)):
                diff, se, n = paired(seed_means(a, key), seed_means(b, key))
                verdict = (
                    "better"
                    if better * diff > 2 * se
                    else "worse"
                    if -better * diff > 2 * se
                    else "="
                )
                print(
                    f"  seqgail{suffix} - bc-lstm{suffix} {key}: {diff:+.3f} +- {se:.3f} "
                    f"({n} seeds; {verdict} beyond 2 SE)"
                )
        for suffix in ("", "+shield"):
            for key in ("distance_metric", "feature_count_error"):
                ranked = sorted(
                    (float(np.mean(list(seed_means(data[(m + suffix, s)], key).values()))), m)
                    for m in LEARNERS
                    if (m + suffix, s) in data
                )
                text = ", ".join(f"{m} {v:.3f}" for v, m in ranked)
                print(f"  rank {key}{suffix}: {text}")
        exp, floor = data.get(("expert", s)), data.get(("expert-other-seed", s))
        sg = data.get(("seqgail+shield", s))
        if exp and sg:
            e_succ = np.mean([r["success"] for r in exp[-1]])
            g_succ = np.mean(list(seed_means(sg, "success").values()))
            g_dist = np.mean(list(seed_means(sg, "distance_metric").values()))
            line = f"  seqgail+shield success {g_succ:.3f} = {g_succ / e_succ:.3f} x expert's"
            if floor:
                f_dist = np.mean([r["distance_metric"] for r in floor[-1]])
                line += f"; distance {g_dist:.3f} = {g_dist / f_dist:.2f} x the noise floor"
            print(line)
            e_ms = 1e3 * np.mean([r["wall_time_s"] for r in exp[-1]])
            for m in ("seqgail", "seqgail+shield"):
                if (m, s) in data:
                    ms = 1e3 * np.mean(list(seed_means(data[(m, s)], "wall_time_s").values()))
                    print(f"  {m} {ms:.0f} ms per path, expert {e_ms:.0f} ms: {e_ms / ms:.1f}x")
        for m in ("seqgail", "seqgail+shield"):
            if (m, s) not in data:
                continue
            ratios = []
            for rows in data[(m, s)].values():
                lengths = np.array([r["expert_path_length"] for r in rows])
                dist = np.array([r["distance_metric"] for r in rows])
                lo, hi = np.nanquantile(lengths, [0.25, 0.75])
                ratios.append(np.nanmean(dist[lengths >= hi]) / np.nanmean(dist[lengths <= lo]))
            print(f"  {m} longest / shortest quarter distance: {np.mean(ratios):.2f}")


if __name__ == "__main__":
    main()
