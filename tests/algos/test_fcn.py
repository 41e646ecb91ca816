"""The FCN baseline: label rasterisation, tiny-budget learning, batched predict, masks,
save/load, hyperparameter validation and a real-learning check on the room dataset."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.planning import rrtstar
from crowdnav_env.splits import SPLITS
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.fcn import (
    FCN,
    FCNData,
    FCNRRTStarExpert,
    cell_indices,
    fcn_biased_plan,
    rasterize_path,
    to_local_frame,
)

ROOM = "crowdnav/room/rrtstar-v0"
TEST_SEEDS = list(SPLITS["test"][:12])


def make_env(**options) -> gym.Env:
    return gym.make("CrowdNav-v0", observation="dict", n_humans=5, **options)


@pytest.fixture(scope="module")
def tiny_model() -> FCN:
    """An FCN trained for a few gradient steps on 3 room demonstrations."""
    model = FCN(make_env(), demonstrations=ROOM, max_episodes=3, batch_size=16, seed=0)
    return model.learn(total_timesteps=48)


@pytest.fixture(scope="module")
def room_model() -> FCN:
    """An FCN trained for one epoch on 30 room demonstrations (the real-learning check)."""
    model = FCN(make_env(), demonstrations=ROOM, max_episodes=30, n_epochs=1, seed=0)
    return model.learn()


# ------------------------------------------------------------------- rasterisation
def test_rasterize_straight_line_along_x():
    # 0.2 m cells, 10 x 10: the robot (0, 0) is in cell (5, 5); x grows with the row.
    cells = rasterize_path(np.array([[0.0, 0.0], [0.9, 0.0]]), 10, 0.2)
    expected = np.zeros((10, 10), dtype=bool)
    expected[5:10, 5] = True  # x in [0, 0.2) ... [0.8, 1.0): rows 5..9, column 5
    np.testing.assert_array_equal(cells, expected)


def test_rasterize_diagonal_polyline_is_connected_and_clipped():
    path = np.array([[0.0, 0.0], [0.5, 0.5], [0.5, -3.0]])  # the last leg leaves the window
    cells = rasterize_path(path, 10, 0.2)
    on = {tuple(c) for c in np.argwhere(cells)}
    assert {(5, 5), (6, 6), (7, 7)} <= on  # the diagonal
    assert {(7, c) for c in range(0, 8)} <= on  # the leg along -y, down to the border
    assert all(r <= 7 for r, _ in on)  # nothing beyond the last x
    # 8-connected: every cell but the ends has a neighbour on the line
    for r, c in on:
        assert any((r + dr, c + dc) in on for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc)


def test_rasterize_radius_thickens_and_point_marks_one_cell():
    one = rasterize_path(np.array([[0.0, 0.0]]), 10, 0.2)
    assert one.sum() == 1 and one[5, 5]
    thick = rasterize_path(np.array([[0.0, 0.0]]), 10, 0.2, radius=1)
    assert thick.sum() == 9 and thick[4:7, 4:7].all()


def test_local_frame_matches_env_costmap_goal_cell():
    """The goal, put through to_local_frame and cell_indices, lands on the env's goal channel
    (replaying a demonstration until the goal is inside the window)."""
    demo = load_episodes(ROOM, max_episodes=1)[0]
    env = make_env()
    obs, _ = env.reset(seed=demo.seed, options={"scenario_seed": demo.seed})
    for a in demo.actions:
        if obs["vector"][0] < 3.0:
            break
        obs, *_ = env.step(int(a))
    assert obs["vector"][0] < 3.0
    u = env.unwrapped
    cos, sin, _ = u.world.goal_frame(u.robot_position[None])
    goal = to_local_frame(np.asarray(u.scenario.robot_goal)[None], u.robot_position, cos[0], sin[0])
    np.testing.assert_allclose(goal[0], [obs["vector"][0], 0.0], atol=1e-5)
    r, c = cell_indices(goal, 40, 0.2)[0]
    assert obs["costmap"][4, r, c] == 1.0


# ------------------------------------------------------------------ learn, predict
def test_replay_labels_follow_the_demonstration(tiny_model):
    data = tiny_model._data
    assert isinstance(data, FCNData)
    assert data.costmaps.shape[1:] == (5, 40, 40) and len(data.labels) == len(data.costmaps)
    assert np.all(data.labels[:, 19:21, 19:21].any(axis=(1, 2)))  # the path starts at the robot
    assert 0.002 < data.labels.mean() < 0.05
    assert tiny_model.history and np.isfinite(tiny_model.history[-1]["train_loss"])


def test_predict_single_and_vector_envs(tiny_model):
    env = make_env()
    obs, _ = env.reset(seed=TEST_SEEDS[0], options={"scenario_seed": TEST_SEEDS[0]})
    action, state = tiny_model.predict(obs)
    assert state is None and np.ndim(action) == 0 and env.action_space.contains(int(action))
    prob = tiny_model.path_probabilities(obs)
    assert prob.shape == (40, 40) and np.all((prob >= 0) & (prob <= 1))

    vec = gym.make_vec(
        "CrowdNav-v0", num_envs=3, vectorization_mode="sync", observation="dict", n_humans=5
    )
    vobs, _ = vec.reset(seed=[1, 2, 3])
    actions, _ = tiny_model.predict(vobs)
    assert actions.shape == (3,)
    for i in range(3):  # the batch gives what each observation gives alone
        single = {k: v[i] for k, v in vobs.items()}
        assert actions[i] == tiny_model.predict(single)[0]
    vec.close()


def test_evaluate_policy_on_dummy_vec_env(tiny_model):
    from stable_baselines3.common.evaluation import evaluate_policy

    venv = DummyVecEnv([lambda: Monitor(make_env()), lambda: Monitor(make_env())])
    venv.seed(7)
    mean, _ = evaluate_policy(tiny_model, venv, n_eval_episodes=2)
    assert np.isfinite(mean)


def test_masks_are_respected(tiny_model):
    env = make_env()
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=TEST_SEEDS[1], options={"scenario_seed": TEST_SEEDS[1]})
    n = env.action_space.n
    for _ in range(20):
        free = rng.random(n) < 0.3
        free[-1] = False
        allowed = free & (obs["vector"][-n:] > 0.5)
        action, _ = tiny_model.predict(obs, action_masks=free)
        if allowed.any():
            assert allowed[int(action)]
        else:
            assert int(action) == n - 1  # nothing allowed: stay
        # the unmasked choice, then masking it out, must change the action
        best, _ = tiny_model.predict(obs)
        mask = np.ones(n, dtype=bool)
        mask[int(best)] = False
        assert int(tiny_model.predict(obs, action_masks=mask)[0]) != int(best)
        obs, _, terminated, truncated, _ = env.step(int(best))
        if terminated or truncated:
            obs, _ = env.reset(seed=TEST_SEEDS[2], options={"scenario_seed": TEST_SEEDS[2]})
    # the observation's own mask: zeroing a slot excludes that action
    best = int(tiny_model.predict(obs)[0])
    masked = {"vector": obs["vector"].copy(), "costmap": obs["costmap"]}
    masked["vector"][-n + best] = 0.0
    assert int(tiny_model.predict(masked)[0]) != best


def test_safety_margin_skips_moves_towards_people(tiny_model):
    env = make_env()
    obs, _ = env.reset(seed=TEST_SEEDS[3], options={"scenario_seed": TEST_SEEDS[3]})
    costmap = np.zeros_like(obs["costmap"])
    costmap[1, 22:24, 19:21] = 1.0  # a person 0.4-0.8 m ahead (+x), standing still
    crowded = {"vector": obs["vector"], "costmap": costmap}
    clearance = tiny_model.clearances(crowded)[0]
    lattice = tiny_model.lattice
    assert clearance[0] < clearance[8]  # straight ahead vs straight back
    safe = copy.copy(tiny_model)  # same network, another action choice
    safe.configure(safety_margin=0.05)
    action = int(safe.predict(crowded)[0])
    assert clearance[action] >= 0.05 or clearance.max() < 0.05
    assert lattice[action, 0] <= 0.15  # not the full step straight at the person


def test_save_load_round_trip(tiny_model, tmp_path):
    env = make_env()
    path = tmp_path / "fcn.pt"
    tiny_model.save(path)
    loaded = FCN.load(path, env=env)
    again = FCN.load(path)  # no env needed to predict
    for seed in TEST_SEEDS[:3]:
        obs, _ = env.reset(seed=seed, options={"scenario_seed": seed})
        np.testing.assert_array_equal(
            loaded.path_probabilities(obs), tiny_model.path_probabilities(obs)
        )
        assert int(loaded.predict(obs)[0]) == int(tiny_model.predict(obs)[0])
        assert int(again.predict(obs)[0]) == int(tiny_model.predict(obs)[0])
    assert len(loaded.history) == len(tiny_model.history)
    assert loaded.history[-1]["train_loss"] == tiny_model.history[-1]["train_loss"]
    with pytest.raises(ValueError, match=r"another world .*n_headings: model 16 vs env 8"):
        FCN.load(path, env=make_env(n_headings=8))
    with pytest.raises(ValueError, match="lattice"):  # the model's own check stays
        FCN.load(path, env=make_env(n_headings=8), allow_other_world=True)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"learning_rate": 0.0}, "learning_rate must be > 0"),
        ({"batch_size": 0}, "batch_size must be an int >= 1"),
        ({"n_epochs": 0}, "n_epochs must be an int >= 1"),
        ({"val_fraction": 1.0}, r"val_fraction must be in \[0, 1\)"),
        ({"patience": 0}, "patience must be an int >= 1"),
        ({"width": 0}, "width must be an int >= 1"),
        ({"label_radius": -1}, "label_radius must be an int >= 0"),
        ({"pos_weight": -2.0}, "pos_weight must be > 0"),
        ({"lookahead": 0.0}, "lookahead must be > 0"),
        ({"lookahead": 5.0}, "shorter than half the costmap"),
        ({"progress_weight": -1.0}, "progress_weight must be a finite number >= 0"),
        ({"safety_margin": -0.1}, "safety_margin must be a finite number >= 0 or None"),
        ({"max_episodes": 0}, "max_episodes must be an int >= 1 or None"),
    ],
)
def test_bad_hyperparameters_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FCN(make_env(), demonstrations=ROOM, **kwargs)


def test_bad_env_and_observation_raise(tiny_model):
    with pytest.raises(ValueError, match="observation='dict'"):
        FCN(gym.make("CrowdNav-v0"), demonstrations=ROOM)
    with pytest.raises(ValueError, match="dict observation"):
        tiny_model.predict(np.zeros(83, dtype=np.float32))
    with pytest.raises(ValueError, match="needs demonstrations"):
        FCN(make_env()).learn()
    with pytest.raises(ValueError, match="total_timesteps"):
        FCN(make_env(), demonstrations=ROOM).learn(total_timesteps=0)


# ------------------------------------------------------------------- real learning
def _successes(env: gym.Env, act, seeds: list[int]) -> int:
    wins = 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed, options={"scenario_seed": seed})
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                break
        wins += bool(info["is_success"])
    return wins


def test_trained_fcn_reaches_goals_more_often_than_random(room_model):
    """Measured on these 12 seeds: pure greedy 5, with the clearance check 10, random 0,
    an untrained FCN 0 (either way)."""
    env = make_env()
    n = env.action_space.n
    rng = np.random.default_rng(0)
    safe = copy.copy(room_model)
    safe.configure(safety_margin=0.05)
    untrained = FCN(env, safety_margin=0.05, seed=0)
    rand = _successes(
        env, lambda o: int(rng.choice(np.flatnonzero(o["vector"][-n:] > 0.5))), TEST_SEEDS
    )
    pure = _successes(env, lambda o: int(room_model.predict(o)[0]), TEST_SEEDS)
    checked = _successes(env, lambda o: int(safe.predict(o)[0]), TEST_SEEDS)
    blind = _successes(env, lambda o: int(untrained.predict(o)[0]), TEST_SEEDS)
    assert pure >= 2 and pure > rand, (pure, rand)
    assert checked >= 6 and checked > blind, (checked, blind)


# ------------------------------------------------------------------- FCN-biased RRT*
def test_fcn_biased_plan_without_bias_is_the_expert_plan(tiny_model):
    env = make_env()
    env.reset(seed=TEST_SEEDS[4], options={"scenario_seed": TEST_SEEDS[4]})
    snap = CrowdSnapshot.from_env(env)
    pos = env.unwrapped.robot_position
    cos, sin, _ = env.unwrapped.world.goal_frame(pos[None])
    prob = np.zeros((40, 40))
    prob[30, 20] = 1.0  # one lit cell, 2 m ahead
    base = rrtstar.plan(snap, pos, seed=3)
    same = fcn_biased_plan(snap, pos, prob, (cos[0], sin[0]), 0.2, fcn_bias=0.0, seed=3)
    np.testing.assert_array_equal(same.path, base.path)
    biased = fcn_biased_plan(snap, pos, prob, (cos[0], sin[0]), 0.2, fcn_bias=0.9, seed=3)
    assert biased.path.shape != base.path.shape or not np.array_equal(biased.path, base.path)
    with pytest.raises(ValueError, match="fcn_bias"):
        fcn_biased_plan(snap, pos, prob, (cos[0], sin[0]), 0.2, fcn_bias=1.5)


def test_fcn_rrtstar_expert_plays_valid_actions(tiny_model):
    env = make_env()
    obs, _ = env.reset(seed=TEST_SEEDS[5], options={"scenario_seed": TEST_SEEDS[5]})
    expert = FCNRRTStarExpert(tiny_model, env, fcn_bias=0.5)
    for _ in range(6):
        mask = env.unwrapped.action_masks()
        action, _ = expert.predict(obs)
        assert mask[action]
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert expert.n_plans >= 1 and len(expert.last_path) >= 1
    with pytest.raises(ValueError, match="fcn_bias"):
        FCNRRTStarExpert(tiny_model, env, fcn_bias=-0.1)
