"""CrowdWorld: lattice, masks, continuous collisions, batching, tape, sensing, rewards."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _helpers import hand_scenario, scripted_world

from crowdnav_env import geometry
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.sim.world import (
    HUMAN_COLLISION,
    NO_COLLISION,
    OBSTACLE_COLLISION,
    PERSON_FEATURES,
    Transition,
)

STAY = 32  # default lattice: 16 headings x (0.5, 1.0) + stay
FULL_AHEAD = 16  # speed index 1 (1.0), heading 0 (towards the goal)


def _action_points(world, positions, actions) -> np.ndarray:
    """End points (B, 2) of ``actions`` from ``positions`` (via the public candidate_points)."""
    positions = np.asarray(positions, dtype=float)
    return world.candidate_points(positions)[np.arange(len(positions)), np.asarray(actions)]


def _free_positions(world, rng: np.random.Generator, n: int, clearance: float) -> np.ndarray:
    x0, y0, x1, y1 = world.scenario.bounds
    out = []
    while len(out) < n:
        p = rng.uniform([x0, y0], [x1, y1], (64, 2))
        out.extend(p[world.scenario.static_map.clearance(p) >= clearance])
    return np.asarray(out[:n])


# ------------------------------------------------------------------- lattice and masks
@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-Corridor-v0"])
def test_candidate_points_follow_the_lattice(make_env, env_id):
    env = make_env(env_id, speed_fractions=(0.25, 0.5, 1.0), n_headings=12)
    env.reset(seed=1)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    pos = np.concatenate(
        [u.robot_position[None], _free_positions(u.world, rng, 10, u.scenario.robot_radius)]
    )
    cand = u.world.candidate_points(pos)
    assert cand.shape == (11, 37, 2)
    step = np.array([0.25, 0.5, 1.0]) * u.config.robot_speed * u.config.dt
    dist = np.linalg.norm(cand - pos[:, None], axis=-1)
    np.testing.assert_allclose(dist[:, :-1], np.repeat(step, 12)[None].repeat(11, 0), atol=1e-12)
    np.testing.assert_array_equal(cand[:, -1], pos)  # stay
    to_goal = u.scenario.robot_goal - pos
    to_goal /= np.linalg.norm(to_goal, axis=1, keepdims=True)
    for i in range(3):  # heading 0 of every speed points at the goal
        d = (cand[:, i * 12] - pos) / step[i]
        np.testing.assert_allclose(d, to_goal, atol=1e-12)
    # heading k is 2 pi k / 12 counter-clockwise from the goal direction
    d3 = cand[:, 2 * 12 + 3] - pos  # k = 3: +90 degrees, left of the goal direction
    np.testing.assert_allclose(geometry.cross(to_goal, d3), step[2], atol=1e-12)
    np.testing.assert_allclose(np.einsum("bd,bd->b", to_goal, d3), 0.0, atol=1e-12)
    # env.candidate_points is the batch-of-one version at the current position
    np.testing.assert_array_equal(env.unwrapped.candidate_points(), cand[0])


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-Corridor-v0", "CrowdNav-Mixed-v0"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_masks_reject_blocked_end_points_and_keep_stay(make_env, env_id, seed):
    env = make_env(env_id, speed_fractions=(1.0, 2.0))  # long steps: walls within reach
    env.reset(seed=seed)
    u = env.unwrapped
    world, smap = u.world, u.scenario.static_map
    r = u.scenario.robot_radius
    rng = np.random.default_rng(seed)
    pos = _free_positions(world, rng, 300, r)
    masks = world.action_masks(pos)
    cand = world.candidate_points(pos)
    assert masks.shape == (300, world.lattice.shape[0]) and masks.dtype == bool
    blocked = smap.blocked(cand)
    assert blocked.any(), "test needs candidates inside walls/obstacles or outside"
    assert not (masks & blocked).any()
    # End points closer than the robot radius to a wall are masked too...
    near = smap.clearance(cand) < r
    assert not (masks & near).any()
    # ...and allowed moves keep the whole swept disc clear (sampled along the segment).
    for frac in np.linspace(0.0, 1.0, 9):
        mid = pos[:, None] + frac * (cand - pos[:, None])
        assert np.all(smap.clearance(mid)[masks] >= r - 1e-9)
    # Not everything is masked: masks equal the exact swept-clearance rule.
    seg = smap.segment_clearance(np.broadcast_to(pos[:, None], cand.shape), cand)
    np.testing.assert_array_equal(masks, seg >= r)
    assert masks[:, -1].all(), "staying is allowed in free space"


def test_env_mask_matches_observation_slots(small_env):
    u = small_env.unwrapped
    for _ in range(5):
        obs, *_ = small_env.step(FULL_AHEAD)
        n = u.action_space.n
        np.testing.assert_array_equal(obs[-n:], u.action_masks().astype(np.float32))
        # action_masks returns a copy
        m = u.action_masks()
        m[:] = False
        assert u.action_masks()[-1]


def test_stepping_a_masked_action_is_an_obstacle_collision(make_env):
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=0)
    env.reset(seed=0)
    u = env.unwrapped
    back = 16 + 8  # full speed, heading pi: away from the goal, towards the wall y = -7
    steps = 0
    while u.action_masks()[back]:
        _, _, terminated, _, info = env.step(back)
        assert not terminated and info["collision"] is None
        steps += 1
        assert steps < 30
    assert u.robot_position[1] < -6.0
    _obs, reward, terminated, truncated, info = env.step(back)
    assert terminated and not truncated
    assert info["collision"] == "obstacle" and not info["is_success"]
    assert info["reward_terms"]["collision"] == pytest.approx(-0.25)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    assert info["episode_metrics"]["collision"] == "obstacle"
    # the robot did move there (into the wall's clearance band)
    assert u.scenario.static_map.clearance(u.robot_position[None])[0] < u.scenario.robot_radius


def test_thin_wall_between_collision_free_end_points_is_detected():
    # The step (0.75 m) jumps over a 1 cm wall: both end points are 0.37 m clear of it.
    wall = geometry.box_polygon(0.0, 0.0, 0.01, 4.0)
    s = hand_scenario(robot_start=(-0.375, 0.0), robot_goal=(4.0, 0.0), obstacles=(wall,))
    world = scripted_world(s, robot_speed=3.0)
    p0 = np.array([[-0.375, 0.0]])
    p1 = _action_points(world, p0, [FULL_AHEAD])
    np.testing.assert_allclose(p1, [[0.375, 0.0]], atol=1e-12)
    assert (s.static_map.clearance(np.concatenate([p0, p1])) > 0.3).all()
    assert not world.action_masks(p0)[0, FULL_AHEAD]
    tr = world.transition(p0, np.array([FULL_AHEAD]), np.array([0]))
    assert tr.collision[0] == OBSTACLE_COLLISION
    assert not tr.success[0]
    # Moving away from the wall instead is fine.
    tr = world.transition(p0, np.array([16 + 8]), np.array([0]))
    assert tr.collision[0] == NO_COLLISION


# ----------------------------------------------------------------- continuous collisions
def _crossing_world(person_x: float):
    """A person runs from (x, 2) to (x, -2) in one step; the robot: (-0.125, 0) -> (0.125, 0)."""
    s = hand_scenario(
        human_starts=[(person_x, 2.0)], robot_start=(-0.125, 0.0), robot_goal=(4.0, 0.0)
    )
    frames = np.array([[[person_x, 2.0]], [[person_x, -2.0]], [[person_x, -2.0]]])
    return scripted_world(s, frames, speed_fractions=(1.0,), n_headings=16)


def test_person_crossing_mid_step_is_a_collision():
    world = _crossing_world(0.0)
    p0 = np.array([[-0.125, 0.0]])
    action = np.array([0])  # full speed towards the goal (lattice has one speed here)
    p1 = _action_points(world, p0, action)
    np.testing.assert_allclose(p1, [[0.125, 0.0]], atol=1e-12)
    # Both end configurations are collision free (the person is 2 m away)...
    tape = world.tape
    tape.ensure(1)
    assert np.linalg.norm(tape.positions[0, 0] - p0[0]) > 1.0
    assert np.linalg.norm(tape.positions[1, 0] - p1[0]) > 1.0
    # ...but at mid-step both are at the origin.
    tr = world.transition(p0, action, np.array([0]))
    assert tr.collision[0] == HUMAN_COLLISION
    assert tr.min_gap[0] == pytest.approx(-0.6, abs=1e-9)
    assert not tr.success[0]


def test_person_crossing_far_away_is_not_a_collision():
    world = _crossing_world(3.0)
    tr = world.transition(np.array([[-0.125, 0.0]]), np.array([0]), np.array([0]))
    assert tr.collision[0] == NO_COLLISION
    # closest approach over the step (both move linearly), by dense sampling in time
    s = np.linspace(0.0, 1.0, 200001)[:, None]
    person = np.array([3.0, 2.0]) + s * np.array([0.0, -4.0])
    robot = np.array([-0.125, 0.0]) + s * np.array([0.25, 0.0])
    dense = np.linalg.norm(person - robot, axis=1).min() - 0.6
    assert tr.min_gap[0] == pytest.approx(dense, abs=1e-6)
    assert 2.3 < tr.min_gap[0] < 2.4


def test_continuous_collision_found_on_a_real_tape(make_env):
    """Place the robot so a simulated person grazes it mid-step only, and check it is caught.

    For person j during step t (tape frames t -> t + 1) and a full-speed lattice action
    roughly against the person's motion, the robot start is chosen so that the relative
    motion passes 0.57 m (< 0.6 m = both radii) from the person at mid-step, while at both
    frames every person is clear of the robot.
    """
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=10)
    env.reset(seed=0, options={"scenario_seed": 11})
    world = env.unwrapped.world
    world.tape.ensure(31)
    frames = world.tape.positions
    rr, hr = world.scenario.robot_radius, world.scenario.human_radii
    smap = world.scenario.static_map
    n_head = world.config.n_headings
    d_perp = 0.57
    cases = 0
    for t in range(1, 30):
        for j in range(world.scenario.n_humans):
            a, v = frames[t, j], frames[t + 1, j] - frames[t, j]
            if np.linalg.norm(v) < 0.15:
                continue
            p0 = a - 2.0 * v / np.linalg.norm(v)
            act = None
            for _ in range(20):  # fixed point: the lattice turns with the goal direction
                g = world.scenario.robot_goal - p0
                rel_angle = np.arctan2(-v[1], -v[0]) - np.arctan2(g[1], g[0])
                act = n_head + int(np.rint(rel_angle / (2 * np.pi / n_head))) % n_head
                delta = _action_points(world, p0[None], [act])[0] - p0
                w = v - delta
                nrm = np.array([-w[1], w[0]]) / np.linalg.norm(w)
                p0 = a + 0.5 * w - d_perp * nrm
            p1 = _action_points(world, p0[None], [act])[0]
            mid_gap = np.linalg.norm((a + 0.5 * v) - (p0 + p1) / 2) - hr[j] - rr
            if abs(mid_gap - (d_perp - 0.6)) > 1e-6:
                continue  # did not converge
            gap0 = np.linalg.norm(frames[t] - p0, axis=1) - hr - rr
            gap1 = np.linalg.norm(frames[t + 1] - p1, axis=1) - hr - rr
            if gap0.min() <= 0 or gap1.min() <= 0:
                continue  # an end point already collides: not the case we want
            if smap.clearance(np.stack([p0, p1])).min() < rr + 0.01:
                continue
            tr = world.transition(p0[None], np.array([act]), np.array([t]))
            assert tr.collision[0] == HUMAN_COLLISION, (t, j)
            assert tr.min_gap[0] <= mid_gap + 1e-9
            cases += 1
    assert cases >= 3, "the scenario should offer several grazing configurations"


# ------------------------------------------------------------------- batch consistency
@pytest.mark.parametrize(
    "env_id", ["CrowdNav-v0", "CrowdNav-Corridor-v0", "CrowdNav-DenseCrossing-v0"]
)
def test_batched_calls_equal_row_by_row(make_env, env_id):
    env = make_env(env_id, sensor_range=3.0)
    env.reset(seed=4)
    world = env.unwrapped.world
    rng = np.random.default_rng(1)
    b = 24
    pos = _free_positions(world, rng, b, world.scenario.robot_radius)
    disp = rng.uniform(-0.25, 0.25, (b, 2))
    steps = rng.integers(0, 40, b)
    actions = rng.integers(0, world.lattice.shape[0], b)
    obs, masks = world.observe(pos, disp, steps)
    tr = world.transition(pos, actions, steps)
    rew, _terms = world.rewards(np.full(b, 5.0), tr)
    cm = world.costmap(pos, steps)
    assert obs.shape == (b, world.obs_dim) and obs.dtype == np.float32
    for i in range(b):
        sl = slice(i, i + 1)
        o1, m1 = world.observe(pos[sl], disp[sl], steps[sl])
        np.testing.assert_allclose(o1[0], obs[i], rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(m1[0], masks[i])
        t1 = world.transition(pos[sl], actions[sl], steps[sl])
        for name, got, single in zip(Transition._fields, tr, t1, strict=True):
            np.testing.assert_allclose(single[0], got[i], rtol=1e-12, atol=1e-12, err_msg=name)
        np.testing.assert_array_equal(t1.collision[0], tr.collision[i])
        r1, _ = world.rewards(np.full(1, 5.0), t1)
        assert r1[0] == pytest.approx(rew[i], abs=1e-12)
        np.testing.assert_allclose(world.costmap(pos[sl], steps[sl])[0], cm[i], atol=1e-6)
    # pure: calling again gives the same answer
    obs2, _ = world.observe(pos, disp, steps)
    np.testing.assert_array_equal(obs2, obs)


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-DenseCrossing-v0"])
def test_env_observation_equals_world_observe(make_env, env_id):
    env = make_env(env_id)
    obs, _ = env.reset(seed=2)
    u = env.unwrapped
    rng = np.random.default_rng(2)
    prev = u.robot_position
    for t in range(25):
        vec, mask = u.world.observe(
            u.robot_position[None], (u.robot_position - prev)[None], np.array([t])
        )
        np.testing.assert_array_equal(obs, vec[0])
        np.testing.assert_array_equal(u.action_masks(), mask[0])
        legal = np.flatnonzero(u.action_masks())
        prev = u.robot_position
        obs, _reward, terminated, truncated, _info = env.step(int(rng.choice(legal)))
        if terminated or truncated:
            break


def test_observation_slots_follow_the_documented_frame(make_env):
    env = make_env("CrowdNav-DenseCrossing-v0")
    obs, _ = env.reset(seed=5)
    u = env.unwrapped
    for _ in range(6):
        obs, *_ = env.step(FULL_AHEAD)
    pos, t = u.robot_position, u.step_count
    goal = u.scenario.robot_goal
    ex = (goal - pos) / np.linalg.norm(goal - pos)
    ey = np.array([-ex[1], ex[0]])
    assert obs[0] == pytest.approx(np.linalg.norm(goal - pos), rel=1e-6)
    disp = u.robot_path[-1] - u.robot_path[-2]
    assert obs[1] == pytest.approx(disp @ ex, abs=1e-6)
    assert obs[2] == pytest.approx(disp @ ey, abs=1e-6)
    assert obs[3] == pytest.approx(1 - t / 100, abs=1e-6)
    hp, hv, _ = u.world.tape.frames(np.array([t]))
    rel = hp[0] - pos
    order = np.argsort(np.linalg.norm(rel, axis=1))[:5]
    people = obs[4:34].reshape(5, PERSON_FEATURES)
    for slot, j in enumerate(order):
        x, y, vx, vy, gap, present = people[slot]
        assert present == 1.0
        assert x == pytest.approx(rel[j] @ ex, abs=1e-5)
        assert y == pytest.approx(rel[j] @ ey, abs=1e-5)
        assert vx == pytest.approx(hv[0, j] @ ex, abs=1e-5)
        assert vy == pytest.approx(hv[0, j] @ ey, abs=1e-5)
        assert gap == pytest.approx(np.linalg.norm(rel[j]) - 0.6, abs=1e-5)
    # ray 0 points at the goal; in the open arena it hits the box side or is capped
    rays = obs[34:50]
    assert np.all((rays >= 0) & (rays <= u.config.ray_range))


def test_rays_measure_distance_to_walls():
    s = hand_scenario(robot_start=(0.0, 0.0), robot_goal=(4.0, 0.0), bounds=(-1.0, -2.0, 5.0, 3.0))
    world = scripted_world(s, n_rays=4, ray_range=10.0, k_nearest=0)
    obs, _ = world.observe(np.array([[0.0, 0.0]]), np.zeros((1, 2)), np.array([0]))
    # rays at 0, 90, 180, 270 degrees from the goal direction (+x): right, up, left, down
    np.testing.assert_allclose(obs[0, 4:8], [5.0, 3.0, 1.0, 2.0], atol=1e-6)
    world = scripted_world(s, n_rays=4, ray_range=2.5, k_nearest=0)
    obs, _ = world.observe(np.array([[0.0, 0.0]]), np.zeros((1, 2)), np.array([0]))
    np.testing.assert_allclose(obs[0, 4:8], [2.5, 2.5, 1.0, 2.0], atol=1e-6)


# -------------------------------------------------------------------------------- tape
def test_tape_is_extended_lazily_in_chunks(make_env):
    env = make_env("CrowdNav-v0", tape_chunk=8)
    env.reset(seed=0, options={"scenario_seed": 21})
    u = env.unwrapped
    tape = u.world.tape
    assert not tape.recorded
    assert tape.length <= 1 + 8, "reset must not simulate the whole episode"
    lengths = []
    for _ in range(30):
        _, _, terminated, truncated, _ = env.step(STAY)
        lengths.append(tape.length)
        assert (tape.length - 1) % 8 == 0, "grows in whole chunks"
        assert u.step_count + 1 <= tape.length <= u.step_count + 1 + 8
        if terminated or truncated:
            break
    assert lengths[-1] > lengths[0]
    assert tape.positions.shape == (tape.length, u.scenario.n_humans, 2)
    assert not tape.positions.flags.writeable


def test_tape_frames_do_not_depend_on_extension_order(make_env):
    env_a = make_env("CrowdNav-Corridor-v0", tape_chunk=3)
    env_b = make_env("CrowdNav-Corridor-v0", tape_chunk=16)
    env_a.reset(seed=0, options={"scenario_seed": 5})
    env_b.reset(seed=0, options={"scenario_seed": 5})
    ta, tb = env_a.unwrapped.world.tape, env_b.unwrapped.world.tape
    for t in (1, 4, 9, 20):
        ta.ensure(t)
    tb.ensure(20)
    np.testing.assert_array_equal(ta.positions[:21], tb.positions[:21])
    np.testing.assert_array_equal(ta.velocities[:21], tb.velocities[:21])


def test_robot_visible_tape_is_recorded(make_env):
    env = make_env("CrowdNav-v0", robot_visible=True)
    env.reset(seed=0, options={"scenario_seed": 8})
    tape = env.unwrapped.world.tape
    assert tape.recorded
    assert tape.length == 1
    with pytest.raises(IndexError, match="not recorded"):
        tape.frames(np.array([1]))
    with pytest.raises(IndexError):
        env.unwrapped.world.transition(
            env.unwrapped.robot_position[None], np.array([STAY]), np.array([3])
        )
    for k in range(3):
        env.step(STAY)
        assert tape.length == k + 2
    with pytest.raises(IndexError):
        tape.ensure(tape.length)


# ------------------------------------------------------------------------------ sensing
def test_sensor_range_hides_far_people(make_env):
    rng_cut = 2.5
    env = make_env("CrowdNav-DenseCrossing-v0", sensor_range=rng_cut, k_nearest=8)
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    seen_some = hidden_some = False
    for _ in range(20):
        hp, _, _ = u.world.tape.frames(np.array([u.step_count]))
        d = np.linalg.norm(hp[0] - u.robot_position, axis=1)
        slots = obs[4 : 4 + 8 * PERSON_FEATURES].reshape(8, PERSON_FEATURES)
        present = slots[:, 5]
        assert set(np.unique(present)) <= {0.0, 1.0}
        assert present.sum() == min(8, int((d <= rng_cut).sum()))
        vis = slots[present == 1]
        assert np.all(np.hypot(vis[:, 0], vis[:, 1]) <= rng_cut + 1e-5)
        assert np.all(slots[present == 0] == 0.0), "hidden or padded slots are all zero"
        # nearest first
        np.testing.assert_array_equal(
            np.argsort(np.hypot(vis[:, 0], vis[:, 1]), kind="stable"), np.arange(len(vis))
        )
        seen_some |= bool(present.any())
        hidden_some |= bool((d > rng_cut).any())
        obs, _, terminated, truncated, _ = env.step(FULL_AHEAD)
        if terminated or truncated:
            break
    assert seen_some and hidden_some


def test_sensor_range_on_constructed_case():
    s = hand_scenario(
        human_starts=[(1.0, 0.0), (0.0, 3.0)], robot_start=(0.0, 0.0), robot_goal=(4.0, 0.0)
    )
    world = scripted_world(s, sensor_range=2.0, k_nearest=3, n_rays=0)
    obs, _ = world.observe(np.zeros((1, 2)), np.zeros((1, 2)), np.array([0]))
    slots = obs[0, 4:22].reshape(3, 6)
    np.testing.assert_allclose(slots[0], [1.0, 0.0, 0.0, 0.0, 0.4, 1.0], atol=1e-6)
    np.testing.assert_array_equal(slots[1:], 0.0)
    world = scripted_world(s, sensor_range=5.0, k_nearest=3, n_rays=0)
    obs, _ = world.observe(np.zeros((1, 2)), np.zeros((1, 2)), np.array([0]))
    slots = obs[0, 4:22].reshape(3, 6)
    # the second person is at +90 degrees from the goal direction: robot-frame (0, 3)
    np.testing.assert_allclose(slots[1], [0.0, 3.0, 0.0, 0.0, 2.4, 1.0], atol=1e-6)
    np.testing.assert_array_equal(slots[2], 0.0)


def test_sensor_range_hides_far_people_in_costmap():
    s = hand_scenario(
        human_starts=[(1.0, 0.0), (-1.5, 0.0)], robot_start=(0.0, 0.0), robot_goal=(4.0, 0.0)
    )
    cm_all = scripted_world(s, costmap_size=32, costmap_resolution=0.2).costmap(
        np.zeros((1, 2)), np.array([0])
    )
    cm_near = scripted_world(s, costmap_size=32, costmap_resolution=0.2, sensor_range=1.2).costmap(
        np.zeros((1, 2)), np.array([0])
    )
    ax = (np.arange(32) - 15.5) * 0.2
    rows_ahead = ax > 0
    assert cm_all[0, 1][rows_ahead].any() and cm_all[0, 1][~rows_ahead].any()
    assert cm_near[0, 1][rows_ahead].any() and not cm_near[0, 1][~rows_ahead].any()


# ------------------------------------------------------------------------------ rewards
def _tr(collision=NO_COLLISION, gap=1.0, success=False, goal_distance=3.0) -> Transition:
    return Transition(
        np.zeros((1, 2)),
        np.array([collision], dtype=np.int8),
        np.array([gap]),
        np.array([success]),
        np.array([goal_distance]),
    )


@pytest.mark.parametrize(
    ("tr", "prev", "terms"),
    [
        (
            _tr(success=True, gap=0.5, goal_distance=0.1),
            0.3,
            {"success": 1.0, "collision": 0.0, "discomfort": 0.0, "progress": 0.02},
        ),
        (
            _tr(collision=HUMAN_COLLISION, gap=-0.1, goal_distance=3.0),
            3.25,
            {"success": 0.0, "collision": -0.25, "discomfort": 0.0, "progress": 0.025},
        ),
        (
            _tr(collision=OBSTACLE_COLLISION, gap=0.05),
            3.0,
            {"success": 0.0, "collision": -0.25, "discomfort": 0.0, "progress": 0.0},
        ),
        (
            _tr(gap=0.1, goal_distance=2.0),
            2.25,
            {
                "success": 0.0,
                "collision": 0.0,
                "discomfort": (0.1 - 0.2) * 0.5 * 0.25,
                "progress": 0.025,
            },
        ),
        (
            _tr(gap=0.0, goal_distance=2.5),
            2.25,
            {"success": 0.0, "collision": 0.0, "discomfort": -0.2 * 0.5 * 0.25, "progress": -0.025},
        ),
        (
            _tr(gap=0.2, goal_distance=2.0),
            2.0,
            {"success": 0.0, "collision": 0.0, "discomfort": 0.0, "progress": 0.0},
        ),
        (
            _tr(gap=np.inf, goal_distance=2.0),
            2.5,
            {"success": 0.0, "collision": 0.0, "discomfort": 0.0, "progress": 0.05},
        ),
    ],
    ids=[
        "success",
        "human-collision",
        "obstacle-collision",
        "discomfort",
        "touching",
        "at-threshold",
        "no-people",
    ],
)
def test_rewards_follow_crowdnav(tr, prev, terms):
    world = scripted_world(hand_scenario(), progress_coef=0.1)  # the formula, not the default
    total, got = world.rewards(np.array([prev]), tr)
    assert set(got) == set(terms)
    for k, v in terms.items():
        assert got[k][0] == pytest.approx(v, abs=1e-12), k
    assert total[0] == pytest.approx(sum(terms.values()), abs=1e-12)


def test_reward_options_are_used():
    world = scripted_world(
        hand_scenario(),
        success_reward=10.0,
        collision_penalty=-1.0,
        discomfort_dist=0.5,
        discomfort_penalty_factor=2.0,
        progress_coef=0.0,
        dt=0.1,
    )
    total, terms = world.rewards(
        np.array([3.0, 3.0, 3.0]),
        Transition(
            np.zeros((3, 2)),
            np.array([0, 1, 0], dtype=np.int8),
            np.array([0.3, -0.1, 1.0]),
            np.array([False, False, True]),
            np.array([2.0, 2.0, 0.1]),
        ),
    )
    np.testing.assert_allclose(total, [(0.3 - 0.5) * 2.0 * 0.1, -1.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(terms["progress"], 0.0)


def test_walking_straight_to_the_goal_succeeds(make_env):
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=0)
    env.reset(seed=0)
    total, t = 0.0, 0
    while t < 100:
        _obs, reward, terminated, _truncated, info = env.step(FULL_AHEAD)
        t += 1
        total += reward
        assert info["min_human_distance"] == np.inf
        if terminated:
            break
    assert info["is_success"] and info["collision"] is None
    assert t == 31  # 8 m at 0.25 m per step, success within the robot radius (0.3 m)
    assert info["reward_terms"]["success"] == 1.0
    coef = env.unwrapped.config.progress_coef
    assert reward == pytest.approx(1.0 + coef * 0.25)
    m = info["episode_metrics"]
    assert m["success"] and not m["timeout"] and m["steps"] == 31
    assert m["time_to_goal"] == pytest.approx(31 * 0.25)
    assert m["path_length"] == pytest.approx(31 * 0.25)
    assert m["heading_change"] == pytest.approx(0.0, abs=1e-9)
    # shaping is potential based: its sum is coef * (start distance - final distance)
    assert total == pytest.approx(1.0 + coef * (8.0 - 0.25), abs=1e-9)


def test_world_is_pure(small_env):
    world = small_env.unwrapped.world
    pos = small_env.unwrapped.robot_position[None].copy()
    before = pos.copy()
    a = world.transition(pos, np.array([FULL_AHEAD]), np.array([2]))
    b = world.transition(pos, np.array([FULL_AHEAD]), np.array([2]))
    np.testing.assert_array_equal(pos, before)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_costmap_channels_on_constructed_case():
    wall = geometry.box_polygon(1.5, 0.0, 0.4, 6.0)  # a wall ahead (towards the goal, +x)
    s = hand_scenario(
        human_starts=[(0.0, 1.0)], robot_start=(0.0, 0.0), robot_goal=(1.0, 0.0), obstacles=(wall,)
    )
    frames = np.array([[[0.0, 1.0]], [[0.25, 1.0]]])
    world = scripted_world(s, frames, costmap_size=40, costmap_resolution=0.1)
    world.tape.ensure(1)
    cm = world.costmap(np.zeros((1, 2)), np.array([1]))[0]
    assert cm.shape == (5, 40, 40) and cm.dtype == np.float32
    ax = (np.arange(40) - 19.5) * 0.1
    gx, gy = np.meshgrid(ax, ax, indexing="ij")  # rows +x, columns +y
    np.testing.assert_array_equal(cm[0] == 1, (gx > 1.3) & (gx < 1.7))
    person = np.hypot(gx - 0.25, gy - 1.0) < 0.3
    np.testing.assert_array_equal(cm[1] == 1, person)
    np.testing.assert_allclose(cm[2][person], 1.0)  # vx = 0.25 m / 0.25 s along +x
    np.testing.assert_allclose(cm[3], 0.0, atol=1e-6)
    np.testing.assert_array_equal(cm[4] == 1, np.hypot(gx - 1.0, gy) < 0.3)


def test_config_defaults_match_crowdnav_reward():
    c = CrowdNavConfig()
    assert (
        c.success_reward,
        c.collision_penalty,
        c.discomfort_dist,
        c.discomfort_penalty_factor,
        c.dt,
    ) == (1.0, -0.25, 0.2, 0.5, 0.25)


# ---------------------------------------------- compiled paths vs the numpy references
@pytest.mark.parametrize("family", ["room", "corridor", "circle_crossing"])
def test_static_map_queries_match_geometry_reference(family):
    from crowdnav_env.scenarios import HumanParams, make_scenario

    for seed in range(3):
        s = make_scenario(family, seed, HumanParams(n_humans=0))
        smap = s.static_map
        rng = np.random.default_rng(seed)
        x0, y0, x1, y1 = smap.bounds
        pts = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], (400, 2))
        outside = (pts[:, 0] < x0) | (pts[:, 0] > x1) | (pts[:, 1] < y0) | (pts[:, 1] > y1)
        inside_poly = geometry.points_in_polygons(
            pts, smap.edge_a, smap.edge_b, smap.edge_ids, len(s.obstacles)
        ).any(-1)
        np.testing.assert_array_equal(smap.blocked(pts), outside | inside_poly)
        ref = geometry.point_segment_distance(pts, smap.seg_a, smap.seg_b).min(-1)
        np.testing.assert_allclose(
            smap.clearance(pts), np.where(outside | inside_poly, 0, ref), atol=1e-12
        )
        q = pts + rng.uniform(-1, 1, pts.shape)
        ref = geometry.segment_segment_distance(pts, q, smap.seg_a, smap.seg_b).min(-1)
        np.testing.assert_allclose(smap.segment_clearance(pts, q), ref, atol=1e-12)
        # points (..., 2) of any leading shape
        assert smap.blocked(pts.reshape(20, 20, 2)).shape == (20, 20)


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-Corridor-v0"])
def test_observed_rays_match_geometry_reference(make_env, env_id):
    env = make_env(env_id, n_rays=12, ray_range=3.0)
    env.reset(seed=6)
    world = env.unwrapped.world
    rng = np.random.default_rng(6)
    pos = _free_positions(world, rng, 200, world.scenario.robot_radius)
    obs, _ = world.observe(pos, np.zeros_like(pos), np.zeros(200, dtype=int))
    k = world.config.k_nearest
    rays = obs[:, 4 + 6 * k : 4 + 6 * k + 12]
    goal = world.scenario.robot_goal
    heading = np.arctan2(goal[1] - pos[:, 1], goal[0] - pos[:, 0])
    ang = heading[:, None] + 2 * np.pi * np.arange(12) / 12
    dirs = np.stack([np.cos(ang), np.sin(ang)], -1)
    smap = world.scenario.static_map
    ref = geometry.ray_segment_distance(pos, dirs, smap.seg_a, smap.seg_b, 3.0)
    np.testing.assert_allclose(rays, ref, atol=1e-5)
    assert (rays < 3.0).any() and (rays == np.float32(3.0)).any()


@pytest.mark.parametrize("env_id", ["CrowdNav-DenseCrossing-v0", "CrowdNav-Corridor-v0"])
def test_transition_gaps_match_geometry_reference(make_env, env_id):
    env = make_env(env_id)
    env.reset(seed=8)
    world = env.unwrapped.world
    rng = np.random.default_rng(8)
    b = 300
    pos = _free_positions(world, rng, b, world.scenario.robot_radius)
    steps = rng.integers(0, 50, b)
    actions = rng.integers(0, world.lattice.shape[0], b)
    tr = world.transition(pos, actions, steps)
    world.tape.ensure(int(steps.max()) + 1)
    hp = world.tape.positions
    p1 = _action_points(world, pos, actions)
    np.testing.assert_allclose(tr.positions, p1, atol=1e-12)
    d, _ = geometry.moving_points_min_distance(
        hp[steps] - pos[:, None], hp[steps + 1] - p1[:, None]
    )
    gap = (d - world.scenario.human_radii - world.scenario.robot_radius).min(-1)
    np.testing.assert_allclose(tr.min_gap, gap, atol=1e-9)
    static_ok = world.scenario.static_map.segment_clearance(pos, p1) >= world.scenario.robot_radius
    expect = np.where(
        ~static_ok, OBSTACLE_COLLISION, np.where(gap < 0, HUMAN_COLLISION, NO_COLLISION)
    )
    np.testing.assert_array_equal(tr.collision, expect)
    np.testing.assert_allclose(
        tr.goal_distance, np.linalg.norm(world.scenario.robot_goal - p1, axis=1), atol=1e-12
    )
    assert (tr.collision == HUMAN_COLLISION).any() and (tr.collision == NO_COLLISION).any()


# ------------------------------------------------------------------- the simulated crowd
@pytest.mark.parametrize(
    ("env_id", "options"),
    [
        ("CrowdNav-v0", {"n_humans": 20}),
        ("CrowdNav-Corridor-v0", {"n_humans": 20}),
        ("CrowdNav-v0", {"n_humans": 12, "randomize_attributes": True}),
    ],
)
def test_crowd_stays_out_of_walls_and_does_not_pass_through_people(make_env, env_id, options):
    env = make_env(env_id, **options)
    for seed in range(3):
        env.reset(seed=seed)
        s, tape = env.unwrapped.scenario, env.unwrapped.world.tape
        tape.ensure(100)
        pos = tape.positions
        r = s.human_radii
        smap = s.static_map
        for t in range(0, 101, 2):
            p = pos[t]
            assert not smap.blocked(p).any(), f"a person is inside an obstacle at frame {t}"
            clear = geometry.point_segment_distance(p, smap.edge_a, smap.edge_b).min(-1)
            assert np.all(clear >= r - 0.02), f"a person overlaps a wall at frame {t}"
            d = np.linalg.norm(p[:, None] - p[None], axis=-1)
            np.fill_diagonal(d, np.inf)
            assert np.all(d >= 0.5 * (r[:, None] + r[None])), f"people pass through at {t}"
        # they do walk (the tape is not frozen), at most at the speed cap (1.3 x preferred)
        v = np.linalg.norm(tape.velocities[1:101], axis=-1)
        assert v.max() > 0.5
        assert np.all(v <= 1.3 * s.human_speeds + 1e-6)
        # velocities are the frame displacements
        np.testing.assert_allclose(
            tape.velocities[1:101] * env.unwrapped.config.dt, np.diff(pos[:101], axis=0), atol=1e-9
        )


def test_standing_groups_stay_put(make_env):
    env = make_env("CrowdNav-v0", n_humans=10, scenario_options={"group_fraction": 0.5})
    env.reset(seed=0)
    s, tape = env.unwrapped.scenario, env.unwrapped.world.tape
    tape.ensure(100)
    standing = s.human_speeds == 0
    assert standing.sum() == 5
    drift = np.linalg.norm(tape.positions[:, standing] - s.human_starts[standing], axis=-1)
    assert drift.max() < 0.2
    walked = np.linalg.norm(tape.positions[:, ~standing] - s.human_starts[~standing], axis=-1)
    assert walked.max() > 2.0


def test_transition_rewards_equal_rewards_from_start_distance(make_env):
    """The fused reward of transition() is world.rewards() with progress from the start."""
    env = make_env("CrowdNav-v0", n_humans=8)
    env.reset(seed=3)
    world = env.unwrapped.world
    rng = np.random.default_rng(0)
    pos = rng.uniform(-5, 5, size=(500, 2))
    actions = rng.integers(0, env.action_space.n, size=500)
    steps = rng.integers(0, 40, size=500)
    tr = world.transition(pos, actions, steps)
    start = np.linalg.norm(env.unwrapped.scenario.robot_goal - pos, axis=1)
    total, terms = world.rewards(start, tr)
    np.testing.assert_allclose(tr.reward, total, atol=1e-12)
    for k, name in enumerate(("success", "collision", "discomfort", "progress")):
        np.testing.assert_allclose(tr.reward_terms[:, k], terms[name], atol=1e-12)
    assert (tr.collision > 0).any() and (terms["discomfort"] < 0).any()


def test_tape_views_are_read_only_and_follow_the_growing_tape():
    env = gym.make("CrowdNav-CircleCrossing-v0")
    env.reset(seed=0)
    tape = env.unwrapped.world.tape
    first = tape.positions
    assert not first.flags.writeable and len(first) == tape.length
    assert tape.positions is first  # the same view while the tape has not grown
    tape.ensure(tape.length + 20)
    grown = tape.positions
    assert len(grown) == tape.length > len(first)
    np.testing.assert_array_equal(grown[: len(first)], first)
    pos, vel, head = tape.frames(np.arange(tape.length))
    np.testing.assert_array_equal(grown, pos)
    np.testing.assert_array_equal(tape.velocities, vel)
    np.testing.assert_array_equal(tape.headings, head)


def test_crowd_shapes_are_frictionless_and_inelastic():
    """The crowd simulator relies on pymunk's shape defaults (friction 0, elasticity 0)."""
    from crowdnav_env.scenarios import make_scenario
    from crowdnav_env.sim.crowd import CrowdSimulator

    sim = CrowdSimulator(make_scenario("room", 3), 0.25)
    shapes = sim._space.friction_and_elasticity()
    assert len(shapes) == len(sim.scenario.obstacles) + sim.scenario.n_humans
    assert shapes == [(0.0, 0.0)] * len(shapes)


def test_discs_added_in_one_kernel_call_equal_cffi_calls():
    """The compiled disc construction (cpVect passed as two doubles) builds the same space
    as pymunk's cffi calls: the same rows and the same 50-person frames full of contacts."""
    from crowdnav_env.scenarios import HumanParams, make_scenario
    from crowdnav_env.sim.chipmunk import NATIVE_DISCS, CrowdSpace
    from crowdnav_env.sim.crowd import CrowdSimulator

    assert NATIVE_DISCS  # the machines CI runs on
    scenario = make_scenario("room", 5, HumanParams(n_humans=50))
    frames = []
    for native in (True, False):
        sim = CrowdSimulator(scenario, 0.25)
        starts = np.array(scenario.human_starts)
        space = CrowdSpace(scenario.obstacles, starts, sim.radii, native_discs=native)
        np.testing.assert_array_equal(space.records[space.rows, :2], starts)  # read from C
        assert space.friction_and_elasticity() == [(0.0, 0.0)] * (len(scenario.obstacles) + 50)
        sim._space = space
        out = np.zeros((60, 50, 2)), np.zeros((60, 50, 2)), np.zeros((60, 50))
        sim.run(*out, 0, 60)
        frames.append((sim._space.rows.copy(), *out))
    for a, b in zip(*frames, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.abs(np.diff(frames[0][1], axis=0)).max() > 0.05  # people moved


def test_boxes_added_in_one_kernel_call_equal_pymunks_polygons():
    """``chipmunk_kernels.add_boxes`` (``cpPolyShapeNewRaw`` on corners it orders itself)
    makes the shapes ``cpPolyShapeNew`` makes from counter-clockwise boxes: the same
    vertices in the same order, bounding boxes, friction and elasticity (random rotated
    boxes, axis-aligned ones with tied corners, and the room's walls)."""
    from pymunk._chipmunk import ffi, lib

    from crowdnav_env.scenarios.room import _walls
    from crowdnav_env.sim import chipmunk, chipmunk_kernels

    rng = np.random.default_rng(7)
    boxes = [
        geometry.box_polygon(*rng.uniform(-5, 5, 2), *rng.uniform(0.1, 3, 2), angle)
        for angle in [*rng.uniform(0, 2 * np.pi, 400), *[0.0, np.pi / 2, np.pi, np.pi / 4] * 25]
    ]
    corners = np.array([*boxes, *_walls(5.0)])
    space, static = chipmunk_kernels.new_space(
        10, chipmunk.CONTACT_SOLVER or 0, chipmunk.SPACE_CALLS
    )
    shapes = np.zeros(len(corners), dtype=np.int64)
    chipmunk_kernels.add_boxes(space, static, corners, shapes, *chipmunk.BOX_CALLS)
    body, identity = ffi.cast("cpBody *", static), (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    for box, address in zip(corners, shapes.tolist(), strict=True):
        want = lib.cpPolyShapeNew(body, 4, box.tolist(), identity, 0.0)
        got = ffi.cast("cpShape *", address)
        lib.cpShapeCacheBB(want)
        assert lib.cpPolyShapeGetCount(got) == lib.cpPolyShapeGetCount(want) == 4
        for i in range(4):
            v, w = lib.cpPolyShapeGetVert(got, i), lib.cpPolyShapeGetVert(want, i)
            assert (v.x, v.y) == (w.x, w.y)
        a, b = lib.cpShapeGetBB(got), lib.cpShapeGetBB(want)
        assert (a.l, a.b, a.r, a.t) == (b.l, b.b, b.r, b.t)
        assert lib.cpShapeGetFriction(got) == lib.cpShapeGetFriction(want) == 0.0
        assert lib.cpShapeGetElasticity(got) == lib.cpShapeGetElasticity(want) == 0.0
        lib.cpShapeFree(want)
    chipmunk_kernels.free_space(space, shapes, np.array([static]), *chipmunk.FREE_CALLS)


@pytest.mark.parametrize("family", ["circle_crossing", "room", "corridor"])
def test_crowd_run_equals_frame_by_frame_steps(family):
    """``CrowdSimulator.run`` (many frames in one compiled call) equals as many ``step``
    calls, with and without a robot to avoid."""
    from crowdnav_env.scenarios import HumanParams, make_scenario
    from crowdnav_env.sim.crowd import CrowdSimulator

    scenario = make_scenario(family, 11, HumanParams(n_humans=12))
    robot = np.array([0.2, -0.1])
    for robot_position in (None, robot):
        sim, twin = CrowdSimulator(scenario, 0.25), CrowdSimulator(scenario, 0.25)
        h = scenario.n_humans
        pos, vel, head = np.zeros((50, h, 2)), np.zeros((50, h, 2)), np.zeros((50, h))
        sim.run(pos, vel, head, 10, 50, robot_position=robot_position)
        for t in range(10, 50):
            p, v, a = twin.step(robot_position=robot_position)
            np.testing.assert_array_equal(pos[t], p)
            np.testing.assert_array_equal(vel[t], v)
            np.testing.assert_array_equal(head[t], a)
        assert not pos[:10].any()  # frames outside [start, stop) are not written


@pytest.mark.parametrize("family", ["room", "corridor"])
def test_crowd_copies_continue_exactly_in_dense_crowds(family):
    """A copy of a simulator (an env copy for exact rollouts) continues exactly as the
    original, with and without a robot to avoid, even in a 50-person crowd full of contacts.
    (pymunk's own space copies did not: 59 of 128 such scenarios drifted, up to 0.28 m
    within 20 s.)"""
    import copy

    from crowdnav_env.scenarios import HumanParams, make_scenario
    from crowdnav_env.sim.crowd import CrowdSimulator

    robot = np.array([0.3, 0.2])
    for seed in range(4):
        sim = CrowdSimulator(make_scenario(family, seed, HumanParams(n_humans=50)), 0.25)
        for t in range(40):
            sim.step(robot_position=robot if t % 2 else None)
        twin = copy.deepcopy(sim)
        for t in range(80):
            robot_position = robot if t % 3 else None
            for a, b in zip(sim.step(robot_position), twin.step(robot_position), strict=True):
                np.testing.assert_array_equal(a, b)
