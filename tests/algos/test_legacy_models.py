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


@pytest.mark.parametrize(
    ("cls", "name"),
    [(SeqGAIL, "seqgail_flat_settings"), (BC, "bc_flat_settings"), (GAIL, "gail_flat_settings")],
    ids=["seqgail", "bc", "gail"],
)
def test_zip_with_flat_settings_loads_and_keeps_them(cls, name):
    """tests/data/<name>.zip was saved when every setting was an attribute of its own, before
    the learner configs (SeqGAIL's at commit 45ce76f, BC's and GAIL's at 920d3cc): it loads
    safely, acts the same and keeps its non-default settings."""
    expected = np.load(DATA / f"{name}_expected.npz")
    model = cls.load(DATA / f"{name}.zip")
    actions, _ = model.predict(expected["obs"], deterministic=True)
    np.testing.assert_array_equal(actions, expected["actions"])
    settings = json.loads(str(expected["settings"]))
    got = {k: list(v) if isinstance(v, tuple) else v for k, v in model.config.flat().items()}
    assert {k: got[k] for k in settings} == settings
    assert {k: getattr(model, k) for k in settings} == {k: model.config.get(k) for k in settings}
