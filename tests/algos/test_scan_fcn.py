"""Our FCN on the UPO scans (issue 31's "our FCN trained on the folds" row)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th

from crowdnav_env.scenarios import upo, upo_labels
from seqgail_algo.benchmark.budget import PRESETS
from seqgail_algo.fcn.scan_fcn import SCAN_CLASSES, ScanFCN, scan_planes, train_scan_fcn

IMAGES = [("human_set2", f) for f in upo.set_images("human_set2")[:4]]
TINY: dict[str, Any] = {"n_epochs": 2, "width": 4, "batch_size": 2, "val_share": 0.25}


def _scan(image: tuple[str, str]) -> np.ndarray:
    return upo.read_image(upo_labels.image_path(*image))


def test_planes_are_the_parsers_classes_the_goal_distance_and_the_coordinates() -> None:
    scan = _scan(IMAGES[0])
    planes = scan_planes(scan).numpy()
    assert planes.shape == (len(SCAN_CLASSES) + 3, upo.SIZE, upo.SIZE)
    cls = upo.classify(scan)
    for k, c in enumerate(SCAN_CLASSES):
        assert np.array_equal(planes[k] == 1, cls == c)
    goal = upo.goal_pixel(scan)
    dist = planes[len(SCAN_CLASSES)]
    assert np.unravel_index(dist.argmin(), dist.shape) == goal and dist.min() == 0
    x, y = planes[-2], planes[-1]
    centre = upo.pixel_centres(np.arange(upo.SIZE), np.arange(upo.SIZE)) / 5.0
    np.testing.assert_allclose(x[0], centre[:, 0], atol=1e-6)  # x along the columns
    np.testing.assert_allclose(y[:, 0], centre[:, 1], atol=1e-6)  # y up the rows
    # the scene mirrored about the robot's x axis: its classes and goal distance mirrored
    mirrored = scan_planes(scan[::-1].copy()).numpy()
    np.testing.assert_array_equal(mirrored[:4], planes[:4, ::-1])
    np.testing.assert_allclose(mirrored[4], planes[4, ::-1], atol=1e-6)
    with pytest.raises(ValueError, match="no goal disc"):
        scan_planes(np.zeros((upo.SIZE, upo.SIZE), np.uint8))


def test_training_is_seeded_keeps_the_best_held_out_epoch_and_saves(tmp_path: Path) -> None:
    th.set_num_threads(1)
    a = train_scan_fcn(IMAGES, seed=3, **TINY)
    b = train_scan_fcn(IMAGES, seed=3, **TINY)
    for (k, va), vb in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert th.equal(va, vb), k
    held = [h for _, h in a.history["epochs"]]
    assert len(held) == 2 and a.history["kept_epoch"] == int(np.argmin(held))
    assert (a.history["n_train"], a.history["n_val"]) == (3, 1)
    scan = _scan(IMAGES[1])
    a.save(tmp_path / "net.pt")
    loaded = ScanFCN.load(tmp_path / "net.pt")
    assert th.equal(loaded.heat(scan), a.heat(scan)) and loaded.history == a.history
    path = loaded.path(scan)
    np.testing.assert_allclose(path[0], upo.pixel_centres(100, 100))
    np.testing.assert_allclose(path[-1], upo.pixel_centres(*upo.goal_pixel(scan)))
    assert np.abs(np.diff(path, axis=0)).max() <= upo.RESOLUTION + 1e-9  # neighbouring pixels


def test_bad_settings_and_too_few_images_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        train_scan_fcn(IMAGES[:1], seed=0)
    with pytest.raises(ValueError, match="n_epochs"):
        train_scan_fcn(IMAGES, seed=0, n_epochs=0)
    with pytest.raises(ValueError, match="unknown"):
        train_scan_fcn(IMAGES, seed=0, epochs=3)


def test_the_row_trains_per_fold_and_seed_and_is_compared_with_the_authors(
    tmp_path: Path,
) -> None:
    from seqgail_algo.benchmark.upo_run import UpoRun, run_upo

    budget = PRESETS["quick"]["budget"].replace(
        **{f"scan_fcn.{k}": v for k, v in {**TINY, "n_epochs": 1, "val_share": 0.0}.items()}
    )
    run = UpoRun(
        sets=("upo-human",),
        rows=("fcn", "fcn-ours"),
        seeds=(0, 1),
        budget=budget,
        max_test=2,
        fold_indices=(2,),
    )
    lines: list[str] = []
    text = run_upo(run, tmp_path, log=lines.append).read_text()
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    ours = sorted(r["seed"] for r in rows if r["row"] == "FCN (ours, trained on the fold)")
    assert ours == ["0", "0", "1", "1"]
    assert "| FCN (ours, trained on the fold) - FCN (authors) | mu |" in text
    assert "scan_fcn settings" in text
    assert sum("trained our FCN" in line for line in lines) == 2
    saved = ScanFCN.load(tmp_path / "models" / "upo-human" / "fold2" / "seed1" / "fcn-ours.pt")
    assert saved.history["n_train"] == len(upo_fold_train(2))


def upo_fold_train(index: int) -> tuple[tuple[str, str], ...]:
    from seqgail_algo.benchmark.upo import folds

    return next(f for f in folds("upo-human") if f.index == index).train
