"""The compiled kernels agree with the pure-numpy reference (tests/reference.py)."""

from __future__ import annotations

import numpy as np
import pytest
import reference


def _batch(env, n, seed):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = env.unwrapped.scenario.bounds
    pos = rng.uniform([x0, y0], [x1, y1], size=(n, 2))
    disp = rng.normal(0.0, 0.15, size=(n, 2))
    steps = rng.integers(0, 60, size=n)
    actions = rng.integers(0, env.action_space.n, size=n)
    return pos, disp, steps, actions


@pytest.mark.parametrize(
    ("scenario", "options"),
    [
        ("room", {"n_humans": 8}),
        ("room", {"n_humans": 3, "k_nearest": 6, "sensor_range": 3.0}),
        ("circle_crossing", {"n_humans": 12, "k_nearest": 4}),
        ("corridor", {"n_humans": 10, "n_rays": 7, "ray_range": 2.5}),
        ("square_crossing", {"n_humans": 0}),
    ],
)
def test_observe_and_transition_match_the_numpy_reference(make_env, scenario, options):
    env = make_env("CrowdNav-v0", scenario=scenario, **options)
    env.reset(seed=11)
    world = env.unwrapped.world
    pos, disp, steps, actions = _batch(env, 2000, seed=5)
    world.tape.ensure(61)

    obs, masks = world.observe(pos, disp, steps)
    ref_obs, ref_masks = reference.observe(world, pos, disp, steps)
    np.testing.assert_array_equal(masks, ref_masks)
    np.testing.assert_allclose(obs, ref_obs, atol=1e-5, rtol=1e-6)
    assert 0.0 < masks.mean() <= 1.0

    tr = world.transition(pos, actions, steps)
    ref = reference.transition(world, pos, actions, steps)
    np.testing.assert_allclose(tr.positions, ref.positions, atol=1e-12)
    np.testing.assert_array_equal(tr.collision, ref.collision)
    np.testing.assert_allclose(tr.min_gap, ref.min_gap, atol=1e-9)
    np.testing.assert_array_equal(tr.success, ref.success)
    np.testing.assert_allclose(tr.goal_distance, ref.goal_distance, atol=1e-12)


@pytest.mark.parametrize(
    ("scenario", "options"),
    [
        ("room", {"n_humans": 8, "costmap_size": 40}),
        ("circle_crossing", {"n_humans": 20, "costmap_size": 33, "costmap_resolution": 0.1}),
        ("corridor", {"n_humans": 10, "sensor_range": 2.0, "costmap_size": 24}),
        ("square_crossing", {"n_humans": 0, "costmap_size": 16, "costmap_resolution": 0.5}),
    ],
)
def test_costmap_matches_the_numpy_reference(make_env, scenario, options):
    env = make_env("CrowdNav-v0", scenario=scenario, observation="dict", **options)
    env.reset(seed=11)
    world = env.unwrapped.world
    pos, _, steps, _ = _batch(env, 500, seed=5)
    world.tape.ensure(61)
    # Rows on top of people too, so that the people channels are not all empty.
    hp = world.tape.positions[steps]
    if hp.shape[1]:
        pos[::2] = hp[::2, 0] + 0.1
    got, ref = world.costmap(pos, steps), reference.costmap(world, pos, steps)
    assert got.dtype == ref.dtype == np.float32 and got.shape == ref.shape
    np.testing.assert_array_equal(got[:, [0, 1, 4]], ref[:, [0, 1, 4]])
    np.testing.assert_allclose(got[:, 2:4], ref[:, 2:4], atol=1e-6)
    if hp.shape[1]:
        assert ref[:, 1].sum() > 0 and np.abs(ref[:, 2:4]).sum() > 0


@pytest.mark.parametrize("seed", range(6))
def test_static_map_queries_equal_their_unfused_forms(seed):
    """``clearance`` and ``free_grid`` (fused / bounding-box kernels) give exactly the values
    of the point-by-point forms: nearest-segment distance, 0 where blocked, then ``>=``."""
    from crowdnav_env.geometry import box_polygon
    from crowdnav_env.geometry_kernels import point_clearance, points_blocked
    from crowdnav_env.static_map import StaticMap

    rng = np.random.default_rng(seed)
    half = rng.uniform(2.0, 8.0)
    polys = tuple(
        box_polygon(*rng.uniform(-half, half, 2), *rng.uniform(0.2, 3.0, 2), rng.uniform(0, 3))
        for _ in range(rng.integers(0, 7))
    )
    if seed == 5:  # a triangle sticking out of the box and a tiny sliver
        polys += (np.array([[half - 0.5, 0.0], [half + 1.0, 0.2], [half - 0.2, 1.0]]),)
        polys += (np.array([[0.0, 0.0], [1e-9, 0.0], [0.0, 1e-9]]),)
    smap = StaticMap(polys, np.array([-half, -half, half, half * rng.uniform(0.5, 1.0)]))
    pts = rng.uniform(-half - 1, half + 1, size=(3000, 2))
    d = point_clearance(pts, smap.seg_a, smap.seg_b)
    blocked = points_blocked(pts, smap.bounds, smap.edge_a, smap.edge_b, smap._poly_start)
    np.testing.assert_array_equal(smap.clearance(pts), np.where(blocked, 0.0, d))
    for inflate, res in ((0.375, 0.15), (0.05, 0.1), (1.3, 0.23), (1e-6, 0.4), (0.0, 0.3)):
        free, xs, ys = smap.free_grid(inflate, res)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        np.testing.assert_array_equal(free, smap.clearance(grid) >= inflate)
