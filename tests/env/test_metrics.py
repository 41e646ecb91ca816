"""Episode metrics of robot paths, evaluation metrics (thesis ch. 4) and the seed splits."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env import metrics
from crowdnav_env.agents.policies import GoalSeekingPolicy
from crowdnav_env.episodes import run_episode
from crowdnav_env.features import DEFAULT_WEIGHTS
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


# ------------------------------------------------------------------ path distance (mu)
def test_parallel_paths_one_metre_apart_use_segments_not_vertices():
    p1 = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    p2 = np.array([[0.0, 1.0], [2.0, 1.0]])
    # Every point of p1 is 1 m below the segment p2 (the middle one's foot (1, 1) is inside
    # the segment; to the vertices it would be sqrt(2)): D(p1, p2) = (1 + 1 + 1) / 3 = 1.
    assert metrics.directed_distance(p1, p2) == pytest.approx(1.0)
    # Both ends of p2 are 1 m above p1: D(p2, p1) = 1, mu = (1 + 1) / 2 = 1.
    assert metrics.directed_distance(p2, p1) == pytest.approx(1.0)
    assert metrics.distance_metric(p1, p2) == pytest.approx(1.0)


def test_path_vs_itself_is_zero():
    path = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.5], [4.0, -1.0]])
    assert metrics.distance_metric(path, path) == 0.0
    # ... and vs a resampling of itself (the inserted midpoints lie on its segments)
    mids = (path[1:] + path[:-1]) / 2
    dense = np.insert(path, [1, 2, 3], mids, axis=0)
    assert metrics.distance_metric(path, dense) == pytest.approx(0.0, abs=1e-12)


def test_point_vs_segment_foot_inside_and_outside():
    seg = np.array([[0.0, 0.0], [4.0, 0.0]])
    # (1, 2): perpendicular foot (1, 0) lies inside the segment -> distance 2.
    assert metrics.directed_distance([[1.0, 2.0]], seg) == pytest.approx(2.0)
    # (7, 4): foot (7, 0) is beyond the end (4, 0) -> sqrt(3^2 + 4^2) = 5.
    assert metrics.directed_distance([[7.0, 4.0]], seg) == pytest.approx(5.0)
    # (-3, -4): before the start (0, 0) -> 5.
    assert metrics.directed_distance([[-3.0, -4.0]], seg) == pytest.approx(5.0)
    # Both at once: D = (2 + 5) / 2 = 3.5; distances_to_polyline gives each.
    pts = np.array([[1.0, 2.0], [7.0, 4.0]])
    np.testing.assert_allclose(metrics.distances_to_polyline(pts, seg), [2.0, 5.0])
    assert metrics.directed_distance(pts, seg) == pytest.approx(3.5)


def test_l_shaped_path_vs_straight_paths():
    ell = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    straight = np.array([[0.0, 0.0], [4.0, 0.0]])
    # D(L, S): (0,0) -> 0, (2,0) -> 0, (2,2) -> 2 (foot (2,0)): (0 + 0 + 2) / 3 = 2/3.
    # D(S, L): (0,0) -> 0, (4,0) -> 2 (to the corner (2,0)): (0 + 2) / 2 = 1.
    # mu = (2/3 + 1) / 2 = 5/6.
    assert metrics.directed_distance(ell, straight) == pytest.approx(2 / 3)
    assert metrics.directed_distance(straight, ell) == pytest.approx(1.0)
    assert metrics.distance_metric(ell, straight) == pytest.approx(5 / 6)
    assert metrics.distance_metric(straight, ell) == pytest.approx(5 / 6)
    # The diagonal shortcut (0,0)-(2,2): the corner (2,0) is |2 - 0| / sqrt(2) = sqrt(2)
    # from the line y = x, foot (1,1) inside the segment: D(L, diag) = sqrt(2) / 3; both
    # diagonal ends lie on L: D(diag, L) = 0; mu = sqrt(2) / 6.
    diag = np.array([[0.0, 0.0], [2.0, 2.0]])
    assert metrics.directed_distance(ell, diag) == pytest.approx(math.sqrt(2) / 3)
    assert metrics.directed_distance(diag, ell) == 0.0
    assert metrics.distance_metric(ell, diag) == pytest.approx(math.sqrt(2) / 6)


def test_directed_distance_is_asymmetric():
    short = np.array([[0.0, 0.0]])
    long = np.array([[0.0, 0.0], [10.0, 0.0]])
    # short lies on long: D(short, long) = 0; long's points are 0 and 10 m from the single
    # point: D(long, short) = (0 + 10) / 2 = 5; mu = 2.5.
    assert metrics.directed_distance(short, long) == 0.0
    assert metrics.directed_distance(long, short) == pytest.approx(5.0)
    assert metrics.distance_metric(short, long) == pytest.approx(2.5)


def test_distance_degenerate_polylines():
    # A one-point P2 is a point: (3, 4) is 5 m from the origin.
    assert metrics.directed_distance([[3.0, 4.0]], [[0.0, 0.0]]) == pytest.approx(5.0)
    # Repeated vertices (zero-length segments) are harmless: (1, 2) -> foot (1, 0): 2.
    dup = np.array([[0.0, 0.0], [0.0, 0.0], [4.0, 0.0], [4.0, 0.0]])
    assert metrics.directed_distance([[1.0, 2.0]], dup) == pytest.approx(2.0)
    # A polyline of one repeated point behaves like that point.
    assert metrics.directed_distance([[3.0, 4.0]], np.zeros((3, 2))) == pytest.approx(5.0)


def test_distances_to_polyline_match_dense_sampling():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-5, 5, (300, 2))
    line = rng.uniform(-5, 5, (7, 2))
    u = np.linspace(0, 1, 2001)[:, None, None]
    dense = (line[:-1] + u * (line[1:] - line[:-1])).reshape(-1, 2)
    brute = np.linalg.norm(pts[:, None] - dense[None], axis=2).min(axis=1)
    got = metrics.distances_to_polyline(pts, line)
    # Sampling every <= 7 m * sqrt(2) / 2000 can only overestimate, by <= half a spacing.
    assert np.all(got <= brute + 1e-12)
    np.testing.assert_allclose(got, brute, atol=3e-3)
    # Chunking over points gives the same result as one pass.
    old = metrics._CHUNK_ELEMENTS
    try:
        metrics._CHUNK_ELEMENTS = 10
        np.testing.assert_array_equal(metrics.distances_to_polyline(pts, line), got)
    finally:
        metrics._CHUNK_ELEMENTS = old


@pytest.mark.parametrize(
    ("p1", "p2", "match"),
    [
        (np.zeros((0, 2)), [[0.0, 0.0]], "empty"),
        ([[0.0, 0.0]], np.zeros((0, 2)), "empty"),
        ([0.0, 0.0], [[0.0, 0.0]], r"\(N, 2\)"),
        ([[0.0, 0.0, 0.0]], [[0.0, 0.0]], r"\(N, 2\)"),
        ([[np.nan, 0.0]], [[0.0, 0.0]], "non-finite"),
    ],
)
def test_distance_errors(p1, p2, match):
    with pytest.raises(ValueError, match=match):
        metrics.distance_metric(p1, p2)


# ------------------------------------------------------------------- feature counts
def test_feature_count_errors():
    f_gen = np.array([1.0, 0.5, 0.2])
    f_demo = np.array([0.5, 1.0, 0.2])
    # |[1 - 0.5, 0.5 - 1, 0.2 - 0.2]| = [0.5, 0.5, 0]
    np.testing.assert_allclose(metrics.feature_count_error(f_gen, f_demo), [0.5, 0.5, 0.0])
    assert metrics.f1_count_error(f_gen, f_demo) == pytest.approx(0.5)
    # w = (0.26, 0.45, 0.29): w . F_gen = 0.26 + 0.225 + 0.058 = 0.543,
    # w . F_demo = 0.13 + 0.45 + 0.058 = 0.638, |0.543 - 0.638| = 0.095.
    assert DEFAULT_WEIGHTS.tolist() == [0.26, 0.45, 0.29]
    assert metrics.weighted_count_error(f_gen, f_demo) == pytest.approx(0.095)
    assert metrics.feature_count_error(f_gen, f_demo, DEFAULT_WEIGHTS) == pytest.approx(0.095)
    # w = (1, 0, 0) is the f1-only error; w = (0, 0.5, 0.5): |0.5 * -0.5 + 0.5 * 0| = 0.25.
    assert metrics.weighted_count_error(f_gen, f_demo, [1.0, 0, 0]) == pytest.approx(0.5)
    assert metrics.weighted_count_error(f_gen, f_demo, [0, 0.5, 0.5]) == pytest.approx(0.25)
    assert isinstance(metrics.f1_count_error(f_gen, f_demo), float)


def test_feature_count_errors_batched():
    f_gen = np.array([[1.0, 0.5, 0.2], [2.0, 0.0, 1.0]])
    f_demo = np.array([[0.5, 1.0, 0.2], [1.0, 0.0, 0.0]])
    # row 2: |[1, 0, 1]|; weighted 0.26 * 1 + 0.29 * 1 = 0.55.
    np.testing.assert_allclose(
        metrics.feature_count_error(f_gen, f_demo), [[0.5, 0.5, 0.0], [1.0, 0.0, 1.0]]
    )
    np.testing.assert_allclose(metrics.f1_count_error(f_gen, f_demo), [0.5, 1.0])
    np.testing.assert_allclose(metrics.weighted_count_error(f_gen, f_demo), [0.095, 0.55])
    empty = np.zeros((0, 3))
    assert metrics.feature_count_error(empty, empty).shape == (0, 3)
    assert metrics.weighted_count_error(empty, empty).shape == (0,)


@pytest.mark.parametrize(
    ("f_gen", "f_demo", "weights", "match"),
    [
        (np.zeros(2), np.zeros(2), None, r"shape \(3,\) or \(N, 3\)"),
        (np.zeros((2, 4)), np.zeros((2, 4)), None, r"shape \(3,\) or \(N, 3\)"),
        (np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), None, r"shape \(3,\) or \(N, 3\)"),
        (np.zeros(3), np.zeros((2, 3)), None, "same shape"),
        (np.array([np.inf, 0, 0]), np.zeros(3), None, "non-finite"),
        (np.zeros(3), np.zeros(3), [0.5, 0.5, 0.5], "sum to 1"),
        (np.zeros(3), np.zeros(3), [1.0, 0.0], "3 non-negative"),
    ],
)
def test_feature_count_error_errors(f_gen, f_demo, weights, match):
    with pytest.raises(ValueError, match=match):
        metrics.feature_count_error(f_gen, f_demo, weights)


# ----------------------------------------------------------------- safety, time to goal
def _toy():
    # Robot along x; person 0 (r 0.3) above it, person 1 (r 0.2) coming from the right.
    robot = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    people = np.array(
        [
            [[0.0, 2.0], [5.0, 0.0]],
            [[1.0, 1.0], [4.0, 0.0]],
            [[2.0, 1.5], [3.0, 0.0]],
        ]
    )
    return robot, people, 0.3, np.array([0.3, 0.2])


def test_min_human_distance_and_discomfort_on_a_toy():
    robot, people, rr, hr = _toy()
    # Gaps = centre distance - 0.3 - radius:
    # frame 0: 2 - 0.6 = 1.4,   5 - 0.5 = 4.5 -> 1.4
    # frame 1: 1 - 0.6 = 0.4,   3 - 0.5 = 2.5 -> 0.4
    # frame 2: 1.5 - 0.6 = 0.9, 1 - 0.5 = 0.5 -> 0.5
    np.testing.assert_allclose(metrics.human_gaps(robot, people, rr, hr), [1.4, 0.4, 0.5])
    assert metrics.min_human_distance(robot, people, rr, hr) == pytest.approx(0.4)
    assert metrics.discomfort_frequency(robot, people, rr, hr) == 0.0  # none < 0.2
    assert metrics.discomfort_frequency(robot, people, rr, hr, 0.45) == pytest.approx(1 / 3)
    assert metrics.discomfort_frequency(robot, people, rr, hr, 0.6) == pytest.approx(2 / 3)
    # A scalar radius is every person's: with 0.3 person 1's gaps drop by 0.1 (4.4, 2.4, 0.4).
    np.testing.assert_allclose(metrics.human_gaps(robot, people, rr, 0.3), [1.4, 0.4, 0.4])


def test_continuous_gap_sees_a_person_passing_between_frames():
    # Robot stays at the origin; a person (r 0.1) walks from (-1, 0.5) to (1, 0.5).
    robot = np.zeros((2, 2))
    people = np.array([[[-1.0, 0.5]], [[1.0, 0.5]]])
    # Frames: sqrt(1 + 0.25) - 0.3 - 0.1 = 0.7180...; mid-step (u = 0.5) the person is at
    # (0, 0.5): 0.5 - 0.4 = 0.1.
    assert metrics.min_human_distance(robot, people, 0.3, [0.1]) == pytest.approx(
        math.sqrt(1.25) - 0.4
    )
    assert metrics.min_human_distance(robot, people, 0.3, [0.1], continuous=True) == (
        pytest.approx(0.1)
    )
    assert metrics.discomfort_frequency(robot, people, 0.3, [0.1]) == 0.0  # 0 of 2 frames
    assert metrics.discomfort_frequency(robot, people, 0.3, [0.1], continuous=True) == 1.0
    # Overlap gives a negative gap: person on the robot, 0 - 0.4.
    on_top = np.zeros((1, 1, 2))
    assert metrics.min_human_distance(robot[:1], on_top, 0.3, [0.1]) == pytest.approx(-0.4)


def test_safety_metrics_degenerate_inputs():
    robot, people, rr, hr = _toy()
    # No people: inf gap, no discomfort.
    nobody = np.zeros((3, 0, 2))
    assert metrics.min_human_distance(robot, nobody, rr, np.zeros(0)) == math.inf
    assert metrics.discomfort_frequency(robot, nobody, rr, np.zeros(0)) == 0.0
    # Empty path: no frames. One-point path: one frame, but no step (continuous).
    assert metrics.min_human_distance(np.zeros((0, 2)), np.zeros((0, 2, 2)), rr, hr) == math.inf
    assert metrics.discomfort_frequency(np.zeros((0, 2)), np.zeros((0, 2, 2)), rr, hr) == 0.0
    assert metrics.min_human_distance(robot[:1], people[:1], rr, hr) == pytest.approx(1.4)
    assert metrics.min_human_distance(robot[:1], people[:1], rr, hr, continuous=True) == (math.inf)
    assert metrics.discomfort_frequency(robot[:1], people[:1], rr, hr, continuous=True) == 0.0


@pytest.mark.parametrize(
    ("robot", "people", "radii", "match"),
    [
        (np.zeros((3, 3)), np.zeros((3, 2, 2)), np.zeros(2), r"robot_path must have shape"),
        (np.zeros((3, 2)), np.zeros((2, 2, 2)), np.zeros(2), r"T = 3"),
        (np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(2), r"\(T, H, 2\)"),
        (np.zeros((3, 2)), np.zeros((3, 2, 2)), np.zeros(3), r"\(2,\)"),
    ],
)
def test_safety_metric_errors(robot, people, radii, match):
    with pytest.raises(ValueError, match=match):
        metrics.min_human_distance(robot, people, 0.3, radii)


def test_time_to_goal():
    assert metrics.time_to_goal(True, 40, 0.25) == 10.0  # 40 * 0.25
    assert math.isnan(metrics.time_to_goal(False, 40, 0.25))
    assert metrics.time_to_goal(True, 0, 0.25) == 0.0
    with pytest.raises(ValueError, match="steps >= 0"):
        metrics.time_to_goal(True, -1, 0.25)
    with pytest.raises(ValueError, match="dt > 0"):
        metrics.time_to_goal(True, 1, 0.0)


# ------------------------------------------------------------------------ summarize
def _episode(success, collision, ttg, length, gap, disc, turn, jerk, steps):
    return {
        "success": success,
        "collision": collision,
        "timeout": not success and collision is None,
        "time_to_goal": ttg,
        "path_length": length,
        "min_human_distance": gap,
        "discomfort_frequency": disc,
        "heading_change": turn,
        "jerk": jerk,
        "steps": steps,
    }


def test_summarize_four_episodes():
    nan, inf = math.nan, math.inf
    episodes = [
        _episode(True, None, 10.0, 8.0, 0.5, 0.0, 1.0, 2.0, 40),
        _episode(True, None, 14.0, 11.0, 1.1, 0.25, 2.5, 6.0, 56),
        _episode(False, "human", nan, 3.0, -0.1, 0.5, 0.5, 4.0, 12),
        _episode(False, None, nan, 20.0, inf, 0.0, 3.0, 0.0, 80),  # timeout, nobody seen
    ]
    s = metrics.summarize(episodes)
    assert s["n_episodes"] == 4
    assert s["success_rate"] == 0.5  # 2 / 4
    assert s["collision_rate"] == 0.25  # 1 / 4
    assert s["human_collision_rate"] == 0.25
    assert s["obstacle_collision_rate"] == 0.0
    assert s["timeout_rate"] == 0.25
    assert s["mean_time_to_goal"] == pytest.approx(12.0)  # (10 + 14) / 2, successes only
    assert s["mean_path_length"] == pytest.approx(10.5)  # (8 + 11 + 3 + 20) / 4 = 42 / 4
    assert s["mean_min_human_distance"] == pytest.approx(0.5)  # (0.5 + 1.1 - 0.1) / 3
    assert s["mean_discomfort_frequency"] == pytest.approx(0.1875)  # 0.75 / 4
    assert s["mean_heading_change"] == pytest.approx(1.75)  # 7 / 4
    assert s["mean_jerk"] == pytest.approx(3.0)  # 12 / 4
    assert s["mean_steps"] == pytest.approx(47.0)  # 188 / 4


def test_summarize_without_successes_or_people():
    nan, inf = math.nan, math.inf
    episodes = [
        _episode(False, "obstacle", nan, 1.0, inf, 0.0, 0.0, 0.0, 3),
        _episode(False, "human", nan, 2.0, inf, 0.0, 0.0, 0.0, 5),
    ]
    s = metrics.summarize(episodes)
    assert s["obstacle_collision_rate"] == 0.5 and s["human_collision_rate"] == 0.5
    assert s["collision_rate"] == 1.0 and s["timeout_rate"] == 0.0
    assert math.isnan(s["mean_time_to_goal"])
    assert math.isnan(s["mean_min_human_distance"])


def test_summarize_errors():
    ok = _episode(True, None, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 4)
    with pytest.raises(ValueError, match="at least one"):
        metrics.summarize([])
    with pytest.raises(ValueError, match=r"episode 1 lacks metric\(s\) \['jerk'\]"):
        metrics.summarize([ok, {k: v for k, v in ok.items() if k != "jerk"}])
    with pytest.raises(ValueError, match="collision must be one of"):
        metrics.summarize([{**ok, "collision": "wall"}])
    with pytest.raises(ValueError, match=r"pass record\.metrics"):
        metrics.summarize([object()])


# ---------------------------------------------------------------------- integration
def test_metrics_agree_with_the_env_on_a_goal_seeking_episode():
    env = gym.make("CrowdNav-CircleCrossing-v0")
    try:
        config = env.unwrapped.config
        policy = GoalSeekingPolicy(config)
        rec = run_episode(env, policy, scenario_seed=1)
    finally:
        env.close()
    m, sc = rec.metrics, rec.scenario
    path, people = rec.robot_path, rec.human_positions
    assert len(path) == len(people) == m["steps"] + 1
    assert metrics.path_length(path) == m["path_length"]
    rr, hr = sc.robot_radius, np.asarray(sc.human_radii)
    discrete = metrics.min_human_distance(path, people, rr, hr)
    env_gap = m["min_human_distance"]
    # The env's minimum is continuous over each step: <= the minimum over the frames, by at
    # most half of the largest relative robot-person displacement in one step.
    rel_step = np.linalg.norm(np.diff(people - path[:, None], axis=0), axis=2).max()
    assert env_gap <= discrete + 1e-12
    assert discrete - env_gap <= rel_step / 2 + 1e-12
    # continuous=True is the env's rule, as is counting discomfort per step.
    cont = metrics.min_human_distance(path, people, rr, hr, continuous=True)
    assert cont == pytest.approx(env_gap, abs=1e-12)
    disc = metrics.discomfort_frequency(
        path, people, rr, hr, config.discomfort_dist, continuous=True
    )
    assert disc == pytest.approx(m["discomfort_frequency"])
    assert metrics.heading_change(path) == m["heading_change"]
    assert metrics.time_to_goal(m["success"], m["steps"], config.dt) == pytest.approx(
        m["time_to_goal"], nan_ok=True
    )
    s = metrics.summarize([m])
    assert s["n_episodes"] == 1 and s["mean_path_length"] == m["path_length"]


def test_path_shape_kernel_equals_the_numpy_expressions():
    """Length, heading change and jerk from one compiled pass equal the numpy array forms
    (the same operations; only the summation order differs), on random paths with standing
    steps and on paths too short for a heading or a jerk."""
    rng = np.random.default_rng(0)

    def numpy_shape(path: np.ndarray, dt: float) -> tuple[float, float, float]:
        d = np.diff(path, axis=0)
        length = float(np.linalg.norm(d, axis=1).sum()) if len(path) > 1 else 0.0
        h = metrics.headings(d)
        h = h[~np.isnan(h)]
        turning = float(metrics.turn_angles(h[:-1], h[1:]).sum()) if len(h) > 1 else 0.0
        j = np.diff(path, n=3, axis=0) / dt**3
        jerk = float(np.linalg.norm(j, axis=1).mean()) if len(path) >= 4 else 0.0
        return length, turning, jerk

    for n in [0, 1, 2, 3, 4, *rng.integers(5, 150, 300).tolist()]:
        moves = rng.normal(size=(max(n, 1), 2)) * 0.2
        moves[rng.random(len(moves)) < 0.25] = 0.0  # the robot stays
        path = np.cumsum(moves, axis=0)[:n]
        want = numpy_shape(path, 0.25)
        got = (
            metrics.path_length(path),
            metrics.heading_change(path),
            metrics.mean_jerk(path, 0.25),
        )
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        m = metrics.episode_metrics(path, 0.25, False, None, 1.0, 0)
        assert (m["path_length"], m["heading_change"], m["jerk"]) == got
