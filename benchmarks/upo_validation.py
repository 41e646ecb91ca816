"""Nested validation on upo-human: trained on one human set, scored on another.

Each ordered pair ``A:B`` of human sets is the validation of the test fold of the third set,
which it never reads; ``--within K`` splits test fold K's own training images instead (a
third scored, by scene number), so that about as many labels are trained on as in the fold.
Two comparisons:

- ``--compare observation``: a BC-LSTM (the ``quick`` pre-training) trained on set A's labels
  with the flat observation and with the candidate slots (``upo_rows.CANDIDATE_SLOTS``), each
  acting through ``+plan`` (the planner's defaults) on set B; also its greedy path.
- ``--compare front-sigma``: the RRT* expert with weights fitted by IRL on set A's labels (as
  the ``rrtstar-irl`` row), for each proxemics shape ``FeatureParams(front_sigma=v)``, on
  set B.

Prints mean mu, success and the paired difference to the first variant of the same kind
(greedy, +plan, RRT*), per pair.

    python benchmarks/upo_validation.py --compare observation --pairs 2:3 3:2
    python benchmarks/upo_validation.py --compare front-sigma --values 1.2 2.0 --pairs 2:3
    python benchmarks/upo_validation.py --compare observation --within 1 2 3
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import torch

from crowdnav_env.features import FeatureParams
from crowdnav_env.scenarios import upo as upo_scenes
from seqgail_algo.benchmark import upo_rows
from seqgail_algo.benchmark.budget import PRESETS
from seqgail_algo.benchmark.trainers import PRETRAINING_SETTINGS
from seqgail_algo.benchmark.upo import UpoFold, make_upo_env
from seqgail_algo.benchmark.upo_run import score_rows
from seqgail_algo.seqgail.seqgail import SeqGAIL


def inner_fold(train: str, test: str) -> UpoFold:
    """The fold trained on human set ``train`` and scored on human set ``test``."""
    return UpoFold(
        "upo-human",
        0,
        upo_scenes.pool_images(f"human_set{train}"),
        upo_scenes.pool_images(f"human_set{test}"),
        f"human_set{test}",
    )


def within_fold(k: int, share: float = 1 / 3, seed: int = 0) -> UpoFold:
    """Test fold ``k``'s training images split in two: about ``share`` of them scored, the
    rest trained on, grouped by scene number (``sc<N>-...``: a scene number driven on several
    days stays on one side). The fold's test set is never read."""
    from seqgail_algo.benchmark.upo import human_folds

    outer = human_folds()[k - 1]
    scene = [name.split("-")[0] for _, name in outer.train]
    groups = sorted(set(scene))
    rng = np.random.default_rng(seed)
    held = set(rng.permutation(groups)[: max(1, round(len(groups) * share))].tolist())
    train = tuple(i for i, g in zip(outer.train, scene, strict=True) if g not in held)
    val = tuple(i for i, g in zip(outer.train, scene, strict=True) if g in held)
    return UpoFold("upo-human", 0, train, val, outer.network)


def observation_variants(fold: UpoFold, seed: int) -> list[upo_rows.Row]:
    """BC-LSTM with the flat observation and with the candidate slots, greedy and +plan."""
    given = PRESETS["quick"]["budget"].learner_settings("seqgail")
    pre = {k: v for k, v in given.items() if k in PRETRAINING_SETTINGS}
    demos = upo_rows.fold_demonstrations(fold)
    rows = []
    for name, options in (("flat", {}), ("slots", dict(upo_rows.CANDIDATE_SLOTS))):
        env = make_upo_env(fold.pool, **options)
        model = SeqGAIL("MlpLstmPolicy", env, demonstrations=demos, seed=seed, device="cpu", **pre)
        model.learn(0)
        env.close()
        rows.append(upo_rows.policy_row(f"greedy | {name}", model, env_options=options))
        rows.append(upo_rows.policy_row(f"+plan | {name}", model, planner={}, env_options=options))
    return rows


def front_sigma_variants(fold: UpoFold, values: list[float]) -> list[upo_rows.Row]:
    """RRT* with IRL weights fitted under each proxemics shape ``front_sigma``."""
    rows = []
    for v in values:
        params = FeatureParams(front_sigma=v)
        weights, _ = upo_rows.irl_weights(fold, params=params)
        name = f"RRT* (IRL) | front_sigma {v:g}, weights {np.round(weights, 3).tolist()}"
        rows.append(upo_rows.expert_row(name, weights=weights, params=params))
    return rows


def score(rows: list[upo_rows.Row], fold: UpoFold) -> dict[str, dict[str, list[float]]]:
    """mu and success of every row on every image of the fold's test side."""
    results, _ = score_rows(rows, fold, list(fold.test), None)
    out: dict[str, dict[str, list[float]]] = {r.name: {"mu": [], "success": []} for r in rows}
    for r in results:
        out[r["row"]]["mu"].append(r["mu"])
        out[r["row"]]["success"].append(float(r["success"]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--compare", choices=["observation", "front-sigma"], required=True)
    ap.add_argument("--pairs", nargs="+", default=["2:3", "3:2", "1:2", "1:3", "2:1", "3:1"])
    ap.add_argument(
        "--within",
        type=int,
        nargs="+",
        choices=[1, 2, 3],
        help="instead of --pairs: for these test folds, a third of each fold's own training "
        "images (by scene number) scored, the rest trained on",
    )
    ap.add_argument("--values", type=float, nargs="+", default=[1.2, 2.0, 2.5, 3.0])
    ap.add_argument("--seed", type=int, default=0, help="the BC-LSTM's training seed")
    args = ap.parse_args()
    torch.set_num_threads(1)
    make: Callable[[UpoFold], list[upo_rows.Row]]
    if args.compare == "observation":
        make = lambda fold: observation_variants(fold, args.seed)  # noqa: E731
    else:
        make = lambda fold: front_sigma_variants(fold, args.values)  # noqa: E731
    folds: list[tuple[str, UpoFold]] = []
    if args.within:
        folds = [
            (f"test fold {k}, within its training images", within_fold(k)) for k in args.within
        ]
    for pair in [] if args.within else args.pairs:
        a, _, b = pair.partition(":")
        if {a, b} - {"1", "2", "3"} or a == b:
            raise SystemExit(f"a pair is two different human sets, A:B of 1-3; got {pair!r}")
        folds.append((f"set {a} -> set {b}", inner_fold(a, b)))
    for title, fold in folds:
        t0 = time.perf_counter()
        scores = score(make(fold), fold)
        seconds = time.perf_counter() - t0
        print(f"\n{title} ({len(fold.train)} trained on, {len(fold.test)} scored, {seconds:.0f} s)")
        firsts: dict[str, np.ndarray] = {}
        for name, s in scores.items():
            mu = np.array(s["mu"])
            first = firsts.setdefault(name.split(" | ")[0], mu)
            d = mu - first
            se = d.std(ddof=1) / np.sqrt(len(d))
            print(
                f"  {name:60s} mu {mu.mean():.3f}  success {np.mean(s['success']):.2f}  "
                f"vs the first of its kind {d.mean():+.3f} ± {se:.3f}"
            )


if __name__ == "__main__":
    main()
