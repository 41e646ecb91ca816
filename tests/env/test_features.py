"""Cost features against hand-computed values (METHOD.md's f1, f2, f3 and feature counts)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crowdnav_env.features import (
    DEFAULT_WEIGHTS,
    CrowdSnapshot,
    FeatureParams,
    check_weights,
    path_feature_counts,
    point_costs,
    point_features,
    subsample_path,
)


def _snapshot(people_pos=(), people_vel=None, heading=(), walls=True) -> CrowdSnapshot:
    pos = np.asarray(people_pos, dtype=float).reshape(-1, 2)
    vel = np.zeros_like(pos) if people_vel is None else np.asarray(people_vel, float)
    # A 20 m box; with walls=False it is far enough to leave f3 at its floor value only
    # near its sides.
    half = 10.0 if walls else 1000.0
    box = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return CrowdSnapshot(
        goal=np.array([0.0, 0.0]),
        robot_radius=0.3,
        robot_speed=1.0,
        seg_a=box,
        seg_b=np.roll(box, -1, axis=0),
        bounds=np.array([-half, -half, half, half]),
        people_pos=pos,
        people_vel=vel.reshape(-1, 2),
        people_heading=np.asarray(heading, dtype=float).reshape(-1),
        people_radius=np.full(len(pos), 0.3),
    )


def test_goal_feature_is_distance_over_ten_metres():
    f = point_features(_snapshot(), np.array([[0.0, 0.0], [3.0, 4.0], [-6.0, 8.0]]))
    np.testing.assert_allclose(f[:, 0], [0.0, 0.5, 1.0])


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.2, 0.0), math.exp(-0.5)),  # one front sigma ahead
        ((2.4, 0.0), math.exp(-2.0)),
        ((-0.8, 0.0), math.exp(-0.5)),  # one back sigma behind
        ((0.0, 0.8), math.exp(-0.5)),  # one side sigma to the left
        ((1.2, 0.8), math.exp(-1.0)),
        ((0.0, 0.0), 1.0),  # on the person: g = 1, prod - 1 = 1
    ],
)
def test_people_feature_is_the_asymmetric_gaussian(point, expected):
    # One person at the origin walking along +x.
    f = point_features(_snapshot([(0.0, 0.0)], heading=[0.0], walls=False), np.array([point]))
    assert f[0, 1] == pytest.approx(expected, rel=1e-12)


def test_people_feature_follows_the_heading_and_multiplies():
    # Heading +y: the front is now +y, so (0, 1.2) is one front sigma ahead.
    snap = _snapshot([(0.0, 0.0)], heading=[math.pi / 2], walls=False)
    assert point_features(snap, np.array([[0.0, 1.2]]))[0, 1] == pytest.approx(math.exp(-0.5))
    assert point_features(snap, np.array([[0.0, -0.8]]))[0, 1] == pytest.approx(math.exp(-0.5))
    # Two people each contributing g = exp(-0.5): (1 + g)^2 - 1.
    two = _snapshot([(-1.2, 0.0), (1.2, 0.0)], heading=[0.0, math.pi], walls=False)
    g = math.exp(-0.5)
    assert point_features(two, np.array([[0.0, 0.0]]))[0, 1] == pytest.approx(
        min((1 + g) ** 2 - 1, 1.0)
    )
    # Three people close together saturate at the clip value 1.
    three = _snapshot([(0.0, 0.1), (0.1, 0.0), (0.0, -0.1)], heading=[0, 0, 0], walls=False)
    assert point_features(three, np.array([[0.0, 0.0]]))[0, 1] == 1.0


def test_people_are_predicted_at_constant_velocity():
    snap = _snapshot([(0.0, 0.0)], people_vel=[(1.0, 0.0)], heading=[0.0], walls=False)
    # After 2 s the person is at (2, 0): the point (2, 0) is on them.
    f = point_features(snap, np.array([[2.0, 0.0], [2.0, 0.0]]), np.array([0.0, 2.0]))
    assert f[0, 1] == pytest.approx(math.exp(-(4.0 / (2 * 1.2**2))))
    assert f[1, 1] == pytest.approx(1.0)


@pytest.mark.parametrize("gap", [0.0, 0.3, 1.0, 2.0])
def test_obstacle_feature_uses_the_distance_from_the_robot_edge(gap):
    snap = _snapshot()
    # The wall x = 10: a robot centre at 10 - 0.3 - gap has its edge `gap` from it.
    f = point_features(snap, np.array([[10.0 - 0.3 - gap, 0.0]]))
    assert f[0, 2] == pytest.approx(2.0 / (10.0 * (gap + 0.2)))


def test_feature_counts_integrate_along_the_path():
    snap = _snapshot(walls=False)
    # Straight path from (8, 0) to (0, 0): f1 falls linearly from 0.8 to 0, so its
    # integral is 8 * 0.4 = 3.2, whatever the sub-sampling (the trapezoid is exact).
    path = np.array([[8.0, 0.0], [0.0, 0.0]])
    counts = path_feature_counts(snap, path, resolution=0.1)
    assert counts[0] == pytest.approx(3.2)
    assert counts[1] == 0.0
    # C(P) = w . F(P) equals the trapezoid of the point costs on the sub-sampled path.
    pts, _ = subsample_path(path, np.array([0.0, 8.0]), 0.1)
    c = point_costs(snap, pts)
    ds = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert DEFAULT_WEIGHTS @ counts == pytest.approx(((c[1:] + c[:-1]) / 2 * ds).sum())


def test_subsampling_catches_a_person_between_end_points():
    """Endpoint-only trapezoids cut through people (METHOD.md): sub-sampling sees them."""
    snap = _snapshot([(0.0, 0.0)], heading=[0.0], walls=False)
    path = np.array([[-3.0, 0.0], [3.0, 0.0]])
    coarse = path_feature_counts(snap, path, resolution=10.0)[1]
    fine = path_feature_counts(snap, path, resolution=0.05)[1]
    # Exact: the half Gaussians behind (sigma 0.8) and in front (1.2) integrated to 3 m.
    half = [s * math.sqrt(math.pi / 2) * math.erf(3 / (s * math.sqrt(2))) for s in (0.8, 1.2)]
    assert coarse < 0.2
    assert fine == pytest.approx(sum(half), rel=1e-3)


def test_subsample_path_keeps_end_points_and_times():
    pts, tt = subsample_path(
        np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.25]]), np.array([0.0, 1.0, 1.25]), 0.1
    )
    assert len(pts) == 10 + 3 + 1
    np.testing.assert_allclose(pts[0], [0, 0])
    np.testing.assert_allclose(pts[-1], [1, 0.25])
    assert np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 0.1 + 1e-12)
    np.testing.assert_allclose(tt[-1], 1.25)


@pytest.mark.parametrize("bad", [(0.5, 0.5), (0.5, 0.6, -0.1), (0.2, 0.2, 0.2), (np.nan, 0.5, 0.5)])
def test_bad_weights_raise(bad):
    with pytest.raises(ValueError, match="weights"):
        check_weights(np.array(bad))


def test_feature_params_change_the_gaussian():
    snap = _snapshot([(0.0, 0.0)], heading=[0.0], walls=False)
    wide = FeatureParams(front_sigma=2.4)
    f = point_features(snap, np.array([[2.4, 0.0]]), params=wide)
    assert f[0, 1] == pytest.approx(math.exp(-0.5))


@pytest.mark.parametrize("scenario_seed", [0, 5, 11])
def test_segment_counts_sum_to_the_path_counts_on_the_tape(small_env, scenario_seed):
    """Monte-Carlo rollouts accumulate F one batched step at a time: the sum over a path's
    steps must equal the whole path's counts, including right after the tape's last
    simulated frame (frames beyond it are uninitialised memory)."""
    from crowdnav_env.features import (
        path_feature_counts_on_tape,
        segment_feature_counts_on_tape,
    )

    env = small_env
    env.reset(options={"scenario_seed": scenario_seed})
    rng = np.random.default_rng(scenario_seed)
    done, t = False, 0
    while not done and t < 30:
        mask = env.unwrapped.action_masks()
        _, _, term, trunc, _ = env.step(int(rng.choice(np.flatnonzero(mask))))
        done, t = term or trunc, t + 1
    u = env.unwrapped
    path = u.robot_path
    whole = path_feature_counts_on_tape(u.scenario, u.world.tape, path)
    steps = np.arange(len(path) - 1)
    parts = segment_feature_counts_on_tape(u.scenario, u.world.tape, path[:-1], path[1:], steps)
    assert parts.shape == (len(path) - 1, 3) and np.all(np.isfinite(parts))
    np.testing.assert_allclose(parts.sum(0), whole, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="differ in length"):
        segment_feature_counts_on_tape(u.scenario, u.world.tape, path[:2], path[1:], steps)
