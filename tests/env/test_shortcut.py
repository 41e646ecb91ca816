"""Refining a lattice path by shortcuts (crowdnav_env.planning.rrtstar.shortcut)."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np

import crowdnav_env  # noqa: F401
from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot, path_feature_counts
from crowdnav_env.geometry_kernels import swept_clear
from crowdnav_env.planning.rrtstar import shortcut


def _snapshot(env_id, seed, **options):
    env = gym.make(env_id, **options)
    env.reset(seed=seed)
    return env, CrowdSnapshot.from_env(env)


def test_a_free_zigzag_becomes_its_chord():
    """Without people, a zig-zag across open floor is replaced by the straight line from its
    first to its last point, which is cheaper."""
    env, snap = _snapshot("CrowdNav-CircleCrossing-v0", 0, n_humans=0)
    start = env.unwrapped.robot_position
    goal = snap.goal
    t = np.linspace(0, 1, 9)[:, None]
    zig = start + t * (goal - start) * 0.5
    zig[1::2] += (
        0.2 * np.array([-(goal - start)[1], (goal - start)[0]]) / np.linalg.norm(goal - start)
    )
    path, times = shortcut(snap, zig)
    np.testing.assert_array_equal(path, zig[[0, -1]])
    assert times[0] == 0 and np.isclose(
        times[1], np.linalg.norm(zig[-1] - zig[0]) / snap.robot_speed
    )


def test_shortcuts_keep_clear_of_obstacles_and_never_cost_more():
    """In the room, a path's shortcuts keep the robot's disc off every wall and obstacle,
    keep the first and last points, and the refined path costs no more than the original
    (both at the preferred speed's timing)."""
    env, snap = _snapshot("CrowdNav-v0", 4)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    obs = None
    for _ in range(25):  # a jagged walk of allowed moves
        obs, *_ = env.step(rng.choice(np.flatnonzero(u.action_masks())))
    assert obs is not None
    walk = u.robot_path
    path, times = shortcut(snap, walk)
    np.testing.assert_array_equal(path[[0, -1]], walk[[0, -1]])
    assert len(path) <= len(walk) and np.all(np.diff(times) >= 0)
    r = snap.robot_radius
    for a, b in itertools.pairwise(path):
        assert swept_clear(a[0], a[1], b[0], b[1], snap.seg_a, snap.seg_b, r)
    cost = path_feature_counts(snap, path) @ DEFAULT_WEIGHTS
    assert cost <= path_feature_counts(snap, walk) @ DEFAULT_WEIGHTS + 1e-9


def test_one_point_comes_back_as_it_is():
    _, snap = _snapshot("CrowdNav-v0", 0)
    path, times = shortcut(snap, np.array([[1.0, 2.0]]))
    np.testing.assert_array_equal(path, [[1.0, 2.0]])
    np.testing.assert_array_equal(times, [0.0])
