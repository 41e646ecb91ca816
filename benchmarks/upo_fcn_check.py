"""The FCN authors' networks rebuilt in torch (seqgail_algo.fcn.upo) against their numbers.

Per human set: the authors' ``test_metrics.txt`` (loss, MAE, MSE) next to the rebuilt
network's on that set's 50 pairs, with the relative difference; then the RRT* network on
rrt_test_500 (no reference numbers) in both encodings. Also: the MSE of an all-zero map, the
forward time per image, and the path through each heat map (:func:`heatmap_path`): its time
and its mean distance to the label's path pixels. ``--ablations`` adds the human sets
with the other encodings, without the Theano kernel flip and with TensorFlow's 'same'
pooling (it pads no row or column on an even map where Theano's pads one on each side).

    python benchmarks/upo_fcn_check.py [--threads 1] [--batch 10] [--ablations]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

import numpy as np
import torch as th

from crowdnav_env.scenarios import upo
from seqgail_algo.fcn.keras_import import build_model, read_keras_h5
from seqgail_algo.fcn.upo import (
    BANDS,
    ROBOT_PX,
    TRAINED_ENCODING,
    UPO_DIR,
    Metrics,
    ScanSet,
    authors_metrics,
    heatmap_path,
    load_scan_set,
    load_upo_fcn,
    predict,
)

HUMAN_SETS = ("human_set1", "human_set2", "human_set3")


def timed_metrics(net: th.nn.Module, scans: ScanSet, batch: int) -> tuple[Metrics, float]:
    """The set's metrics, and the forward time per image (s), from one pass."""
    t0 = time.perf_counter()
    heat = predict(net, scans.inputs, batch)
    per_image = (time.perf_counter() - t0) / len(scans.inputs)
    diff = (heat - scans.targets[:, 0]).double()
    mse = float((diff**2).mean())
    return Metrics(mse, float(diff.abs().mean()), mse), per_image


def path_check(net: th.nn.Module, scans: ScanSet, batch: int) -> tuple[float, float]:
    """Mean time per image of :func:`heatmap_path` (s, compiled beforehand) and the mean
    distance (m) from the FCN path's pixels to the nearest pixel of the label's path."""
    heat = predict(net, scans.inputs, batch).numpy()
    heatmap_path(heat[0], ROBOT_PX, upo.goal_pixel(upo.read_image(scans.files[0])))  # compile
    seconds, distances = 0.0, []
    lo, hi = BANDS["path"]
    for k, f in enumerate(scans.files):
        t0 = time.perf_counter()
        path = heatmap_path(heat[k], ROBOT_PX, upo.goal_pixel(upo.read_image(f)))
        seconds += time.perf_counter() - t0
        label = upo.read_image(f.parent.parent / "labels" / f.name)
        ref = np.argwhere((label >= lo) & (label <= hi))
        d = np.sqrt(((path[:, None, :] - ref[None, :, :]) ** 2).sum(-1)).min(1)
        distances.append(d.mean() * 0.05)
    return seconds / len(scans.files), float(np.mean(distances))


def row(label: str, m: Metrics, ref: Metrics | None = None) -> str:
    cells = f"{label:<36} {m.loss:.7e} {m.mae:.7e} {m.mse:.7e}"
    if ref is not None:
        rel = [abs(a / b - 1) for a, b in ((m.loss, ref.loss), (m.mae, ref.mae), (m.mse, ref.mse))]
        cells += "   rel. diff " + " ".join(f"{r:.1e}" for r in rel)
    return cells


def human_sets(batch: int, ablations: bool) -> None:
    print(f"{'':<36} {'loss':<13} {'MAE':<13} {'MSE':<13}")
    for name in HUMAN_SETS:
        ref = authors_metrics(name)
        net = load_upo_fcn(name)
        scans = load_scan_set(name, TRAINED_ENCODING[name])
        m, per_image = timed_metrics(net, scans, batch)
        print(f"{name}:")
        print(row("  authors (test_metrics.txt)", ref))
        print(row(f"  rebuild, {TRAINED_ENCODING[name]!r} encoding", m, ref))
        zero = float((scans.targets**2).mean())
        print(f"  all-zero map MSE {zero:.5f}; forward {per_image * 1e3:.0f} ms/image")
        if ablations:
            for enc in ("six", "raw"):
                other, _ = timed_metrics(net, load_scan_set(name, enc), batch)
                print(row(f"  rebuild, {enc!r} encoding", other, ref))
            kfile = read_keras_h5(UPO_DIR / "models" / name / "my_model.h5")
            unflipped, _ = timed_metrics(build_model(kfile, flip_kernels=False), scans, batch)
            print(row("  rebuild, kernels not flipped", unflipped, ref))
            tf_pool = build_model(dataclasses.replace(kfile, backend="tensorflow"), True)
            tf_m, _ = timed_metrics(tf_pool, scans, batch)
            print(row("  rebuild, TensorFlow 'same' pooling", tf_m, ref))
        seconds, dist = path_check(net, scans, batch)
        print(f"  heat-map path: {seconds * 1e3:.1f} ms/image, {dist:.3f} m to the label's path")


def rrt(batch: int) -> None:
    net = load_upo_fcn("rrt_paths")
    print("\nrrt_paths on rrt_test_500 (500 pairs; no reference numbers):")
    for enc in ("six", "four"):
        scans = load_scan_set("rrt_test_500", enc)
        m, per_image = timed_metrics(net, scans, batch)
        print(row(f"  {enc!r} encoding", m) + f"   forward {per_image * 1e3:.0f} ms/image")
    print(f"  all-zero map MSE {float((scans.targets**2).mean()):.5f}")
    seconds, dist = path_check(net, load_scan_set("rrt_test_500", "six"), batch)
    print(f"  heat-map path ('six'): {seconds * 1e3:.1f} ms/image, {dist:.3f} m to the label's")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--batch", type=int, default=10, help="images per forward pass")
    p.add_argument("--ablations", action="store_true", help="other encodings, no flip, TF pooling")
    args = p.parse_args()
    th.set_num_threads(args.threads)
    print(
        f"machine: {platform.machine()}, {platform.python_version()}, torch {th.__version__}, "
        f"{args.threads} thread(s), batch {args.batch}\n"
    )
    human_sets(args.batch, args.ablations)
    rrt(args.batch)


if __name__ == "__main__":
    main()
