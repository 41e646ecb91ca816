"""On which side of each person the paths pass, against the human's label (upo-human).

For every test image of the chosen ``upo-human`` folds and every person the label passes
(its nearest point to the person lies inside the path, not at an end, within ``--near``
metres), the script finds on which side of the person the label goes and whether it crosses
in front of the person (along their heading) or behind. It then plays the straight line,
the authors' FCN and our RRT* expert with the fold's IRL weights (fitted on the fold's
training labels, as the benchmark's ``rrtstar-irl`` row) and prints, per row, how often it
passes a person on the other side than the label, and its mean distance metric on the
images where every side agrees and where one does not.

    python benchmarks/upo_passing_sides.py                 # all 145 images, about 5 min
    python benchmarks/upo_passing_sides.py --max-test 10   # 10 images per fold
    python benchmarks/upo_passing_sides.py --paths results/upo-human/paths.json  # a run's rows
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import torch

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.scenarios.upo import scenario_headings
from seqgail_algo.benchmark import upo_rows
from seqgail_algo.benchmark.upo import Scene, human_folds, make_upo_env, reset_to, score_path
from seqgail_algo.benchmark.upo_run import score_rows, test_images


def densify(path: np.ndarray, step: float = 0.02) -> np.ndarray:
    """The polyline resampled every ``step`` m along its length (its ends kept)."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    if arc[-1] <= 0.0:
        return path[:1]
    s = np.linspace(0.0, arc[-1], max(2, int(np.ceil(arc[-1] / step)) + 1))
    return np.stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])], axis=1)


def passing(path: np.ndarray, person: np.ndarray, heading: float) -> tuple[float, int, int, bool]:
    """(distance, side, front, interior) of ``path`` passing ``person``: its nearest distance;
    side +1 when the person is on the path's left, -1 on its right; front +1 when the
    nearest point lies ahead of the person along ``heading``, else -1; interior is False when
    the nearest point is one of the path's ends (the path does not pass the person)."""
    p = densify(path)
    d = np.linalg.norm(p - person, axis=1)
    j = int(np.argmin(d))
    if len(p) < 3 or j in (0, len(p) - 1):
        return float(d[j]), 0, 0, False
    t = p[j + 1] - p[j - 1]
    r = person - p[j]
    side = 1 if t[0] * r[1] - t[1] * r[0] > 0 else -1
    front = 1 if np.dot(p[j] - person, [np.cos(heading), np.sin(heading)]) > 0 else -1
    return float(d[j]), side, front, True


def played_rows(fold: Any) -> list[upo_rows.Row]:
    """The straight line, the authors' FCN and RRT* with the fold's IRL weights."""
    irl, _ = upo_rows.irl_weights(fold)
    return [
        upo_rows.Row("straight line", upo_rows.straight),
        upo_rows.fcn_row(fold.network),
        upo_rows.expert_row("RRT* (IRL weights)", weights=irl),
    ]


def fold_paths(saved: dict[str, Any], fold_name: str) -> dict[tuple[str, Any], Any]:
    """A run's paths.json entries of one fold (``fold|row|set/file``), keyed as
    :func:`~seqgail_algo.benchmark.upo_run.score_rows` keys its paths: ``(row, (set, file))``."""
    out: dict[tuple[str, Any], Any] = {}
    for key, path in saved.items():
        fold, row, image = key.split("|")
        if fold == fold_name:
            out[(row, tuple(image.split("/", 1)))] = path
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folds", type=int, nargs="+", default=[1, 2, 3], choices=[1, 2, 3])
    ap.add_argument("--max-test", type=int, default=None, help="test images per fold")
    ap.add_argument("--near", type=float, default=1.5, help="a person the label passes (m)")
    ap.add_argument(
        "--paths",
        default=None,
        help="a finished upo-benchmark run's paths.json: score its upo-human paths (the "
        "first training seed's) instead of playing the three rows",
    )
    args = ap.parse_args()
    saved = None if args.paths is None else json.loads(Path(args.paths).read_text())
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    people = []  # (row, image, person, same side as the label, crosses in front)
    scores: dict[tuple[str, tuple[str, str]], float] = {}
    label_passes = []  # (front, side) per person the label passes
    for fold in human_folds():
        if fold.index not in args.folds:
            continue
        images = test_images(fold, args.max_test)
        if saved is None:
            _, found = score_rows(played_rows(fold), fold, images, None)
        else:
            found = fold_paths(saved, fold.name)
        by_image: dict[tuple[str, str], list[tuple[str, np.ndarray]]] = defaultdict(list)
        for (name, image), path in found.items():
            by_image[image].append((name, np.asarray(path)))
        pool = fold.test[0][0]
        env = make_upo_env(pool)
        for image in images:
            reset_to(env, pool, image)
            scene = Scene.of(env, image)
            headings = scenario_headings(unwrapped_crowdnav(env).scenario)
            passed = []
            for k, person in enumerate(scene.people):
                d, side, front, inside = passing(scene.label, person, float(headings[k]))
                if inside and d <= args.near:
                    passed.append((k, side))
                    label_passes.append((front, side))
            for name, path in by_image[image]:
                scores[(name, image)] = score_path(path, scene)["mu"]
                for k, side in passed:
                    _, s, front, _ = passing(path, scene.people[k], float(headings[k]))
                    people.append((name, image, k, s == side, front > 0))
        env.close()
        print(f"fold {fold.index}: {len(images)} images, {time.perf_counter() - t0:.0f} s")
    lp = np.array(label_passes).reshape(-1, 2)
    n_images = len({image for _, image in scores})
    print(f"\n{n_images} images; the label passes {len(lp)} people within {args.near} m")
    if len(lp):
        print(
            f"  it crosses in front of {np.mean(lp[:, 0] > 0):.0%} of them and passes "
            f"{np.mean(lp[:, 1] < 0):.0%} with the person on its right"
        )
    print(
        "\n| row | people passed on the other side | crossed in front | mu, all sides agree | "
        "mu, a side differs | images with a side differing |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for name in dict.fromkeys(r for r, _ in scores):
        mine = [p for p in people if p[0] == name]
        wrong = {p[1] for p in mine if not p[3]}
        agree = [v for (r, im), v in scores.items() if r == name and im not in wrong]
        differ = [v for (r, im), v in scores.items() if r == name and im in wrong]
        share = np.mean([not p[3] for p in mine]) if mine else float("nan")
        in_front = np.mean([p[4] for p in mine]) if mine else float("nan")

        def fmt(v: list[float]) -> str:
            if not v:
                return "-"
            se = np.std(v, ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
            return f"{np.mean(v):.3f} ± {se:.3f} (n={len(v)})"

        cells = [f"{share:.0%}", f"{in_front:.0%}", fmt(agree), fmt(differ), str(len(wrong))]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
