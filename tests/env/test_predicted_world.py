"""The predicted world: the people the robot sees now, walking on at constant velocity."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import crowdnav_env  # noqa: F401
from crowdnav_env.features import CrowdSnapshot, segment_feature_counts_on_tape
from crowdnav_env.sim.predicted import PredictedTape, predicted_world
from crowdnav_env.sim.world import CrowdWorld


def _walk(env, seed, steps):
    """Reset to ``seed`` and take ``steps`` random allowed moves (stops at the episode's end)."""
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))
        if term or trunc:
            obs, _ = env.reset(seed=seed)
    return obs


def _world(env):
    u = env.unwrapped
    snap = CrowdSnapshot.from_env(env)
    return predicted_world(snap, u.scenario, u.config, u.horizon, u.step_count)


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-DenseCrossing-v0"])
@pytest.mark.parametrize("steps", [0, 7])
def test_its_first_frame_is_the_robots_own_observation(env_id, steps):
    """At the snapshot's frame the predicted world observes exactly what the env does (the
    observation, its mask, the costmap): same kernels, same people, same radii."""
    env = gym.make(env_id, observation="dict")
    for seed in range(3):
        obs = _walk(env, seed, steps)
        u = env.unwrapped
        world = _world(env)
        at = (u.robot_position[None], u.last_displacement[None], np.array([u.step_count]))
        vec, masks = world.observe(*at)
        np.testing.assert_array_equal(vec[0], obs["vector"])
        np.testing.assert_array_equal(masks[0], u.action_masks())
        costmap = world.costmap(at[0], at[2])
        np.testing.assert_array_equal(costmap[0], obs["costmap"])


def test_it_never_reads_the_crowds_future():
    """Its forecast is a function of the current frame only: the env's later frames can be
    anything. People move in straight lines at their velocity of now."""
    env = gym.make("CrowdNav-v0")
    _walk(env, 3, 5)
    u = env.unwrapped
    t = u.step_count
    world = _world(env)
    assert isinstance(world.tape, PredictedTape) and world.tape is not u.world.tape
    tape = u.world.tape
    tape.ensure(t + 20)
    pos = np.repeat(u.robot_position[None], 3, axis=0)
    steps = np.array([t, t + 5, t + 12])
    before = world.observe(pos, np.zeros((3, 2)), steps)[0]
    tape._pos[t + 1 :] = np.nan  # the real future, spoilt
    again = _world(env).observe(pos, np.zeros((3, 2)), steps)[0]
    np.testing.assert_array_equal(before, again)
    snap = CrowdSnapshot.from_env(env)
    np.testing.assert_allclose(
        world.tape.positions[t + 8], snap.people_pos + 8 * u.config.dt * snap.people_vel
    )
    np.testing.assert_array_equal(world.tape.velocities[t + 8], snap.people_vel)


def test_transitions_and_feature_counts_work_on_the_forecast():
    """Collisions and feature counts of the tape world run unchanged on the forecast: a robot
    standing in a predicted person's way is hit, and the counts of a batch of segments
    match their one-at-a-time sums."""
    env = gym.make("CrowdNav-CircleCrossing-v0")
    env.reset(seed=0)
    u = env.unwrapped
    world = _world(env)
    tape = world.tape
    person = 0
    k = 6  # put the robot where person 0 will be in k frames
    spot = tape.positions[u.step_count + k, person]
    stay = len(world.lattice) - 1
    tr = world.transition(spot[None], np.array([stay]), np.array([u.step_count + k - 1]))
    assert tr.collision[0] == 1
    starts = np.repeat(u.robot_position[None], 4, axis=0)
    ends = world.candidate_points(u.robot_position[None])[0][:4]
    counts = segment_feature_counts_on_tape(
        world.scenario, tape, starts, ends, np.full(4, u.step_count)
    )
    one = [
        segment_feature_counts_on_tape(world.scenario, tape, s[None], e[None], [u.step_count])[0]
        for s, e in zip(starts, ends, strict=True)
    ]
    np.testing.assert_allclose(counts, one, rtol=1e-12)


def test_bad_input_is_refused():
    env = gym.make("CrowdNav-v0")
    env.reset(seed=0)
    u = env.unwrapped
    snap = CrowdSnapshot.from_env(env)
    with pytest.raises(ValueError, match="velocities0 must be"):
        PredictedTape(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros(3), 0.25, 0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        PredictedTape(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3), 0.0, 0)
    with pytest.raises(ValueError, match="human_radii must be"):
        CrowdWorld(u.scenario, u.world.tape, u.config, u.horizon, human_radii=np.ones(1))
    env.reset(seed=1)
    with pytest.raises(ValueError, match="another episode"):
        predicted_world(snap, env.unwrapped.scenario, u.config, u.horizon, 0)
