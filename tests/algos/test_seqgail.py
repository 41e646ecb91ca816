"""SeqGAIL: construction and validation, each learning phase on a tiny budget, the two
rollout engines (batched tape vs env copies), predict on single and vectorised envs,
save/load, determinism, the generic-env fallback, and a real learning check."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv

import crowdnav_env  # noqa: F401
from crowdnav_env.datasets import load_demonstrations
from crowdnav_env.splits import SPLITS
from seqgail_algo import SeqGAIL
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.seqgail.rollouts import CopyRollouts, TapeRollouts

ROOM = "crowdnav/room/rrtstar-v0"
CIRCLE = "crowdnav/circle_crossing/rrtstar-v0"
TINY = dict(
    pretrain_epochs=2,
    d_pretrain_epochs=1,
    d_epochs=1,
    batch_size=4,
    n_rollouts=2,
    max_demos=12,
    seed=0,
)


@pytest.fixture
def room_env(make_env):
    return make_env("CrowdNav-v0")


def _state_dicts(model: SeqGAIL) -> dict[str, dict]:
    return {
        "policy": model.policy.state_dict(),
        "rollout": model.rollout_policy.state_dict(),
        "disc": model.discriminator.state_dict(),
    }


def _equal_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(th.equal(a[k], b[k]) for k in a)


# ------------------------------------------------------------------------ construction
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_rollouts": 0}, "n_rollouts must be an int >= 1, got 0"),
        ({"lambda_": 1.5}, r"lambda_ must be in \[0, 1\]"),
        ({"baseline": -0.1}, r"baseline must be in \[0, 1\]"),
        ({"clip_value": 0.0}, "clip_value must be > 0 or None"),
        ({"rollout_update_rate": 2.0}, "rollout_update_rate"),
        ({"batch_size": 2.5}, "batch_size must be an int"),
        ({"pg_learning_rate": float("nan")}, "pg_learning_rate must be > 0"),
        ({"max_turn_deg": 0}, "max_turn_deg"),
        ({"val_fraction": 1.0}, "val_fraction"),
        ({"policy_kwargs": {"hidden": 3}}, "unknown policy_kwargs"),
        ({"state_baseline": 1}, "state_baseline must be True or False"),
        ({"val_selection": "yes"}, "val_selection must be True or False"),
        ({"shield_margin": -0.1}, "shield_margin must be a finite number >= 0"),
        ({"shield_lookahead": 0}, "shield_lookahead must be an int >= 1"),
        ({"path_coef": -0.5}, "path_coef must be a finite number >= 0"),
        ({"path_scale": 0.0}, "path_scale must be > 0"),
    ],
)
def test_bad_hyperparameters_raise(room_env, kwargs, match):
    with pytest.raises(ValueError, match=match):
        SeqGAIL("MlpLstmPolicy", room_env, demonstrations=ROOM, **kwargs)


def test_configure_validates_and_rebuilds_the_reward(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    engine = model.prepare().engine
    assert model.configure(n_rollouts=3, state_baseline=False) is model
    assert model.n_rollouts == 3 and model.prepare().engine is engine  # reward unchanged
    model.configure(lambda_=1.0)
    assert model.prepare().engine.reward.lambda_ == 1.0
    with pytest.raises(ValueError, match="cannot configure"):
        model.configure(d_layers=3)
    with pytest.raises(ValueError, match="shield_margin must be"):
        model.configure(n_rollouts=5, shield_margin=-1.0)
    assert model.n_rollouts == 3 and model.shield_margin == 0.1  # left unchanged


def test_needs_demonstrations_and_flat_or_dict_observations(make_env):
    with pytest.raises(ValueError, match="needs demonstrations="):
        SeqGAIL("MlpLstmPolicy", make_env("CrowdNav-v0"))
    with pytest.raises(ValueError, match="take 'MultiInputLstmPolicy'"):
        SeqGAIL("MlpLstmPolicy", make_env("CrowdNav-v0", observation="dict"), demonstrations=ROOM)
    tuple_env = make_env("CrowdNav-v0")
    tuple_env.observation_space = spaces.Tuple((spaces.Box(0, 1, (3,)), spaces.Discrete(2)))
    with pytest.raises(ValueError, match="expected a Box observation space or CrowdNav's dict"):
        SeqGAIL("MlpLstmPolicy", tuple_env, demonstrations=ROOM)
    # A Box of more than one dimension is flattened: here 192 values, not the room's.
    image_env = make_env("CrowdNav-v0")
    image_env.observation_space = spaces.Box(0, 1, (3, 8, 8))
    model = SeqGAIL("MlpLstmPolicy", image_env, demonstrations=ROOM, **TINY)
    assert model.policy.core.lstm.input_size == 192


def test_demonstrations_from_another_world_are_refused(make_env):
    model = SeqGAIL("MlpLstmPolicy", make_env("CrowdNav-CircleCrossing-v0"), ROOM, **TINY)
    with pytest.raises(ValueError, match=r"different world.*scenario"):
        model.learn(0)


@pytest.mark.parametrize("form", ["id", "path", "dataset", "episodes"])
def test_demonstrations_in_every_form(room_env, form):
    ds = load_demonstrations(ROOM)
    demos = {
        "id": ROOM,
        "path": ds.storage.data_path,
        "dataset": ds,
        "episodes": list(ds.iterate_episodes())[:12],
    }[form]
    model = SeqGAIL("MlpLstmPolicy", room_env, demonstrations=demos, **TINY)
    model.learn(0)
    assert model._pretrained and model._d_pretrained
    assert len(model._train_demos) + len(model._val_demos) == 12


# ---------------------------------------------------------------------------- learning
def test_each_phase_on_a_tiny_budget(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, val_selection=False, **TINY)
    before = _state_dicts(model)["policy"]
    before = {k: v.clone() for k, v in before.items()}
    model.learn(0)  # MLE pre-training of G, then D's pre-training
    assert model.num_timesteps == 0 and model.mc_timesteps == 0
    pretrained = {k: v.clone() for k, v in model.policy.state_dict().items()}
    assert not _equal_state(before, pretrained)
    assert _equal_state(pretrained, model.rollout_policy.state_dict())
    model.learn(60)  # adversarial rounds until 60 generated steps
    assert model.num_timesteps >= 60
    assert model.mc_timesteps > model.num_timesteps  # completions are counted apart
    assert model._rounds >= 1
    assert not _equal_state(pretrained, model.policy.state_dict())
    # the rollout network is a delayed copy: between the pre-trained and the current G
    roll = model.rollout_policy.state_dict()["action_net.0.weight"]
    g, g0 = model.policy.state_dict()["action_net.0.weight"], pretrained["action_net.0.weight"]
    assert not th.equal(roll, g) and not th.equal(roll, g0)


def test_val_selection_ends_on_the_best_round_of_the_same_training(room_env):
    settings = TINY | {"max_demos": 40, "pg_learning_rate": 1e-2}  # 4 held-out demos
    last = SeqGAIL("MlpLstmPolicy", room_env, ROOM, val_selection=False, **settings)
    best = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **settings)
    for model in (last, best):
        model.learn(0)
    start = best.val_scores()["distance_metric"]
    assert start == last.val_scores()["distance_metric"]
    for model in (last, best):
        model.learn(1000)
    assert last._rounds == best._rounds >= 3 and last.selected_round is None
    assert best.selected_round is not None and 0 <= best.selected_round <= best._rounds
    # the same rounds were trained (scoring draws no randomness); the kept one is the best
    kept = best.val_scores()["distance_metric"]
    assert kept <= min(start, last.val_scores()["distance_metric"])
    same = _equal_state(best.policy.state_dict(), last.policy.state_dict())
    assert same == (best.selected_round == best._rounds)
    rollout_is_generator = _equal_state(best.policy.state_dict(), best.rollout_policy.state_dict())
    assert rollout_is_generator == (best.selected_round != best._rounds)


def test_clamping_holds_after_every_update(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, clip_value=0.05, **TINY)
    model.learn(30)
    top = max(float(p.detach().abs().max()) for p in model.discriminator.parameters())
    assert top <= 0.05 + 1e-7
    unclamped = SeqGAIL("MlpLstmPolicy", room_env, ROOM, clip_value=None, **TINY)
    unclamped.learn(0)
    assert max(float(p.detach().abs().max()) for p in unclamped.discriminator.parameters()) > 0.05


def test_step_rewards_lie_in_range_and_last_step_is_the_path_reward(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    engine = model.prepare().engine
    paths = engine.generate(model.policy, model.discriminator, np.arange(6))
    scored = engine.step_rewards(paths, model.rollout_policy, model.discriminator, 3)
    lo, hi = model.reward_config.bounds
    r = scored.rewards[paths.valid]
    assert float(r.min()) >= lo - 1e-6 and float(r.max()) <= hi + 1e-6
    last = scored.rewards[th.arange(6), paths.lengths - 1].numpy()
    np.testing.assert_allclose(last, paths.reward, rtol=1e-6)
    assert float(scored.rewards[~paths.valid].abs().sum()) == 0.0


def test_tape_and_copy_engines_agree_exactly(room_env):
    """Greedy completions: the batched tape engine equals stepping env copies."""
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    demos = model._train_demos[:3]
    tape = TapeRollouts(room_env.unwrapped.config, 100, demos, model.reward_config)
    copies = CopyRollouts(gym.make("CrowdNav-v0"), demos, model.reward_config)
    idx = np.arange(3)
    a = tape.generate(model.policy, model.discriminator, idx, deterministic=True)
    b = copies.generate(model.policy, model.discriminator, idx, deterministic=True)
    assert th.equal(a.actions, b.actions) and th.equal(a.lengths, b.lengths)
    np.testing.assert_allclose(a.d_prob, b.d_prob, rtol=1e-6)
    np.testing.assert_allclose(a.q, b.q, rtol=1e-9)
    ra = tape.step_rewards(a, model.rollout_policy, model.discriminator, 2, deterministic=True)
    rb = copies.step_rewards(b, model.rollout_policy, model.discriminator, 2, deterministic=True)
    assert ra.mc_steps == rb.mc_steps > 0
    th.testing.assert_close(ra.rewards, rb.rewards, rtol=1e-5, atol=1e-6)
    # ... and with the safety layer in generation and completions, and the state values
    shield = model.safety_shield
    a = tape.generate(model.policy, model.discriminator, idx, True, shield=shield)
    b = copies.generate(model.policy, model.discriminator, idx, True, shield=shield)
    assert th.equal(a.actions, b.actions) and th.equal(a.masks, b.masks)
    kw = dict(deterministic=True, shield=shield, state_values=True)
    ra = tape.step_rewards(a, model.rollout_policy, model.discriminator, 2, **kw)
    rb = copies.step_rewards(b, model.rollout_policy, model.discriminator, 2, **kw)
    assert ra.mc_steps == rb.mc_steps > 0
    th.testing.assert_close(ra.rewards, rb.rewards, rtol=1e-5, atol=1e-6)
    th.testing.assert_close(ra.values, rb.values, rtol=1e-5, atol=1e-6)


def test_path_term_scores_closeness_to_the_scenarios_demonstrated_path(room_env):
    """R gains path_coef * exp(-D(P, P_demo) / path_scale), D the mean distance of the
    path's points to the same scenario's demonstrated path; both engines agree on it, in
    generation and in the completions."""
    from crowdnav_env.metrics import directed_distance

    kw = dict(TINY, path_coef=2.0, path_scale=0.3, refinement=False)
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **kw)
    model.learn(0)
    demos = model._train_demos[:3]
    cfg = model.reward_config
    tape = TapeRollouts(room_env.unwrapped.config, 100, demos, cfg)
    copies = CopyRollouts(gym.make("CrowdNav-v0"), demos, cfg)
    idx = np.arange(3)
    a = tape.generate(model.policy, model.discriminator, idx, deterministic=True)
    b = copies.generate(model.policy, model.discriminator, idx, deterministic=True)
    d = np.array(
        [
            directed_distance(p, demos[i].positions)
            for p, i in zip(a.positions, a.demo_index, strict=True)
        ]
    )
    assert (d > 0).all()  # the generated paths are not the demonstrations
    without = 0.5 * (a.d_prob - 0.5) + 0.5 * a.q
    np.testing.assert_allclose(a.reward, without + 2.0 * np.exp(-d / 0.3), rtol=1e-9)
    np.testing.assert_allclose(b.reward, a.reward, rtol=1e-6)
    ra = tape.step_rewards(a, model.rollout_policy, model.discriminator, 2, deterministic=True)
    rb = copies.step_rewards(b, model.rollout_policy, model.discriminator, 2, deterministic=True)
    th.testing.assert_close(ra.rewards, rb.rewards, rtol=1e-5, atol=1e-6)
    hi = cfg.bounds[1]
    assert hi == pytest.approx(0.25 + 0.5 + 2.0)
    assert float(ra.rewards[a.valid].max()) <= hi
    with pytest.raises(ValueError, match="needs the path term T"):
        cfg.reward(a.d_prob, a.q, a.invalid)
    assert cfg.path_value(0.0) == 1.0  # the demonstration itself


def test_q_modes_match_counts_or_cap_the_cost():
    """q_mode "match" (the thesis) penalises any weighted count difference; "cost" only a
    weighted cost above the demonstration's. Unknown modes raise."""
    from seqgail_algo.seqgail.rewards import RewardConfig

    demo = np.array([[2.0, 1.0, 0.5]])
    cheaper = demo - np.array([[0.2, 0.1, 0.0]])
    dearer = demo + np.array([[0.2, 0.0, 0.1]])
    match, cost = RewardConfig(), RewardConfig(q_mode="cost")
    w = np.asarray(match.weights)
    for counts in (cheaper, dearer):
        expected = np.exp(-np.abs(counts - demo) @ w)
        np.testing.assert_allclose(match.q_value(counts, demo), expected)
    np.testing.assert_allclose(cost.q_value(cheaper, demo), [1.0])
    np.testing.assert_allclose(cost.q_value(dearer, demo), np.exp(-(dearer - demo) @ w))
    assert match.q_value(demo, demo)[0] == cost.q_value(demo, demo)[0] == 1.0
    with pytest.raises(ValueError, match="q_mode must be one of"):
        RewardConfig(q_mode="feature")


def test_state_values_are_the_previous_steps_reward(room_env):
    """V_t = R_{t-1}, V_0 from completions of the empty prefix; when generation and the
    completions are the same greedy policy, every R_t and V_t is the path's own reward (an
    advantage of zero: the action changed nothing the rollout policy would not do)."""
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)  # the rollout network equals G after pre-training
    engine = model.prepare().engine
    paths = engine.generate(model.policy, model.discriminator, np.arange(5), deterministic=True)
    scored = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, 2, True, state_values=True
    )
    for i, n in enumerate(paths.lengths.tolist()):
        np.testing.assert_allclose(scored.values[i, 1:n], scored.rewards[i, : n - 1])
        np.testing.assert_allclose(scored.rewards[i, :n], paths.reward[i], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(scored.values[i, :n], paths.reward[i], rtol=1e-5, atol=1e-6)
    assert 0.0 <= scored.all_failed_rate <= 1.0
    sampled = engine.step_rewards(paths, model.rollout_policy, model.discriminator, 3)
    assert sampled.values is None


def test_action_values_of_the_generated_actions_are_their_step_rewards(room_env):
    """Q(s_t, a_t) of the generated action, completed greedily, is R_t; another action
    gives another value somewhere."""
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    engine = model.prepare().engine
    paths = engine.generate(model.policy, model.discriminator, np.arange(4), deterministic=True)
    scored = engine.step_rewards(paths, model.rollout_policy, model.discriminator, 1, True)
    rows, ts = np.nonzero(paths.valid.numpy())
    args = (model.rollout_policy, model.discriminator, 1, True)
    q = engine.action_values(paths, rows, ts, paths.actions.numpy()[rows, ts], *args)
    np.testing.assert_allclose(q, scored.rewards.numpy()[rows, ts], rtol=1e-5, atol=1e-6)
    other = engine.action_values(paths, rows, ts, np.full(len(rows), 32), *args)  # stay
    assert not np.allclose(other, q)
    with pytest.raises(ValueError, match="every t must be a step of its path"):
        engine.action_values(paths, np.array([0]), paths.lengths[:1].numpy(), [0], *args)


def test_common_noise_gives_the_same_sample_to_the_same_copy_and_step():
    from seqgail_algo.seqgail.rollouts.base import CommonNoise

    gumbel = CommonNoise.draw(2, 3, 5, 4, th.Generator().manual_seed(0))
    key = np.array([[0, 1], [0, 1], [1, 1], [0, 2]])
    noise = CommonNoise(gumbel, key)
    logits = th.zeros((4, 4))
    a = noise.actions(logits, np.arange(4), np.array([2, 2, 2, 2]))
    assert a[0] == a[1] == gumbel[0, 1, 2].argmax()
    assert a[2] == gumbel[1, 1, 2].argmax() and a[3] == gumbel[0, 2, 2].argmax()
    assert noise.rows(slice(2, 4)).key.tolist() == [[1, 1], [0, 2]]


def test_shielded_generation_samples_among_the_layers_moves(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    engine = model.prepare().engine
    shield = model.safety_shield
    paths = engine.generate(model.policy, model.discriminator, np.arange(8), shield=shield)
    assert paths.masks is not None and paths.masks.shape == (*paths.actions.shape, 33)
    valid = paths.valid.numpy()
    obs = paths.observations.numpy()[valid]
    np.testing.assert_array_equal(paths.masks.numpy()[valid], shield.safe_masks(obs))
    assert paths.masks.gather(-1, paths.actions[..., None])[..., 0][paths.valid].all()
    plain = engine.generate(model.policy, model.discriminator, np.arange(8))
    assert plain.masks is None


def test_no_monte_carlo_ablation_gives_every_step_the_path_reward(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, monte_carlo=False, **TINY)
    model.learn(30)
    assert model.mc_timesteps == 0
    engine = model.prepare().engine
    paths = engine.generate(model.policy, model.discriminator, np.arange(4))
    r = engine.sequence_rewards(paths).rewards
    for i, n in enumerate(paths.lengths.tolist()):
        assert th.all(r[i, :n] == float(paths.reward[i]))


def test_same_seed_same_model(room_env, make_env):
    a = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY).learn(30)
    b = SeqGAIL("MlpLstmPolicy", make_env("CrowdNav-v0"), ROOM, **TINY).learn(30)
    assert _equal_state(a.policy.state_dict(), b.policy.state_dict())
    assert _equal_state(a.discriminator.state_dict(), b.discriminator.state_dict())


# -------------------------------------------------------------------------- prediction
def test_predict_on_a_vec_env_with_state_and_episode_start(make_env):
    venv = DummyVecEnv([lambda: gym.make("CrowdNav-v0")] * 2)
    model = SeqGAIL("MlpLstmPolicy", venv, ROOM, **TINY)
    model.learn(0)
    obs = venv.reset()
    actions, state = model.predict(obs, deterministic=True)
    assert actions.shape == (2,) and state[0].shape == (2, 2, 64)
    obs2, *_ = venv.step(actions)
    a_reset, s_reset = model.predict(
        obs2, state=state, episode_start=np.ones(2), deterministic=True
    )
    a_fresh, s_fresh = model.predict(obs2, deterministic=True)
    np.testing.assert_array_equal(a_reset, a_fresh)
    np.testing.assert_array_equal(s_reset[0], s_fresh[0])
    assert not np.array_equal(state[0], s_fresh[0])
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean)
    single, _ = model.predict(obs[0], deterministic=True)
    assert np.shape(single) == () and single == actions[0]
    with pytest.raises(ValueError, match="state must be"):
        model.predict(obs, state=(np.zeros((2, 1, 64)), np.zeros((2, 1, 64))))


def test_masks_are_respected(room_env):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    obs, _ = room_env.reset(seed=1)
    only = np.zeros(33, dtype=bool)
    only[7] = True
    for deterministic in (True, False):
        a, _ = model.predict(obs, action_masks=only, deterministic=deterministic)
        assert a == 7
    # from the observation's mask slots: never a masked action over a whole episode
    for seed in range(3):
        obs, _ = room_env.reset(seed=seed)
        state, start, done = None, np.ones(1), False
        while not done:
            a, state = model.predict(obs, state=state, episode_start=start)
            assert room_env.unwrapped.action_masks()[a]
            obs, _, term, trunc, _ = room_env.step(a)
            start, done = np.zeros(1), term or trunc


def test_predict_path_equals_the_training_path(room_env):
    """``predict`` / ``action_logits`` (one-row steps, masks applied in numpy) give the logits
    and states of the torch path that training differentiates (``step_logits``), bit for
    bit, with episode starts and all-masked rows."""
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(0)
    policy = model.policy
    space = room_env.observation_space
    space.seed(0)
    obs = np.stack([space.sample() for _ in range(4)])
    obs[2, policy.mask_slice] = 0.0  # nothing allowed: that row stays unmasked
    rng = np.random.default_rng(0)
    state = tuple(rng.normal(size=(2, 4, 64)).astype(np.float32) for _ in range(2))
    start = np.array([True, False, False, True])
    logits = policy.action_logits(obs, state, start)
    _, (h, c) = model.predict(obs, state=state, episode_start=start, deterministic=True)
    keep = th.as_tensor(1.0 - start.astype(np.float32))[None, :, None]
    with th.no_grad():
        ref, (h_ref, c_ref) = policy.step_logits(
            th.as_tensor(obs), (th.as_tensor(state[0]) * keep, th.as_tensor(state[1]) * keep)
        )
    np.testing.assert_array_equal(logits, ref.numpy())
    np.testing.assert_array_equal(h, h_ref.numpy())
    np.testing.assert_array_equal(c, c_ref.numpy())
    assert (logits[2] > -1e7).all() and (logits[[0, 1, 3]] <= -1e7).any()


def test_save_load_round_trip(room_env, tmp_path):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.learn(30)
    model.save(tmp_path / "m.zip")
    loaded = SeqGAIL.load(tmp_path / "m.zip", env=room_env)
    for (name, a), b in zip(
        _state_dicts(model).items(), _state_dicts(loaded).values(), strict=True
    ):
        assert _equal_state(a, b), name
    for opt_a, opt_b in (
        (model.policy.optimizer, loaded.policy.optimizer),
        (model.d_optimizer, loaded.d_optimizer),
    ):
        sa, sb = opt_a.state_dict()["state"], opt_b.state_dict()["state"]
        assert sa.keys() == sb.keys() and all(
            th.equal(sa[k]["exp_avg"], sb[k]["exp_avg"]) for k in sa
        )
    obs, _ = room_env.reset(seed=4)
    a1, s1 = model.predict(obs, deterministic=True)
    a2, s2 = loaded.predict(obs, deterministic=True)
    assert a1 == a2 and np.array_equal(s1[0], s2[0])
    assert loaded._pretrained and loaded.demonstrations == ROOM
    loaded.learn(20, reset_num_timesteps=False)  # carries on without pre-training again
    assert loaded.num_timesteps >= model.num_timesteps + 20
    predict_only = SeqGAIL.load(tmp_path / "m.zip")
    assert predict_only.predict(obs, deterministic=True)[0] == a1


# ---------------------------------------------------------------- generic-env fallback
class LineWorld(gym.Env):
    """A tiny Discrete env: walk right along a line of 8 cells to the goal at the end."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, (8,), np.float32)
        self.action_space = spaces.Discrete(3)  # left, stay, right

    def _obs(self) -> np.ndarray:
        o = np.zeros(8, dtype=np.float32)
        o[self.x] = 1.0
        return o

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = int(self.np_random.integers(0, 4))
        return self._obs(), {}

    def step(self, action):
        self.x = int(np.clip(self.x + int(action) - 1, 0, 7))
        done = self.x == 7
        return self._obs(), float(done), done, False, {"is_success": done}


def _line_demos(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    demos = []
    for s in range(n):
        env = LineWorld()
        obs, _ = env.reset(seed=s)
        observations, actions = [obs], []
        done = False
        while not done:
            obs, _, done, _, _ = env.step(2)
            observations.append(obs)
            actions.append(2)
        demos.append((np.array(observations), np.array(actions)))
    return demos


def test_generic_env_fallback_copies_the_env_and_learns():
    env = gym.wrappers.TimeLimit(LineWorld(), 20)
    with pytest.raises(ValueError, match=r"lambda_=1\.0"):
        SeqGAIL("MlpLstmPolicy", env, _line_demos(6), seed=0).learn(0)
    with pytest.raises(ValueError, match="path_coef > 0 needs a CrowdNav env"):
        SeqGAIL("MlpLstmPolicy", env, _line_demos(6), lambda_=1.0, path_coef=1.0)
    model = SeqGAIL(
        "MlpLstmPolicy",
        env,
        _line_demos(10),
        lambda_=1.0,
        pretrain_epochs=0,
        batch_size=4,
        n_rollouts=2,
        pg_learning_rate=1e-2,
        seed=0,
    )
    model.learn(200)
    assert isinstance(model._engine, CopyRollouts)
    assert model.mc_timesteps > 0
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action in (0, 1, 2)


# ----------------------------------------------------------------------- it does learn
def test_learning_beats_random_and_approaches_the_expert(make_env):
    """Circle crossing: after pre-training and a few adversarial rounds SeqGAIL reaches the
    goal far more often than a random masked policy, and its distance metric to the expert's
    paths on held-out test seeds is well below the untrained generator's."""
    from crowdnav_env.evaluation import compare, play, summarize_comparison
    from crowdnav_env.planning import RRTStarExpert

    env = make_env("CrowdNav-CircleCrossing-v0")
    seeds = [SPLITS["test"].start + i for i in range(12)]
    expert = play(env, RRTStarExpert(env), seeds)
    model = SeqGAIL(
        "MlpLstmPolicy", env, CIRCLE, max_demos=100, batch_size=16, n_rollouts=4, seed=0
    )
    untrained = summarize_comparison(compare(play(env, model, seeds), expert))
    model.learn(300)
    trained = summarize_comparison(compare(play(env, model, seeds), expert))

    rng = np.random.default_rng(0)

    class RandomMasked:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            allowed = np.flatnonzero(env.unwrapped.action_masks())
            return rng.choice(allowed), None

    random = summarize_comparison(compare(play(env, RandomMasked(), seeds), expert))
    assert trained["success_rate"] >= random["success_rate"] + 0.5
    assert trained["mean_distance_metric"] < 0.5 * untrained["mean_distance_metric"]
    assert load_episodes(CIRCLE, max_episodes=1)[0].success is not None


def test_eval_callback_and_progress_bar_work_during_learn(room_env, make_env, tmp_path):
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.monitor import Monitor

    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    eval_cb = EvalCallback(
        Monitor(make_env("CrowdNav-v0")), n_eval_episodes=1, eval_freq=20, log_path=str(tmp_path)
    )
    model.learn(45, callback=eval_cb, progress_bar=True)
    assert eval_cb.n_calls == model.num_timesteps  # one call per generated env step
    assert len(eval_cb.evaluations_results) == model.num_timesteps // 20
    assert (tmp_path / "evaluations.npz").exists()


def test_memoryless_mlp_generator(room_env, tmp_path):
    """ "MlpPolicy": the same algorithm with a feed-forward generator (dummy state)."""
    model = SeqGAIL("MlpPolicy", room_env, ROOM, **TINY)
    model.learn(30)
    assert not hasattr(model.policy.core, "lstm")
    obs, _ = room_env.reset(seed=2)
    a1, state = model.predict(obs, deterministic=True)
    assert state[0].shape == (1, 1, 1)
    a2, _ = model.predict(obs, state=state, deterministic=True)
    assert a1 == a2  # no memory: the same observation gives the same action
    model.save(tmp_path / "mlp.zip")
    loaded = SeqGAIL.load(tmp_path / "mlp.zip", env=room_env)
    assert loaded.predict(obs, deterministic=True)[0] == a1


def test_load_into_another_world_raises_unless_allowed(room_env, make_env, tmp_path):
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **TINY)
    model.save(tmp_path / "m.zip")
    crowded = make_env("CrowdNav-v0", n_humans=20)
    with pytest.raises(ValueError, match="n_humans: model 5 vs env 20"):
        SeqGAIL.load(tmp_path / "m.zip", env=crowded)
    other = SeqGAIL.load(tmp_path / "m.zip", env=crowded, allow_other_world=True)
    assert other.safety_shield is not None and other._crowdnav[0].n_humans == 20
    same = SeqGAIL.load(tmp_path / "m.zip", env=make_env("CrowdNav-v0"))
    assert same._crowdnav[0].n_humans == 5


def test_a_dataset_without_its_world_is_refused(room_env, tmp_path):
    """Even opened without verification, a dataset that records no world is not trained on."""
    import json
    import shutil

    shutil.copytree(load_demonstrations(ROOM).spec.data_path, tmp_path / "data")
    meta_path = tmp_path / "data" / "metadata.json"
    meta = json.loads(meta_path.read_text())
    del meta["crowdnav"]["env_config"]
    meta_path.write_text(json.dumps(meta))
    dataset = load_demonstrations(str(tmp_path), verify="none")
    with pytest.raises(ValueError, match="record no CrowdNav world"):
        SeqGAIL("MlpLstmPolicy", room_env, dataset, **TINY).prepare()


def test_pretraining_logs_every_epoch(room_env, tmp_path):
    """MLE pre-training dumps one logged row per epoch (step = the epoch), not only the last
    epoch's values, so that tensorboard / progress.csv draw its curve."""
    from stable_baselines3.common.logger import configure

    settings = {**TINY, "pretrain_epochs": 3, "pretrain_patience": 10}
    model = SeqGAIL("MlpLstmPolicy", room_env, ROOM, **settings)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    stats = model.pretrain_generator()
    model.logger.close()
    rows = (tmp_path / "progress.csv").read_text().splitlines()
    header = rows[0].split(",")
    epochs = [r.split(",")[header.index("pretrain/epochs")] for r in rows[1:]]
    assert [e for e in epochs if e] == ["1", "2", "3"] and stats["epochs"] == 3
    nll = [r.split(",")[header.index("pretrain/train_nll")] for r in rows[1:]]
    assert len([v for v in nll if v]) == 3
