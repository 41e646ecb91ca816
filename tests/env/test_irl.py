"""Weight fitting by feature-count matching (RRT*-IRL style)."""

from __future__ import annotations

import numpy as np
import pytest

from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot
from crowdnav_env.planning import RRTStarConfig, RRTStarExpert, plan
from crowdnav_env.planning.irl import (
    PathDemonstration,
    expert_demonstrations,
    fit_weights,
    pedestrian_demonstrations,
)

FAST = RRTStarConfig(n_samples=500)


def _cosine(a, b):
    return float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def own_demos():
    """The FAST expert's plans on 8 room scenarios (about 70 demonstrations)."""
    return expert_demonstrations("CrowdNav-v0", range(100, 108), config=FAST)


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


def test_expert_demonstrations_are_its_plans_in_their_snapshots(make_env):
    env = make_env("CrowdNav-v0")
    demos = expert_demonstrations(env, [3], config=FAST)
    env.reset(seed=3, options={"scenario_seed": 3})
    expert = RRTStarExpert(env, config=FAST)
    obs, plans = None, 0
    while True:  # the first replans of the same episode, played again
        before, snapshot = expert.n_plans, CrowdSnapshot.from_env(env)
        action = expert.act(env, obs)
        if expert.n_plans > before:
            assert expert.plan is not None
            d = demos[plans]
            np.testing.assert_array_equal(d.path, expert.plan.path)
            np.testing.assert_array_equal(d.times, expert.plan.times)
            np.testing.assert_array_equal(d.snapshot.people_pos, snapshot.people_pos)
            np.testing.assert_array_equal(d.path[0], env.unwrapped.robot_position)
            plans += 1
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc or plans == 3:
            break
    assert len(demos) > plans == 3


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("start", [[1 / 3, 1 / 3, 1 / 3], [0.6, 0.1, 0.3]])
def test_fit_recovers_the_experts_weights_from_its_own_demonstrations(own_demos, start, seed):
    start = np.array(start)
    res = fit_weights(own_demos, start, iterations=10, learning_rate=1.0, config=FAST, seed=seed)
    w = res.weights
    assert _cosine(w, DEFAULT_WEIGHTS) >= 0.95
    # Closer than the start (the uniform start has cosine 0.97 already), and the people
    # weight, which scoring executed episodes drove to 0.03, stays the expert's.
    assert np.abs(w - DEFAULT_WEIGHTS).sum() < np.abs(start - DEFAULT_WEIGHTS).sum()
    assert w[1] > 0.35
    assert res.history[-1]["significant_mismatch"] < res.history[0]["significant_mismatch"]


@pytest.mark.parametrize("seed", [0, 1])
def test_fit_started_at_the_experts_weights_stays_near_them(own_demos, seed):
    res = fit_weights(
        own_demos, DEFAULT_WEIGHTS, iterations=10, learning_rate=1.0, config=FAST, seed=seed
    )
    assert _cosine(res.weights, DEFAULT_WEIGHTS) >= 0.97
    assert np.abs(res.weights - DEFAULT_WEIGHTS).max() < 0.12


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
    demo = PathDemonstration(None, np.zeros((2, 2)), np.zeros(2))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="plans_per_demo"):
        fit_weights([demo], plans_per_demo=0)
    with pytest.raises(ValueError, match="tolerance"):
        fit_weights([demo], tolerance=-1)
