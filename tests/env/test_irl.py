"""Weight fitting by feature-count matching (RRT*-IRL style)."""

from __future__ import annotations

import numpy as np
import pytest

from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.planning import RRTStarConfig, plan
from crowdnav_env.planning.irl import PathDemonstration, fit_weights, pedestrian_demonstrations

FAST = RRTStarConfig(n_samples=500)


def _planner_demos(make_env, weights, n=6):
    env = make_env("CrowdNav-v0", n_humans=4)
    demos = []
    for i in range(n):
        env.reset(options={"scenario_seed": 100 + i})
        snap = CrowdSnapshot.from_env(env)
        p = plan(snap, env.unwrapped.robot_position, FAST, weights, seed=i)
        demos.append(PathDemonstration(snap, p.path, p.times))
    return demos


def test_fitting_moves_towards_the_weights_that_made_the_demonstrations(make_env):
    true = np.array([0.2, 0.7, 0.1])  # a strongly people-averse demonstrator
    demos = _planner_demos(make_env, true)
    start = np.array([0.6, 0.1, 0.3])
    res = fit_weights(demos, initial=start, iterations=5, learning_rate=0.5, config=FAST)
    first, last = res.history[0], res.history[-1]
    assert last["mismatch"] < first["mismatch"]
    assert np.linalg.norm(res.weights - true) < np.linalg.norm(start - true)
    assert res.weights.sum() == pytest.approx(1.0) and np.all(res.weights >= 0)


def test_pedestrian_demonstrations_are_the_simulated_walks():
    demos = pedestrian_demonstrations("circle_crossing", seeds=[0, 1], n_humans=4, horizon=4.0)
    assert 4 <= len(demos) <= 8
    for d in demos:
        assert d.path.shape == (17, 2) and d.times[-1] == pytest.approx(4.0)
        np.testing.assert_allclose(d.snapshot.goal, d.path[-1])
        assert len(d.snapshot.people_pos) == 3  # everyone but the walker


def test_fit_rejects_bad_input():
    with pytest.raises(ValueError, match="at least one"):
        fit_weights([])
