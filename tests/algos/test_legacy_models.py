"""Model zips saved by earlier versions of the package still load and act the same."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from seqgail_algo import BC, GAIL, SeqGAIL

DATA = Path(__file__).resolve().parents[1] / "data"


def test_seqgail_zip_from_the_flat_layout_loads_and_predicts_the_same():
    """tests/data/seqgail_0.1.0.zip was saved by 0.1.0 (classes under seqgail_algo.networks,
    everything but the tensors pickled): it loads only with the opt-in to unpickling."""
    expected = np.load(DATA / "seqgail_0.1.0_expected.npz")
    with pytest.raises(
        ValueError, match=r"no plain description.*SeqGAIL\.load\(path, trusted=True\)"
    ):
        SeqGAIL.load(DATA / "seqgail_0.1.0.zip")
    model = SeqGAIL.load(DATA / "seqgail_0.1.0.zip", trusted=True)
    actions, _ = model.predict(expected["obs"], deterministic=True)
    np.testing.assert_array_equal(actions, expected["actions"])
    assert "seqgail_algo.networks" not in sys.modules  # the alias lived only during the load


def test_seqgail_zip_with_flat_settings_loads_and_keeps_them():
    """tests/data/seqgail_flat_settings.zip was saved at commit 45ce76f, when every
    hyperparameter was an attribute of its own (before the learner configs): it loads safely,
    acts the same and keeps its non-default settings."""
    expected = np.load(DATA / "seqgail_flat_settings_expected.npz")
    model = SeqGAIL.load(DATA / "seqgail_flat_settings.zip")
    actions, _ = model.predict(expected["obs"], deterministic=True)
    np.testing.assert_array_equal(actions, expected["actions"])
    settings = json.loads(str(expected["settings"]))
    assert {k: getattr(model, k) for k in settings} == settings


def test_bc_zip_with_flat_settings_loads_and_keeps_them():
    """tests/data/bc_flat_settings.zip was saved at commit 920d3cc, before BC's config."""
    expected = np.load(DATA / "bc_flat_settings_expected.npz")
    model = BC.load(DATA / "bc_flat_settings.zip")
    actions, _ = model.predict(expected["obs"], deterministic=True)
    np.testing.assert_array_equal(actions, expected["actions"])
    settings = json.loads(str(expected["settings"]))
    assert {k: getattr(model, k) for k in settings} == settings


def test_gail_zip_with_flat_settings_loads_and_keeps_them():
    """tests/data/gail_flat_settings.zip was saved at commit 920d3cc, before GAIL's config."""
    expected = np.load(DATA / "gail_flat_settings_expected.npz")
    model = GAIL.load(DATA / "gail_flat_settings.zip")
    actions, _ = model.predict(expected["obs"], deterministic=True)
    np.testing.assert_array_equal(actions, expected["actions"])
    settings = json.loads(str(expected["settings"]))
    got = {k: getattr(model, k) for k in settings}
    assert {**got, "disc_hidden": list(got["disc_hidden"])} == settings
