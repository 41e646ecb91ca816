"""Learning curves: success and distance metric against the number of demonstrations, for
BC-LSTM (SeqGAIL's pre-training) and SeqGAIL, behind the safety layer, on validation
scenarios (never the test seeds).

The largest size is generated once into the benchmark's demonstration cache
(``seqgail_algo.benchmark.data``, resumable); each size N trains on its first N episodes
(training seeds 0..N-1, so the sets are nested). For each (N, training seed) BC-LSTM trains
once and SeqGAIL continues from it for ``--timesteps`` adversarial steps. One JSON line per
result goes to ``OUT/curve.jsonl`` (a rerun skips the rows it holds); the figure is
``OUT/learning_curve.png`` (mean and std over training seeds).

    python benchmarks/learning_curve.py [--set room] [--sizes 100 300 1000 3000] \\
        [--seeds 0 1 2] [--timesteps 20000] [--episodes 100] [--out results/learning_curve]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from matplotlib.figure import Figure
from seqgail_variants import evaluate, validation_runs

import crowdnav_env  # noqa: F401
from seqgail_algo import SeqGAIL
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.data import ensure_demos
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS

METRICS = (("success_rate", "success"), ("mean_distance_metric", "distance metric (m)"))


def draw(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    """Success and distance metric against N (log scale), one line per method."""
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    axes = fig.subplots(1, len(METRICS))
    for method in sorted({r["method"] for r in rows}):
        sizes = sorted({r["n_demos"] for r in rows if r["method"] == method})
        for ax, (key, label) in zip(axes, METRICS, strict=True):
            vals = [
                [r[key] for r in rows if r["method"] == method and r["n_demos"] == n] for n in sizes
            ]
            mean = [float(np.mean(v)) for v in vals]
            std = [float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for v in vals]
            ax.errorbar(sizes, mean, yerr=std, marker="o", capsize=3, label=method)
            ax.set_xscale("log")
            ax.set_xticks(sizes, [f"{n:,}" for n in sizes])
            ax.minorticks_off()
            ax.set_xlabel("demonstrations")
            ax.set_ylabel(label)
    axes[0].legend(fontsize="small")
    fig.suptitle(title, fontsize="medium")
    fig.savefig(path, dpi=110)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--set", default="room", choices=sorted(DEFAULT_SETS), help="benchmark set (CrowdNav)"
    )
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000, 3000])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    p.add_argument("--timesteps", type=int, default=20_000, help="SeqGAIL adversarial steps")
    p.add_argument("--episodes", type=int, default=100, help="validation scenarios")
    p.add_argument("--pretrain-epochs", type=int, default=100, help="MLE epochs (early-stopped)")
    p.add_argument("--workers", type=int, default=2, help="demonstration generation workers")
    p.add_argument("--out", type=Path, default=Path("results/learning_curve"))
    args = p.parse_args()
    if min(args.sizes) < 2:
        p.error("--sizes must be >= 2 (SeqGAIL holds out validation demonstrations)")
    th.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "curve.jsonl"
    done = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    have = {(r["set"], r["method"], r["n_demos"], r["seed"]) for r in done}
    tset = TEST_SETS[args.set]
    demos = ensure_demos(tset, Budget(demo_episodes=max(args.sizes)), workers=args.workers)
    env = gym.make(tset.env_id)
    seeds, expert = validation_runs(env, args.episodes)

    def emit(row: dict[str, Any]) -> None:
        print(json.dumps(row), flush=True)
        done.append(row)
        with log.open("a") as f:
            f.write(json.dumps(row) + "\n")

    with tempfile.TemporaryDirectory() as tmp:
        for n in sorted(args.sizes):
            for seed in args.seeds:
                key = {"set": args.set, "n_demos": n, "seed": seed}
                if all((args.set, m, n, seed) in have for m in ("bc-lstm", "seqgail")):
                    continue
                t0 = time.perf_counter()
                base = SeqGAIL(
                    "MlpLstmPolicy",
                    env,
                    demos,
                    max_demos=n,
                    pretrain_epochs=args.pretrain_epochs,
                    seed=seed,
                ).learn(0)
                row = key | {"method": "bc-lstm", "train_s": round(time.perf_counter() - t0, 1)}
                if (args.set, "bc-lstm", n, seed) not in have:
                    emit(row | evaluate(base, env, seeds, expert))
                path = Path(tmp) / f"pretrained_{n}_{seed}.zip"
                base.save(path)
                model = SeqGAIL.load(path, env=env, demonstrations=demos, device="cpu")
                t0 = time.perf_counter()
                model.learn(args.timesteps)
                row = key | {"method": "seqgail", "train_s": round(time.perf_counter() - t0, 1)}
                emit(row | evaluate(model, env, seeds, expert))
    rows = [r for r in done if r["set"] == args.set and r["n_demos"] in args.sizes]
    figure = args.out / "learning_curve.png"
    n_seeds = len({r["seed"] for r in rows})
    title = f"{tset.title}: {args.episodes} validation scenarios, behind the layer"
    draw(rows, figure, f"{title}, {n_seeds} training seed{'s' * (n_seeds > 1)}")
    print(f"wrote {log} and {figure}")


if __name__ == "__main__":
    main()
