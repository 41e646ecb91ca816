"""The safety layer around the learners: their move rankings and the shielded predict."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env.safety import ShieldedPolicy
from seqgail_algo import BC, FCN, SeqGAIL
from seqgail_algo.common.scoring import scorer_of
from seqgail_algo.common.shield import action_scores, scored_step, shielded
from seqgail_algo.ppo import PPO, MaskablePPO

CIRCLE = "crowdnav/circle_crossing/rrtstar-v0"


@pytest.fixture(scope="module")
def env():
    return gym.make("CrowdNav-CircleCrossing-v0")


def _observations(env, n_episodes=3, steps=20):
    obs_list = []
    rng = np.random.default_rng(0)
    for seed in range(n_episodes):
        obs, _ = env.reset(seed=seed)
        for _ in range(steps):
            obs_list.append(obs)
            allowed = obs[env.unwrapped.mask_slice] > 0.5
            obs, _, term, trunc, _ = env.step(rng.choice(np.flatnonzero(allowed)))
            if term or trunc:
                break
    return np.asarray(obs_list)


@pytest.fixture(scope="module")
def models(env):
    bc = BC("MlpPolicy", env, CIRCLE, n_epochs=1, seed=0).learn()
    seqgail = SeqGAIL(
        "MlpLstmPolicy", env, CIRCLE, max_demos=20, pretrain_epochs=1, seed=0, device="cpu"
    ).learn(0)
    return {
        "bc": bc,
        "seqgail": seqgail,
        "ppo": PPO("MlpPolicy", env, seed=0, device="cpu"),
        "maskable-ppo": MaskablePPO("MlpPolicy", env, seed=0, device="cpu"),
    }


@pytest.mark.parametrize("name", ["bc", "seqgail", "ppo", "maskable-ppo"])
def test_scores_rank_the_models_own_choice_first(env, models, name):
    """The ranking the layer uses agrees with the model: its deterministic action is the
    best-scored allowed move."""
    model = models[name]
    assert scorer_of(model) is model  # the protocol, whatever the class
    assert (scored_step(model) is not None) == (name == "seqgail")  # argmax_acts
    obs = _observations(env)
    masks = obs[:, env.unwrapped.mask_slice] > 0.5
    scores = action_scores(model)(obs, None, None)
    assert scores.shape == masks.shape
    if name == "seqgail":  # recurrent: predict each observation as the start of an episode
        starts = np.ones(len(obs), dtype=bool)
        state = tuple(np.zeros((2, len(obs), 64), dtype=np.float32) for _ in range(2))
        actions, _ = model.predict(obs, state, starts, deterministic=True)
        scores = model.policy.action_logits(obs, state, starts)
    elif name == "maskable-ppo":
        actions, _ = model.predict(obs, deterministic=True, action_masks=masks)
    else:
        actions, _ = model.predict(obs, deterministic=True)
    if name == "ppo":  # unmasked
        np.testing.assert_array_equal(actions, scores.argmax(1))
    else:
        np.testing.assert_array_equal(actions, np.where(masks, scores, -np.inf).argmax(1))


def test_bc_on_dict_observations_ranks_its_own_choice_first():
    """The actor scores of a multi-input policy read the dict observation whole (one row per
    observation, not one per key), and its deterministic action is the best allowed one."""
    env = gym.make("CrowdNav-CircleCrossing-v0", observation="dict")
    model = BC("MultiInputPolicy", env, seed=0)
    obs, _ = env.reset(seed=0)
    scores = action_scores(model)(obs, None, None)
    assert scores.shape == (1, env.action_space.n)
    action, _ = model.predict(obs, deterministic=True)
    masks = env.unwrapped.action_masks()
    assert int(action) == int(np.where(masks, scores[0], -np.inf).argmax())
    action, _ = shielded(model, env).predict(obs)
    assert masks[action]


def test_fcn_scores_have_one_value_per_move():
    env = gym.make("CrowdNav-CircleCrossing-v0", observation="dict")
    fcn = FCN(env, demonstrations=CIRCLE, n_epochs=1, max_episodes=3, seed=0, device="cpu")
    fcn.learn()
    obs, _ = env.reset(seed=0)
    assert action_scores(fcn)(obs, None, None).reshape(-1).shape == (env.action_space.n,)
    action, _ = shielded(fcn, env).predict(obs)
    assert env.unwrapped.action_masks()[action]


def test_shielded_seqgail_keeps_the_recurrent_state(env, models):
    """Behind the layer SeqGAIL's LSTM state evolves exactly as without it (the state reads
    observations only), and every move it makes is allowed."""
    model = models["seqgail"]
    policy = shielded(model, env, margin=0.1, lookahead=2)
    assert isinstance(policy, ShieldedPolicy)
    obs, _ = env.reset(seed=3, options={"scenario_seed": 2_000_003})
    state, plain_state, start = None, None, np.ones(1, dtype=bool)
    for _ in range(30):
        action, state = policy.predict(obs, state, start, deterministic=True)
        _, plain_state = model.predict(obs, plain_state, start, deterministic=True)
        np.testing.assert_array_equal(state[0], plain_state[0])
        assert env.unwrapped.action_masks()[action]
        start = np.zeros(1, dtype=bool)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    assert policy.stats.steps > 0


def test_shielded_seqgail_runs_its_lstm_once_per_step_with_the_same_moves(env, models):
    """``shielded`` gives SeqGAIL the one-pass step (scores and state from one LSTM step);
    its moves, states and counts equal the two-call layer's (predict, then scores) on
    whole episodes, for one observation and for a batch."""
    from crowdnav_env.safety import SafetyShield

    model = models["seqgail"]
    fast = shielded(model, env, margin=1.0)  # a wide margin: the layer changes moves
    assert fast.scored_step is not None
    layer = SafetyShield.for_env(env, margin=1.0)
    slow = ShieldedPolicy(model, env, layer, action_scores(model))
    calls = {"n": 0}
    step = model.policy._step

    def counted(*args, **kwargs):
        calls["n"] += 1
        return step(*args, **kwargs)

    model.policy._step = counted  # count the LSTM steps of the fast layer
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed, options={"scenario_seed": 2_000_000 + seed})
        fast_state = slow_state = None
        start = np.ones(1, dtype=bool)
        for _ in range(40):
            before = calls["n"]
            a, fast_state = fast.predict(obs, fast_state, start)
            assert calls["n"] == before + 1
            b, slow_state = slow.predict(obs, slow_state, start)
            assert a.shape == b.shape == () and a == b
            np.testing.assert_array_equal(fast_state[1], slow_state[1])
            start = np.zeros(1, dtype=bool)
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    del model.policy._step
    assert fast.stats == slow.stats and fast.stats.changed > 0
    batch = _observations(env)
    a, _ = fast.predict(batch)
    b, _ = slow.predict(batch)
    assert a.shape == (len(batch),)
    np.testing.assert_array_equal(a, b)


def test_model_without_scores_ranks_by_closeness(env):
    class Fixed:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.array(16), None

    assert action_scores(Fixed()) is None
    obs, _ = env.reset(seed=0)
    action, _ = shielded(Fixed(), env).predict(obs)
    assert env.unwrapped.action_masks()[action]


def test_protocol_docstring_doctest_passes():
    import doctest

    import seqgail_algo.common.scoring

    result = doctest.testmod(seqgail_algo.common.scoring, verbose=False)
    assert result.attempted > 0 and result.failed == 0
