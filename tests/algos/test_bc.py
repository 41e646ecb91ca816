"""Behavioural cloning: learns from the shipped room demos, respects masks, saves and loads."""

from __future__ import annotations

import doctest

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure

import seqgail_algo.bc.bc
from crowdnav_env.detection import mask_slice
from seqgail_algo.bc.bc import BC
from seqgail_algo.common.demonstrations import (
    load_episodes,
    split_episodes,
    transitions,
)

ROOM = "crowdnav/room/rrtstar-v0"


@pytest.fixture(scope="module")
def demos():
    return load_episodes(ROOM, gym.make("CrowdNav-v0"), max_episodes=30)


@pytest.fixture(scope="module")
def fitted(demos, tmp_path_factory):
    """(model, validation metrics before the fit, log folder): 40 epochs on 24 episodes."""
    model = BC(
        "MlpPolicy",
        gym.make("CrowdNav-v0"),
        demos,
        n_epochs=40,
        batch_size=64,
        val_fraction=0.2,
        patience=40,
        seed=0,
    )
    folder = tmp_path_factory.mktemp("bc_log")
    model.set_logger(configure(str(folder), ["csv"]))
    before = model.evaluate()
    return model.learn(), before, folder


@pytest.fixture(scope="module")
def trained(fitted):
    return fitted[0]


def test_bc_fit_beats_chance_by_a_clear_margin(fitted, demos):
    model, before, folder = fitted
    after = model.evaluate()
    assert after.nll < before.nll - 1.0  # nats per decision, on held-out episodes
    assert model.best_val_nll == pytest.approx(after.nll, rel=1e-5)  # the best weights kept
    train, _ = split_episodes(demos, model.val_fraction, seed=0)
    obs, actions = transitions(train)
    majority = np.bincount(actions).max() / len(actions)
    assert model.evaluate(model.make_batch(obs, actions)).accuracy > 1.5 * majority
    log = (folder / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"train/nll", "train/accuracy", "val/nll", "val/accuracy"} <= set(log)


def test_predict_single_and_vectorized_respects_masks(trained):
    env = gym.make("CrowdNav-v0")
    obs, _ = env.reset(seed=1, options={"scenario_seed": 2_000_001})
    action, state = trained.predict(obs)
    assert action.shape == () and state is None
    assert env.unwrapped.action_masks()[action]
    # Forbid the chosen action in the observation: the policy picks another allowed one.
    sl = mask_slice(env)
    blocked = obs.copy()
    blocked[sl.start + int(action)] = 0.0
    other, _ = trained.predict(blocked)
    assert other != action and blocked[sl][other] == 1.0
    only = np.zeros(33, dtype=bool)
    only[5] = True
    assert trained.predict(obs, action_masks=only)[0] == 5
    assert trained.predict(obs, deterministic=False, action_masks=only)[0] == 5

    venv = make_vec_env("CrowdNav-v0", n_envs=3, seed=0)
    vobs = venv.reset()
    actions, _ = trained.predict(vobs)
    assert actions.shape == (3,)
    masks = np.stack(venv.env_method("action_masks"))
    assert masks[np.arange(3), actions].all()
    mean, _ = evaluate_policy(trained, venv, n_eval_episodes=3)
    assert np.isfinite(mean)


def test_save_load_round_trip(trained, demos, tmp_path):
    obs, _ = transitions(demos)
    trained.save(tmp_path / "bc.zip")
    for env in (None, gym.make("CrowdNav-v0")):
        loaded = BC.load(tmp_path / "bc.zip", env=env)
        np.testing.assert_array_equal(loaded.predict(obs)[0], trained.predict(obs)[0])
        assert loaded.obs_mask == trained.obs_mask
    with pytest.raises(ValueError, match="no demonstrations"):
        loaded.learn()
    loaded = BC.load(tmp_path / "bc.zip", env=gym.make("CrowdNav-v0"), demonstrations=demos)
    assert loaded.learn(total_timesteps=256) is loaded and loaded.num_timesteps == 256


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"batch_size": 0}, "batch_size must be an int >= 1, got 0"),
        ({"n_epochs": -1}, "n_epochs must be"),
        ({"learning_rate": 0.0}, "learning_rate must be"),
        ({"val_fraction": 1.0}, r"val_fraction must be in \[0, 1\)"),
        ({"ent_weight": -0.1}, "ent_weight must be a finite number >= 0"),
        ({"n_epoch": 3}, r"unknown setting 'n_epoch'; valid: \['batch_size', "),
        ({"patience": 0}, "patience must be"),
    ],
)
def test_bad_hyperparameters_raise(demos, kwargs, message):
    with pytest.raises(ValueError, match=message):
        BC("MlpPolicy", gym.make("CrowdNav-v0"), demos, **kwargs)


def test_every_bad_setting_is_reported_at_once_and_configure_validates(demos):
    with pytest.raises(ValueError, match=r"batch_size must be.*; patience must be"):
        BC("MlpPolicy", gym.make("CrowdNav-v0"), demos, batch_size=0, patience=0)
    model = BC("MlpPolicy", gym.make("CrowdNav-v0"), demos, n_epochs=3)
    assert model.n_epochs == 3 and model.config.training.n_epochs == 3
    assert model.configure(n_epochs=4, ent_weight=0.0).n_epochs == 4
    with pytest.raises(ValueError, match="cannot configure"):
        model.configure(val_fraction=0.5)
    with pytest.raises(ValueError, match="n_epochs must be"):
        model.configure(n_epochs=0)
    assert model.n_epochs == 4  # left unchanged
    with pytest.raises(AttributeError, match=r"model.configure\(n_epochs=...\)"):
        model.n_epochs = 5


def test_mismatched_demonstrations_raise(demos):
    with pytest.raises(ValueError, match="83-dimensional observations"):
        BC("MlpPolicy", gym.make("CartPole-v1"), demos)


def test_other_envs_allow_every_action():
    env = gym.make("CartPole-v1")
    rng = np.random.default_rng(0)
    # A demonstrator that pushes towards the pole's lean: action = (angle > 0).
    obs = rng.normal(scale=0.1, size=(401, 4)).astype(np.float32)
    demos = [(obs, (obs[:-1, 2] > 0).astype(np.int64))]
    model = BC("MlpPolicy", env, demos, val_fraction=0.0, n_epochs=60, seed=0).learn()
    assert model.obs_mask is None
    acts, _ = model.predict(obs[:-1])
    assert np.mean(acts == demos[0][1]) > 0.9


def test_module_doctest():
    assert doctest.testmod(seqgail_algo.bc.bc).failed == 0
