"""The UPO scans and the FCN authors' networks in crowdnav_env/data/upo: what PROVENANCE.md
says is there, byte for byte."""

from __future__ import annotations

import csv
import hashlib
from pathlib import Path

import h5py
import numpy as np
import pytest
from PIL import Image

import crowdnav_env

UPO = Path(crowdnav_env.__file__).parent / "data" / "upo"
SETS = {"rrt_test_500": 500, "human_set1": 50, "human_set2": 50, "human_set3": 50}


def _manifest() -> list[dict[str, str]]:
    with open(UPO / "manifest.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_every_file_is_the_manifests_and_unchanged():
    rows = _manifest()
    listed = {r["file"] for r in rows}
    on_disk = {
        p.relative_to(UPO).as_posix()
        for p in UPO.rglob("*")
        if p.is_file() and p.name not in ("manifest.csv", "PROVENANCE.md")
    }
    assert listed == on_disk
    for r in rows:
        assert hashlib.sha256((UPO / r["file"]).read_bytes()).hexdigest() == r["sha256"], r
    assert "Service Robotics Lab" in (UPO / "LICENSE").read_text()


@pytest.mark.parametrize(("name", "count"), SETS.items())
def test_each_set_pairs_every_input_with_its_label(name, count):
    inputs = sorted(p.name for p in (UPO / "scans" / name / "input").glob("*.jpg"))
    labels = sorted(p.name for p in (UPO / "scans" / name / "labels").glob("*.jpg"))
    assert len(inputs) == count and inputs == labels
    image = np.asarray(Image.open(UPO / "scans" / name / "input" / inputs[0]))
    assert image.shape == (200, 200) and image.dtype == np.uint8


@pytest.mark.parametrize(
    ("model", "keras"),
    [
        ("rrt_paths", "2.0.8"),
        ("human_set1", "2.0.5"),
        ("human_set2", "2.0.5"),
        ("human_set3", "2.0.5"),
    ],
)
def test_the_networks_are_keras_2_files_h5py_reads(model, keras):
    with h5py.File(UPO / "models" / model / "my_model.h5", "r") as f:
        attrs = {k: v.decode() if isinstance(v, bytes) else v for k, v in f.attrs.items()}
        assert attrs["keras_version"] == keras and attrs["backend"] == "theano"
        assert {"model_weights", "optimizer_weights"} <= set(f)
    if model != "rrt_paths":
        metrics = np.loadtxt(UPO / "models" / model / "test_metrics.txt")
        assert metrics.shape == (3,) and np.all((metrics > 0) & (metrics < 1))
