"""GAIL: the reward wrapper, the discriminator, tiny learn runs, masks, save and load."""

from __future__ import annotations

import doctest

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv

import seqgail_algo.gail.gail
from seqgail_algo.common.demonstrations import load_episodes, transitions
from seqgail_algo.gail.gail import GAIL, DiscriminatorRewardVecEnv

ROOM = "crowdnav/room/rrtstar-v0"
TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}


@pytest.fixture(scope="module")
def demos():
    return load_episodes(ROOM, gym.make("CrowdNav-v0"), max_episodes=10)


def _short_venv(n: int = 2) -> DummyVecEnv:
    return DummyVecEnv([lambda: gym.make("CrowdNav-v0", max_episode_steps=6)] * n)


def test_reward_wrapper_replaces_rewards_only():
    plain, wrapped = _short_venv(), DiscriminatorRewardVecEnv(_short_venv(), _reward)
    plain.seed(3)
    wrapped.seed(3)
    obs_p, obs_w = plain.reset(), wrapped.reset()
    np.testing.assert_array_equal(obs_p, obs_w)
    rng = np.random.default_rng(0)
    n_truncated = 0
    for _ in range(20):
        masks = np.stack(plain.env_method("action_masks"))
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        previous = obs_w
        obs_p, rew_p, done_p, info_p = plain.step(actions)
        obs_w, rew_w, done_w, info_w = wrapped.step(actions)
        np.testing.assert_array_equal(obs_p, obs_w)
        np.testing.assert_array_equal(done_p, done_w)
        np.testing.assert_allclose(rew_w, _reward(previous, actions))  # (s_t, a_t) of the step
        for ip, iw, r in zip(info_p, info_w, rew_p, strict=True):
            assert iw["env_reward"] == pytest.approx(r)
            assert iw.get("TimeLimit.truncated") == ip.get("TimeLimit.truncated")
            if "terminal_observation" in ip:
                np.testing.assert_array_equal(
                    ip["terminal_observation"], iw["terminal_observation"]
                )
            n_truncated += bool(iw.get("TimeLimit.truncated"))
    assert n_truncated > 0  # the 6-step limit was hit and reported as a truncation


def _reward(obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
    return obs[:, 0] + 10.0 * actions


def test_discriminator_separates_expert_from_random(demos):
    env = gym.make("CrowdNav-v0")
    model = GAIL(
        "MlpPolicy",
        env,
        demos,
        n_disc_updates_per_round=10,
        disc_learning_rate=1e-3,
        generator_kwargs=TINY,
        seed=0,
    )
    rng = np.random.default_rng(0)
    obs_list, act_list = [], []
    obs, _ = env.reset(seed=5)
    for _ in range(800):
        a = rng.choice(np.flatnonzero(env.unwrapped.action_masks()))
        obs_list.append(obs)
        act_list.append(a)
        obs, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            obs, _ = env.reset()
    rand_obs, rand_act = np.array(obs_list), np.array(act_list)
    exp_obs, exp_act = transitions(demos)
    before = (
        model.discriminator_logits(exp_obs, exp_act).mean()
        - model.discriminator_logits(rand_obs, rand_act).mean()
    )
    for _ in range(5):
        stats = model.train_discriminator(rand_obs[:600], rand_act[:600])
    assert stats.expert_accuracy > 0.8 and stats.generated_accuracy > 0.8
    # Held-out random transitions are recognised too.
    assert np.mean(model.discriminator_logits(rand_obs[600:], rand_act[600:]) < 0) > 0.8
    assert np.mean(model.discriminator_logits(exp_obs, exp_act) > 0) > 0.8
    after = (
        model.discriminator_logits(exp_obs, exp_act).mean()
        - model.discriminator_logits(rand_obs, rand_act).mean()
    )
    assert after > before + 1.0
    # The "airl" reward is the logit: higher on expert pairs.
    assert model.reward_of(exp_obs, exp_act).mean() > model.reward_of(rand_obs, rand_act).mean()


@pytest.fixture(scope="module")
def learned(demos, tmp_path_factory):
    model = GAIL(
        "MlpPolicy",
        gym.make("CrowdNav-v0"),
        demos,
        bc_warm_start_epochs=3,
        bc_kwargs={"batch_size": 64},
        generator_kwargs=TINY,
        seed=0,
    )
    folder = tmp_path_factory.mktemp("gail_log")
    model.set_logger(configure(str(folder), ["csv"]))
    return model.learn(128), folder


def test_learn_logs_discriminator_and_warm_starts(learned, demos):
    model, folder = learned
    assert model.num_timesteps == 128 and model.disc_n_updates == 2 * 4 and model.warm_started
    header = (folder / "progress.csv").read_text().splitlines()[0].split(",")
    expected = {"disc/loss", "disc/expert_accuracy", "disc/generated_accuracy", "disc/reward_mean"}
    assert expected <= set(header)
    # The warm start fitted the generator: it agrees with the expert more than a fresh one.
    obs, actions = transitions(demos)
    fresh = GAIL("MlpPolicy", gym.make("CrowdNav-v0"), demos, generator_kwargs=TINY, seed=0)
    agree = np.mean(model.predict(obs, deterministic=True)[0] == actions)
    assert agree > np.mean(fresh.predict(obs, deterministic=True)[0] == actions) + 0.1


def test_predict_single_and_vectorized_respects_masks(learned):
    model, _ = learned
    env = gym.make("CrowdNav-v0")
    obs, _ = env.reset(seed=0, options={"scenario_seed": 2_000_000})
    for deterministic in (True, False):
        action, _ = model.predict(obs, deterministic=deterministic)
        assert action.shape == () and env.unwrapped.action_masks()[action]
    only = np.zeros(33, dtype=bool)
    only[7] = True
    assert model.predict(obs, action_masks=only)[0] == 7
    venv = make_vec_env("CrowdNav-v0", n_envs=3, seed=1)
    actions, _ = model.predict(venv.reset())
    masks = np.stack(venv.env_method("action_masks"))
    assert actions.shape == (3,) and masks[np.arange(3), actions].all()
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=3)
    assert np.isfinite(mean)


def test_save_load_round_trip(learned, demos, tmp_path):
    model, _ = learned
    obs, actions = transitions(demos)
    model.save(tmp_path / "gail.zip")
    for env in (gym.make("CrowdNav-v0"), None):
        loaded = GAIL.load(tmp_path / "gail.zip", env=env)
        np.testing.assert_array_equal(
            loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
        )
        np.testing.assert_array_equal(
            loaded.discriminator_logits(obs, actions), model.discriminator_logits(obs, actions)
        )
        state, saved = loaded.disc_optimizer.state_dict(), model.disc_optimizer.state_dict()
        assert state["state"].keys() == saved["state"].keys()
        for k in saved["state"]:
            th.testing.assert_close(state["state"][k]["exp_avg"], saved["state"][k]["exp_avg"])
        assert loaded.disc_n_updates == model.disc_n_updates and loaded.warm_started
    loaded = GAIL.load(tmp_path / "gail.zip", env=gym.make("CrowdNav-v0"), demonstrations=demos)
    loaded.learn(64, reset_num_timesteps=False)
    assert loaded.num_timesteps == 192 and loaded.disc_n_updates == model.disc_n_updates + 4


def test_ppo_generator(demos):
    model = GAIL(
        "MlpPolicy",
        gym.make("CrowdNav-v0"),
        demos,
        generator="ppo",
        bc_warm_start_epochs=1,
        generator_kwargs=TINY,
        seed=0,
    ).learn(64)
    obs, _ = transitions(demos)
    actions, _ = model.predict(obs[:5], deterministic=True)
    assert actions.shape == (5,) and model.disc_n_updates == 4 and model.warm_started


def test_module_doctest():
    assert doctest.testmod(seqgail_algo.gail.gail).failed == 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"generator": "sac"}, r"generator must be one of \['maskable-ppo', 'ppo'\]"),
        ({"reward": "wgan"}, "reward must be one of"),
        ({"demo_batch_size": 0}, "demo_batch_size must be an int >= 1, got 0"),
        ({"n_disc_updates_per_round": 0}, "n_disc_updates_per_round must be"),
        ({"disc_learning_rate": -1.0}, "disc_learning_rate must be > 0"),
        ({"gradient_penalty": -1.0}, "gradient_penalty must be a finite number >= 0"),
        ({"bc_warm_start_epochs": -1}, "bc_warm_start_epochs must be"),
        ({"disc_hidden": ()}, "disc_hidden must be"),
        ({"generator_kwargs": {"seed": 1}}, r"generator_kwargs must not set \['seed'\]"),
        ({"generator_kwargs": {"n_step": 64}}, "bad generator_kwargs for MaskablePPO"),
        ({"policy": "CnnPolicyX"}, "is not a maskable-ppo policy"),
    ],
)
def test_bad_hyperparameters_raise(demos, kwargs, message):
    kwargs = {"policy": "MlpPolicy", **kwargs}
    with pytest.raises(ValueError, match=message):
        GAIL(env=gym.make("CrowdNav-v0"), demonstrations=demos, **kwargs)
