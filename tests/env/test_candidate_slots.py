"""The per-candidate observation slots: the goal-distance field (``crowdnav_env.geodesic``)
behind ``cost_to_go`` and the people gaps behind ``predicted_gaps``, in the envs and the
learners."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crowdnav_env  # noqa: F401
from crowdnav_env.geodesic import GoalDistanceField
from crowdnav_env.geometry import box_polygon
from crowdnav_env.safety import SafetyShield
from crowdnav_env.static_map import StaticMap
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.common.observations import with_candidate_slots
from tests.reference import goal_distance

ROOM = "crowdnav/room/rrtstar-v0"


def _wall_map() -> StaticMap:
    """A 6 x 6 m box with a wall from the bottom side up to y = 1 at x = 0."""
    wall = box_polygon(0.0, -1.0, 0.2, 4.0)
    return StaticMap((wall,), np.array([-3.0, -3.0, 3.0, 3.0]))


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-Corridor-v0"])
def test_field_equals_scipy_dijkstra_on_the_same_graph(env_id):
    env = gym.make(env_id)
    for seed in range(3):
        env.reset(seed=seed)
        sc = env.unwrapped.scenario
        field = GoalDistanceField.build(sc.static_map, sc.robot_goal, sc.robot_radius)
        free, _, _ = sc.static_map.free_grid(sc.robot_radius, 0.1)
        ref = goal_distance(free, field.origin, field.cell, np.asarray(sc.robot_goal))
        assert np.isfinite(field.dist).sum() > 0.5 * free.sum()
        np.testing.assert_array_equal(np.isinf(field.dist), np.isinf(ref))
        fin = np.isfinite(ref)
        np.testing.assert_allclose(field.dist[fin], ref[fin], rtol=1e-12, atol=1e-12)


def test_field_is_euclidean_in_the_open_and_goes_around_a_wall():
    empty = StaticMap((), np.array([-3.0, -3.0, 3.0, 3.0]))
    goal = np.array([2.0, 0.0])
    pts = np.random.default_rng(0).uniform(-2.5, 2.5, (500, 2))
    euclid = np.linalg.norm(pts - goal, axis=1)
    d = GoalDistanceField.build(empty, goal, 0.3)(pts)
    assert np.all(d >= euclid - 1e-9)
    far = euclid > 1.0
    assert np.all(d[far] <= 1.03 * euclid[far] + 0.1)
    # Behind the wall: the path must pass over its top end (x = 0, y = 1 + radius).
    walled = GoalDistanceField.build(_wall_map(), goal, 0.3)
    start = np.array([[-2.0, 0.0]])
    corner = np.array([0.0, 1.1 + 0.3])
    detour = np.linalg.norm(start[0] - corner) + np.linalg.norm(corner - goal)
    got = float(walled(start)[0])
    assert detour - 0.05 <= got <= 1.05 * detour
    assert got > 4.0 + 0.5  # far longer than the straight 4 m


def test_field_is_infinite_where_cut_off():
    # A wall across the whole box: the left half cannot reach the goal on the right.
    wall = box_polygon(0.0, 0.0, 0.2, 6.0)
    smap = StaticMap((wall,), np.array([-3.0, -3.0, 3.0, 3.0]))
    field = GoalDistanceField.build(smap, np.array([2.0, 0.0]), 0.3)
    got = field(np.array([[-2.0, 0.0], [1.0, 1.0]]))
    assert np.isinf(got[0]) and np.isfinite(got[1])


def test_env_slots_space_and_checker():
    env = gym.make("CrowdNav-v0", cost_to_go=True)
    flat = gym.make("CrowdNav-v0")
    base = env.unwrapped
    n = base.config.n_actions
    assert env.observation_space.shape == (flat.observation_space.shape[0] + n + 1,)
    check_env(base, skip_render_check=True)
    obs, _ = env.reset(seed=5)
    ref, _ = flat.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(30):
        stop = base.mask_slice.stop
        np.testing.assert_array_equal(obs[:stop], ref)
        assert env.observation_space.contains(obs)
        # The slots are the field's values at the robot and at the candidate points.
        field = base.world.goal_distance
        here = field(base.robot_position[None])[0]
        assert obs[stop] == pytest.approx(min(here, 100.0), rel=1e-6)
        there = field(base.candidate_points())
        expect = np.clip((there - here) / base.world.max_step, -2.0, 2.0)
        np.testing.assert_allclose(obs[stop + 1 :], expect, atol=1e-5)
        a = int(rng.choice(np.flatnonzero(base.action_masks())))
        obs, _, term, trunc, _ = env.step(a)
        ref, _, _, _, _ = flat.step(a)
        if term or trunc:
            break


@pytest.mark.parametrize(
    ("env_id", "lookahead"),
    [("CrowdNav-v0", 2), ("CrowdNav-DenseCrossing-v0", 2), ("CrowdNav-v0", 8)],
)
def test_predicted_gap_slots_are_the_safety_layers_prediction(env_id, lookahead):
    options = {"gap_lookahead": lookahead} if lookahead != 2 else {}  # 2: the default
    env = gym.make(env_id, cost_to_go=True, predicted_gaps=True, **options)
    flat = gym.make(env_id)
    shield = SafetyShield(flat.unwrapped.config, lookahead=lookahead)
    n = flat.action_space.n
    assert env.observation_space.shape == (flat.observation_space.shape[0] + 2 * n + 1,)
    obs, _ = env.reset(seed=4)
    ref, _ = flat.reset(seed=4)
    rng = np.random.default_rng(0)
    clipped = 0
    for _ in range(25):
        assert env.observation_space.contains(obs)
        want = np.clip(shield.predicted_gaps(ref)[0], -1.0, 2.0)
        np.testing.assert_allclose(obs[-n:], want, atol=1e-6)
        clipped += int((want < 2.0).any())
        a = int(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))
        obs, _, term, trunc, _ = env.step(a)
        ref, *_ = flat.step(a)
        if term or trunc:
            break
    assert clipped > 0  # somebody came within 2 m


def test_demonstrations_are_re_observed_exactly():
    env = gym.make("CrowdNav-v0", cost_to_go=True, predicted_gaps=True)
    episodes = load_episodes(ROOM, max_episodes=4)
    out = with_candidate_slots(episodes, env.unwrapped.config)
    assert with_candidate_slots(out, env.unwrapped.config)[0] is out[0]  # already re-observed
    for e in out:
        obs, _ = env.reset(seed=int(e.seed), options={"scenario_seed": int(e.seed)})
        got = [obs]
        for a in e.actions:
            got.append(env.step(int(a))[0])
        np.testing.assert_array_equal(np.array(got), e.observations)


def test_demonstrations_of_another_world_are_refused():
    env = gym.make("CrowdNav-v0", cost_to_go=True)
    episodes = load_episodes(ROOM, max_episodes=1)
    shifted = episodes[0]._replace(seed=int(episodes[0].seed) + 1)
    with pytest.raises(ValueError, match="does not replay"):
        with_candidate_slots([shifted], env.unwrapped.config)
    with pytest.raises(ValueError, match="no scenario seed"):
        with_candidate_slots([episodes[0]._replace(seed=None)], env.unwrapped.config)


@pytest.mark.parametrize("name", ["cost_to_go", "predicted_gaps"])
def test_bad_slot_option_values_raise(name):
    with pytest.raises(ValueError, match=f"{name} must be True or False"):
        gym.make("CrowdNav-v0", **{name: "yes"})
    with pytest.raises(ValueError, match=r"gap_lookahead must be an int in 1\.\.100"):
        gym.make("CrowdNav-v0", predicted_gaps=True, gap_lookahead=0)


@pytest.mark.parametrize("kind", ["seqgail", "bc", "gail"])
def test_learners_train_on_the_recorded_datasets_with_candidate_slots(tmp_path, kind):
    """The shipped datasets (recorded without the slots) train every learner on an env with
    them: the demonstrations are re-observed, and the models act, save and load."""
    from stable_baselines3.common.evaluation import evaluate_policy

    from seqgail_algo import BC, GAIL, SeqGAIL

    env = gym.make("CrowdNav-v0", cost_to_go=True, predicted_gaps=kind != "gail")
    if kind == "seqgail":
        tiny = dict(pretrain_epochs=2, d_pretrain_epochs=1, d_epochs=1, batch_size=4)
        model = SeqGAIL("MlpLstmPolicy", env, ROOM, n_rollouts=2, max_demos=12, seed=0, **tiny)
        model.learn(40)
        data = model.prepare()
        assert data.train[0].observations.shape[1] == env.observation_space.shape[0]
        # generated paths carry the slots the env gives on replaying them
        paths = data.engine.generate(model.policy, model.discriminator, np.array([0]))
        demo = data.train[0]
        obs, _ = env.reset(seed=demo.seed, options={"scenario_seed": demo.seed})
        for t in range(int(paths.lengths[0])):
            np.testing.assert_array_equal(paths.observations[0, t].numpy(), obs)
            obs, *_ = env.step(int(paths.actions[0, t]))
    elif kind == "bc":
        model = BC("MlpPolicy", env, ROOM, n_epochs=2, seed=0).learn()
        assert model.evaluate().accuracy > 0.2
    else:
        gen = {"n_steps": 64, "batch_size": 64}
        model = GAIL("MlpPolicy", env, ROOM, bc_warm_start_epochs=1, generator_kwargs=gen, seed=0)
        model.learn(128)
        assert model.disc_n_updates > 0
    model.save(tmp_path / kind)
    loaded = type(model).load(tmp_path / kind, env=env)
    obs, _ = env.reset(seed=3)
    a, _ = loaded.predict(obs, deterministic=True)
    assert env.unwrapped.action_masks()[int(a)]
    mean, _ = evaluate_policy(loaded, env, n_eval_episodes=1, warn=False)
    assert np.isfinite(mean)
