"""The time-aware RRT* planner and the replanning expert."""

from __future__ import annotations

import numpy as np
import pytest

from crowdnav_env import geometry_kernels
from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.planning import RRTStarConfig, RRTStarExpert, plan, point_along


def _snap(make_env, env_id="CrowdNav-v0", seed=0, **kw):
    env = make_env(env_id, **kw)
    env.reset(options={"scenario_seed": seed})
    return env, CrowdSnapshot.from_env(env)


def test_plan_is_deterministic_for_a_seed_and_varies_across_seeds(make_env):
    env, snap = _snap(make_env)
    start = env.unwrapped.robot_position
    a, b = plan(snap, start, seed=3), plan(snap, start, seed=3)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.cost == b.cost
    c = plan(snap, start, seed=4)
    assert not np.array_equal(a.path, c.path)


@pytest.mark.parametrize("scenario_seed", [0, 1, 2, 5])
def test_plan_reaches_the_goal_with_statically_clear_edges(make_env, scenario_seed):
    env, snap = _snap(make_env, seed=scenario_seed)
    p = plan(snap, env.unwrapped.robot_position, seed=0)
    assert p.reached_goal
    np.testing.assert_allclose(p.path[0], env.unwrapped.robot_position)
    assert np.linalg.norm(p.path[-1] - snap.goal) <= RRTStarConfig().goal_tolerance
    clear = geometry_kernels.segment_clearance(
        p.path[:-1].copy(), p.path[1:].copy(), snap.seg_a, snap.seg_b
    )
    assert np.all(clear >= snap.robot_radius)
    # Arrival times are path length / speed.
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(p.path, axis=0), axis=1))])
    np.testing.assert_allclose(p.times, arc / snap.robot_speed, atol=1e-9)
    # The planner's integral agrees with a fine re-integration of the same cost.
    assert p.true_cost(snap) == pytest.approx(p.cost, rel=0.02)


def test_more_samples_do_not_make_plans_worse_on_average(make_env):
    env, snap = _snap(make_env, seed=4)
    start = env.unwrapped.robot_position
    few = np.mean([plan(snap, start, RRTStarConfig(n_samples=200), seed=s).cost for s in range(4)])
    many = np.mean(
        [plan(snap, start, RRTStarConfig(n_samples=1500), seed=s).cost for s in range(4)]
    )
    assert many <= few


def test_plan_avoids_a_person_standing_on_the_straight_line(make_env):
    env, snap = _snap(make_env, "CrowdNav-CircleCrossing-v0", n_humans=0)
    mid = (env.unwrapped.robot_position + snap.goal) / 2
    blocked = CrowdSnapshot(
        goal=snap.goal,
        robot_radius=snap.robot_radius,
        robot_speed=snap.robot_speed,
        seg_a=snap.seg_a,
        seg_b=snap.seg_b,
        bounds=snap.bounds,
        people_pos=mid[None],
        people_vel=np.zeros((1, 2)),
        people_heading=np.zeros(1),
        people_radius=np.array([0.3]),
        static_map=snap.static_map,
    )
    p = plan(blocked, env.unwrapped.robot_position, seed=0)
    assert p.reached_goal
    dense = np.concatenate(
        [np.linspace(a, b, 20) for a, b in zip(p.path[:-1], p.path[1:], strict=True)]
    )
    assert np.min(np.linalg.norm(dense - mid, axis=1)) >= 0.6 + 0.05 - 1e-9


def test_point_along_a_polyline():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(point_along(path, np.array([0.2, 0.1]), 0.25), [0.45, 0.0])
    np.testing.assert_allclose(point_along(path, np.array([0.9, 0.0]), 0.25), [1.0, 0.15])
    np.testing.assert_allclose(point_along(path, np.array([1.0, 0.9]), 0.25), [1.0, 1.0])


@pytest.mark.parametrize("env_id", ["CrowdNav-CircleCrossing-v0", "CrowdNav-v0"])
def test_expert_reaches_the_goal(make_env, env_id):
    env = make_env(env_id)
    expert = RRTStarExpert(env)
    successes = 0
    for i in range(4):
        obs, _ = env.reset(options={"scenario_seed": 2_000_000 + i})
        expert.reset(env)
        while True:
            action, _ = expert.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                successes += info["is_success"]
                break
        assert expert.n_plans >= 2  # it replans
    assert successes >= 3


def test_expert_reads_only_the_current_frame_of_the_tape(make_env, monkeypatch):
    """The expert sees positions and velocities now: it never asks the tape for the future."""
    env = make_env("CrowdNav-CircleCrossing-v0")
    obs, _ = env.reset(options={"scenario_seed": 7})
    expert = RRTStarExpert(env)
    tape = env.unwrapped.world.tape
    asked: list[int] = []
    real = tape.frames

    def spy(steps):
        asked.append(int(np.max(steps)))
        return real(steps)

    for _ in range(12):
        monkeypatch.setattr(tape, "frames", spy)
        action, _ = expert.predict(obs)
        monkeypatch.setattr(tape, "frames", real)
        assert max(asked) <= env.unwrapped.step_count
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert asked


def test_expert_is_deterministic(make_env):
    def run():
        env = make_env("CrowdNav-v0")
        obs, _ = env.reset(options={"scenario_seed": 11})
        expert, actions = RRTStarExpert(env), []
        for _ in range(30):
            a, _ = expert.predict(obs)
            actions.append(a)
            obs, _, te, tr, _ = env.step(a)
            if te or tr:
                break
        return actions

    assert run() == run()


def test_bad_settings_raise():
    with pytest.raises(ValueError, match="n_samples"):
        RRTStarConfig(n_samples=0)
    with pytest.raises(ValueError, match="goal_bias"):
        RRTStarConfig(goal_bias=1.0)
    with pytest.raises(ValueError, match="replan_every"):
        RRTStarExpert(replan_every=0)
    with pytest.raises(ValueError, match="weights"):
        RRTStarExpert(weights=np.array([1.0, 1.0, 1.0]))
