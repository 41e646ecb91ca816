"""Episode metrics of robot paths and the fixed scenario-seed splits."""

from __future__ import annotations

import numpy as np
import pytest

from crowdnav_env import metrics
from crowdnav_env.splits import SPLITS, split_of


def test_path_length():
    path = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 0.0]])
    assert metrics.path_length(path) == pytest.approx(9.0)
    assert metrics.path_length(path[:1]) == 0.0


def test_heading_change_skips_stays_and_wraps_angles():
    square = np.array([[0.0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]])
    assert metrics.heading_change(square) == pytest.approx(3 * np.pi / 2)
    straight = np.array([[0.0, 0], [1, 0], [2, 0], [3, 0]])
    assert metrics.heading_change(straight) == 0.0
    # +179 deg then -179 deg: a 2 degree turn, not 358
    a, b = np.deg2rad(179.0), np.deg2rad(-179.0)
    path = np.array([[0.0, 0.0], [np.cos(a), np.sin(a)]])
    path = np.vstack([path, path[-1] + [np.cos(b), np.sin(b)]])
    assert metrics.heading_change(path) == pytest.approx(np.deg2rad(2.0))


def test_mean_jerk():
    dt = 0.25
    t = np.arange(8) * dt
    const_speed = np.stack([t, 0 * t], 1)
    assert metrics.mean_jerk(const_speed, dt) == pytest.approx(0.0, abs=1e-9)
    cubic = np.stack([t**3, 0 * t], 1)  # x''' = 6 exactly for a cubic
    assert metrics.mean_jerk(cubic, dt) == pytest.approx(6.0)
    assert metrics.mean_jerk(cubic[:3], dt) == 0.0


def test_splits_are_disjoint_and_split_of_finds_them():
    names = list(SPLITS)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not set(range(SPLITS[a].start, SPLITS[a].start + 10)) & set(SPLITS[b])
            assert SPLITS[a].stop <= SPLITS[b].start or SPLITS[b].stop <= SPLITS[a].start
    for name, r in SPLITS.items():
        assert split_of(r.start) == name and split_of(r.stop - 1) == name
    with pytest.raises(ValueError, match="no split"):
        split_of(1_500_000)
