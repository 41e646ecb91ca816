"""CrowdNav's observation="dict" (a costmap beside the vector) in the learners: packing, the
demonstrations' rendered costmaps, the CNN inside the recurrent core, SeqGAIL's
"MultiInputLstmPolicy" and BC's and GAIL's "MultiInputPolicy" end to end (learn, predict,
save/load, evaluate_policy)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv

import crowdnav_env  # noqa: F401
from seqgail_algo import BC, GAIL, SeqGAIL
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.common.extractors import CostmapExtractor
from seqgail_algo.common.observations import pack, packed_layout, vector_space, with_costmaps
from seqgail_algo.common.recurrent import RecurrentCore

ROOM = "crowdnav/room/rrtstar-v0"
DICT = dict(observation="dict", costmap_size=12, costmap_resolution=0.5)
TINY = dict(
    pretrain_epochs=2,
    d_pretrain_epochs=1,
    d_epochs=1,
    batch_size=4,
    n_rollouts=2,
    max_demos=12,
    seed=0,
)


def test_packed_layout_and_pack():
    vec = spaces.Box(-1, 1, (7,))
    space = spaces.Dict({"vector": vec, "costmap": spaces.Box(0, 1, (5, 4, 4))})
    assert packed_layout(vec) == (7, None)
    assert packed_layout(space) == (7 + 80, (7, 5, 4, 4))
    obs = space.sample()
    flat = pack(obs)
    assert flat.shape == (87,) and np.array_equal(flat[:7], obs["vector"])
    np.testing.assert_array_equal(flat[7:].reshape(5, 4, 4), obs["costmap"])
    batch = {k: th.as_tensor(np.stack([v, v])) for k, v in obs.items()}
    assert pack(batch).shape == (2, 87)
    with pytest.raises(ValueError, match="expected a Box observation space or CrowdNav's dict"):
        packed_layout(spaces.Dict({"vector": vec}))


def test_a_box_of_more_dimensions_is_flattened_row_major():
    space = spaces.Box(-1, 1, (5, 4))
    assert packed_layout(space) == (20, None)
    assert vector_space(space) == spaces.Box(-1, 1, (20,))
    one = space.sample()
    np.testing.assert_array_equal(pack(one, space), one.reshape(20))
    batch = np.stack([one, -one, one])
    assert pack(batch, space).shape == (3, 20)
    np.testing.assert_array_equal(pack(batch, space)[1], -one.ravel())
    rows = batch.reshape(3, 20)
    assert pack(rows, space) is rows  # already flat: unchanged
    assert pack(th.as_tensor(batch), space).shape == (3, 20)
    assert pack(one) is one  # no space: as it is


def test_rendered_demonstrations_equal_what_the_env_observes(make_env):
    env = make_env("CrowdNav-v0", **DICT)
    episodes = load_episodes(ROOM, max_episodes=2)
    packed = with_costmaps(episodes, env.unwrapped.config)
    for e, p in zip(episodes, packed, strict=True):
        obs, _ = env.reset(seed=e.seed, options={"scenario_seed": e.seed})
        rows = [pack(obs)]
        for a in e.actions:
            obs, *_ = env.step(int(a))
            rows.append(pack(obs))
        np.testing.assert_array_equal(np.stack(rows), p.observations)
        offset = packed_layout(env.observation_space)[1][0]
        assert p.observations[:, offset:].any()  # the costmaps are not empty
    with pytest.raises(ValueError, match="no scenario seed or robot path"):
        with_costmaps([episodes[0]._replace(seed=None)], env.unwrapped.config)


def test_recurrent_core_with_an_image_steps_as_it_runs_sequences():
    th.manual_seed(0)
    core = RecurrentCore(3 + 2 * 6 * 6 + 4, 8, 2, image=(3, 2, 6, 6), image_features=5)
    assert core.features == 3 + 5 + 4
    x = th.randn(2, 4, core.input_dim)
    seq = core.sequence(x)
    state, steps = core.initial_state(2), []
    for t in range(4):
        out, state = core.step(x[:, t], state)
        steps.append(out)
    th.testing.assert_close(th.stack(steps, 1), seq)
    # The image slots are never rescaled by the demonstrations' statistics.
    core.set_normalization(np.full(core.input_dim, 2.0), np.full(core.input_dim, 1e-9))
    image = slice(3, 3 + 72)
    assert (core.in_mean[image] == 0).all() and (core.in_std[image] == 1).all()
    assert (core.in_mean[:3] == 2).all() and (core.in_std[:3] == 1e-3).all()
    with pytest.raises(ValueError, match="do not fit"):
        RecurrentCore(10, 8, 1, image=(3, 2, 6, 6))


def test_a_flat_core_is_unchanged_by_the_image_option():
    th.manual_seed(0)
    core = RecurrentCore(6, 4, 1)
    x = th.randn(3, 6)
    assert core.features == 6 and th.equal(core.encode(x), core.normalize(x))


def test_seqgail_with_dict_observations_end_to_end(make_env, tmp_path):
    env = make_env("CrowdNav-v0", **DICT)
    model = SeqGAIL("MultiInputLstmPolicy", env, ROOM, **TINY)
    model.learn(60)
    assert model.num_timesteps >= 60 and model.mc_timesteps > 0
    _, image = packed_layout(env.observation_space)
    assert image is not None and image[1:] == (5, 12, 12)
    assert model.policy.core.image == image and model.discriminator.core.image == image
    # A generated path's observations (costmaps rendered in one call for all rows) are
    # what the env gives when it replays the path's actions.
    data = model.prepare()
    paths = data.engine.generate(model.policy, model.discriminator, np.array([0]))
    demo, n = data.train[0], int(paths.lengths[0])
    obs, _ = env.reset(seed=demo.seed, options={"scenario_seed": demo.seed})
    for t in range(n):
        np.testing.assert_array_equal(paths.observations[0, t].numpy(), pack(obs))
        obs, *_ = env.step(int(paths.actions[0, t]))

    # predict with state and episode starts on a vectorised env, evaluate_policy
    venv = DummyVecEnv([lambda: gym.make("CrowdNav-v0", **DICT)] * 2)
    vobs = venv.reset()
    actions, state = model.predict(vobs, deterministic=True)
    assert actions.shape == (2,) and state[0].shape == (2, 2, 64)
    vobs2, *_ = venv.step(actions)
    a_reset, _ = model.predict(vobs2, state=state, episode_start=np.ones(2), deterministic=True)
    a_fresh, _ = model.predict(vobs2, deterministic=True)
    np.testing.assert_array_equal(a_reset, a_fresh)
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean)

    # save / load (no pickle) gives the same actions
    model.save(tmp_path / "dict_model")
    loaded = SeqGAIL.load(tmp_path / "dict_model", env=env)
    assert isinstance(loaded.observation_space, spaces.Dict)
    again, _ = loaded.predict(vobs, deterministic=True)
    np.testing.assert_array_equal(again, actions)
    # the actions are allowed in the observations they were chosen for (the venv has moved on)
    allowed = vobs["vector"][:, env.unwrapped.mask_slice] > 0.5
    assert all(allowed[i, a] for i, a in enumerate(actions))


def test_dict_observations_need_the_crowd_tape(make_env):
    env = make_env("CrowdNav-v0", robot_visible=True, **DICT)
    with pytest.raises(ValueError, match="robot_visible=False"):
        SeqGAIL("MultiInputLstmPolicy", env, ROOM, **TINY)


@pytest.mark.parametrize("kind", ["bc", "gail"])
def test_bc_and_gail_with_dict_observations(make_env, tmp_path, kind):
    env = make_env("CrowdNav-v0", **DICT)
    if kind == "bc":
        model = BC("MultiInputPolicy", env, ROOM, n_epochs=2, seed=0).learn()
        assert model.evaluate().accuracy > 0.2  # learns something from the packed pairs
    else:
        gen = {"n_steps": 64, "batch_size": 64}
        model = GAIL(
            "MultiInputPolicy", env, ROOM, bc_warm_start_epochs=1, generator_kwargs=gen, seed=0
        ).learn(128)
        assert model.disc_n_updates > 0 and model.warm_started
    assert isinstance(model.policy.features_extractor, CostmapExtractor)
    venv = DummyVecEnv([lambda: gym.make("CrowdNav-v0", **DICT)] * 2)
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    masks = venv.env_method("action_masks")
    assert actions.shape == (2,) and all(masks[i][a] for i, a in enumerate(actions))
    model.save(tmp_path / kind)
    loaded = type(model).load(tmp_path / kind, env=env)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
    mean, _ = evaluate_policy(loaded, venv, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean)
    with pytest.raises(ValueError, match="MultiInputPolicy"):
        type(model)("MlpPolicy", env, ROOM)
