"""The SB3 VecEnv over the batched vector env: same episodes as a DummyVecEnv, and PPO,
MaskablePPO, GAIL and evaluate_policy run on it."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from crowdnav_env.detection import crowdnav_of, mask_slice
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.common.vec_env import CrowdNavVecEnv
from seqgail_algo.gail.gail import GAIL

TINY = {"n_steps": 32, "batch_size": 32, "n_epochs": 1}


def _assert_same(a, b, where):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype, where
        assert np.array_equal(a, b), where
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    else:
        assert a == b, where


@pytest.mark.parametrize("env_id", ["CrowdNav-v0", "CrowdNav-CircleCrossing-v0"])
def test_episodes_match_dummy_vec_env(env_id):
    """Observations, rewards, dones, infos (terminal observations included), reset infos and
    masks equal a DummyVecEnv of gym.make envs seeded alike, through same-step autoresets."""
    n = 4
    ref = DummyVecEnv([lambda: gym.make(env_id, max_episode_steps=15) for _ in range(n)])
    vec = CrowdNavVecEnv(env_id, n_envs=n, max_episode_steps=15)
    ref.seed(11)
    vec.seed(11)
    assert np.array_equal(vec.reset(), ref.reset())
    _assert_same(vec.reset_infos, ref.reset_infos, "reset_infos")
    rng = np.random.default_rng(0)
    dones = 0
    for t in range(60):
        masks = get_action_masks(vec)
        assert np.array_equal(masks, get_action_masks(ref)), t
        actions = np.array([rng.choice(np.flatnonzero(m) if m.any() else 33) for m in masks])
        out, out_ref = vec.step(actions), ref.step(actions)
        for k, (x, y) in enumerate(zip(out, out_ref, strict=True)):
            _assert_same(x, y, f"step {t} item {k}")
        _assert_same(vec.reset_infos, ref.reset_infos, f"step {t} reset_infos")
        dones += int(out[2].sum())
    assert dones >= n


def test_masking_detection_and_attributes():
    vec = CrowdNavVecEnv("CrowdNav-v0", n_envs=3)
    vec.reset()
    assert is_masking_supported(vec)
    assert get_action_masks(vec).shape == (3, 33)
    assert crowdnav_of(vec) is vec.crowdnav_template
    assert crowdnav_of(VecMonitor(vec)) is vec.crowdnav_template
    assert mask_slice(vec) == slice(50, 83)
    assert vec.get_attr("config")[0].scenario == "room"
    with pytest.raises(AttributeError, match="batched state"):
        vec.env_method("step", 0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        vec.step(np.zeros(2, dtype=np.int64))


def test_attributes_and_methods_match_dummy_vec_env():
    """get_attr (per-env state too), set_attr, env_method and render answer as on a
    DummyVecEnv of the same envs, through an autoreset."""
    n = 3
    ref = DummyVecEnv([lambda: gym.make("CrowdNav-v0", max_episode_steps=8) for _ in range(n)])
    vec = CrowdNavVecEnv("CrowdNav-v0", n_envs=n, max_episode_steps=8)
    ref.seed(5)
    vec.seed(5)
    ref.reset()
    vec.reset()
    rng = np.random.default_rng(2)
    for t in range(10):
        for name in ("robot_position", "step_count", "robot_path", "last_displacement"):
            _assert_same(vec.get_attr(name), ref.get_attr(name), f"step {t} {name}")
        for a, b in zip(vec.get_attr("scenario"), ref.get_attr("scenario"), strict=True):
            _assert_same(dataclasses.asdict(a), dataclasses.asdict(b), f"step {t} scenario")
        for method in ("candidate_points", "action_masks"):
            _assert_same(
                vec.env_method(method, indices=[0, 2]),
                ref.env_method(method, indices=[0, 2]),
                f"step {t} {method}",
            )
        masks = get_action_masks(vec)
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        vec.step(actions)
        ref.step(actions)
    assert vec.get_attr("config") == ref.get_attr("config")
    assert vec.get_attr("horizon") == ref.get_attr("horizon") == [8] * n
    for venv in (vec, ref):
        venv.set_attr("label", "x", indices=[1])
        assert venv.get_attr("label", indices=[1]) == ["x"]
        with pytest.raises(AttributeError):
            venv.get_attr("label", indices=[0])
        venv.set_attr("plus", lambda k: k + 1)
        assert venv.env_method("plus", 1) == [2] * n
        with pytest.warns(UserWarning):
            assert venv.render() is None
        with pytest.warns(UserWarning):
            assert venv.env_method("render") == [None] * n
        with pytest.warns(UserWarning):
            assert venv.get_images() == [None] * n


def test_ppo_and_maskable_ppo_learn_and_evaluate_on_it():
    for algo in (PPO, MaskablePPO):
        env = VecMonitor(CrowdNavVecEnv("CrowdNav-CircleCrossing-v0", n_envs=4))
        model = algo("MlpPolicy", env, seed=0, device="cpu", **TINY)
        model.learn(total_timesteps=256)
        assert model.num_timesteps >= 256
        mean, _ = evaluate_policy(model, env, n_eval_episodes=4)
        assert np.isfinite(mean)


def test_gail_learns_on_it():
    env = CrowdNavVecEnv("CrowdNav-v0", n_envs=2, max_episode_steps=8)
    demos = load_episodes("crowdnav/room/rrtstar-v0", gym.make("CrowdNav-v0"), max_episodes=4)
    model = GAIL("MlpPolicy", env, demos, generator_kwargs=TINY, seed=0)
    assert model.obs_mask == slice(50, 83)
    model.learn(total_timesteps=64)
    assert model.num_timesteps >= 64


def test_unvalidated_distributions_change_no_number_and_restore_the_default():
    """MaskablePPO on the batched env learns the same weights, bit for bit, with torch's
    distribution checks off (what the benchmark's RL jobs use); the default comes back."""
    import torch
    from sb3_contrib import MaskablePPO

    from seqgail_algo.common.distributions import unvalidated_distributions
    from seqgail_algo.common.vec_env import CrowdNavVecEnv

    def weights(fast: bool) -> torch.Tensor:
        venv = CrowdNavVecEnv("CrowdNav-CircleCrossing-v0", 2)
        venv.seed(0)
        model = MaskablePPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
        if fast:
            with unvalidated_distributions():
                assert not torch.distributions.Distribution._validate_args
                model.learn(256)
        else:
            model.learn(256)
        return torch.cat([p.detach().flatten() for p in model.policy.parameters()])

    before = torch.distributions.Distribution._validate_args
    assert torch.equal(weights(True), weights(False))
    assert torch.distributions.Distribution._validate_args == before
