"""The safety layer: predicted gaps, never a masked move, never a change to a safe move."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import reference

from crowdnav_env.agents import GoalSeekingPolicy
from crowdnav_env.safety import SafetyShield, ShieldedPolicy
from crowdnav_env.sim.world import PERSON_FEATURES


@pytest.fixture(scope="module")
def env():
    return gym.make("CrowdNav-CircleCrossing-v0")


@pytest.fixture(scope="module")
def shield(env):
    return SafetyShield.for_env(env, margin=0.1, lookahead=2)


def _empty_obs(env) -> np.ndarray:
    """An observation with nobody around and every move allowed."""
    cfg = env.unwrapped.config
    obs = np.zeros(env.observation_space.shape, dtype=np.float32)
    obs[0] = 5.0
    obs[env.unwrapped.mask_slice] = 1.0
    obs[4 + PERSON_FEATURES * cfg.k_nearest : env.unwrapped.mask_slice.start] = cfg.ray_range
    return obs


def _with_person(obs, slot, rel, vel, radii=0.6) -> np.ndarray:
    o = obs.copy()
    base = 4 + PERSON_FEATURES * slot
    o[base : base + 2] = rel
    o[base + 2 : base + 4] = vel
    o[base + 4] = np.linalg.norm(rel) - radii
    o[base + 5] = 1.0
    return o


def _real_observations(env, seeds) -> np.ndarray:
    """Up to 25 observations of a straight-to-the-goal walk in each scenario of ``seeds``."""
    policy = GoalSeekingPolicy(env.unwrapped.config, avoid_people=False)
    observations = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        for _ in range(25):
            observations.append(obs)
            obs, _, term, trunc, _ = env.step(policy.predict(obs)[0])
            if term or trunc:
                break
    return np.asarray(observations)


def test_predicted_gaps_match_a_fine_time_sampling(env, shield):
    rng = np.random.default_rng(0)
    obs = _empty_obs(env)
    for slot in range(3):
        obs = _with_person(obs, slot, rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2))
    gaps = shield.predicted_gaps(obs)[0]
    t = np.linspace(0, shield.lookahead * env.unwrapped.config.dt, 20001)
    people = obs[4 : 4 + 3 * PERSON_FEATURES].reshape(3, PERSON_FEATURES)
    for a, end in enumerate(shield.lattice):
        robot = end[None] / env.unwrapped.config.dt * t[:, None]
        d = [
            np.linalg.norm(p[:2] + p[2:4] * t[:, None] - robot, axis=1).min()
            - (np.linalg.norm(p[:2]) - p[4])
            for p in people
        ]
        assert gaps[a] == pytest.approx(min(d), abs=1e-4)


def test_compiled_gaps_match_the_numpy_reference(env, shield):
    rng = np.random.default_rng(3)
    k = env.unwrapped.config.k_nearest
    people = np.zeros((200, k, PERSON_FEATURES))
    people[..., 0:4] = rng.uniform(-3, 3, (200, k, 4))
    people[..., 4] = np.linalg.norm(people[..., 0:2], axis=-1) - rng.uniform(0.3, 0.9, (200, k))
    people[..., 5] = rng.random((200, k)) < 0.7
    dt = env.unwrapped.config.dt
    obs = np.repeat(_empty_obs(env)[None], 200, 0).astype(np.float64)
    obs[:, 4 : 4 + PERSON_FEATURES * k] = people.reshape(200, -1)
    want = reference.predicted_gaps(people, shield.lattice, dt, shield.lookahead * dt)
    np.testing.assert_allclose(shield.predicted_gaps(obs), want, rtol=1e-9, atol=1e-9)


def test_nobody_around_changes_nothing(env, shield):
    obs = _empty_obs(env)
    assert np.isinf(shield.predicted_gaps(obs)).all()
    actions = np.arange(env.action_space.n)
    out, changed = shield.choose(np.repeat(obs[None], len(actions), 0), actions)
    np.testing.assert_array_equal(out, actions)
    assert not changed.any()


def test_a_person_walking_at_the_robot_forces_a_detour(env, shield):
    # A person 1.2 m straight ahead (towards the goal) walking at the robot at 1 m/s.
    obs = _with_person(_empty_obs(env), 0, np.array([1.2, 0.0]), np.array([-1.0, 0.0]))
    straight = 16  # full step towards the goal
    gaps = shield.predicted_gaps(obs)[0]
    assert gaps[straight] < shield.margin
    out, changed = shield.choose(obs, np.array(straight))
    assert changed[0] and gaps[out[0]] >= shield.margin
    # Without scores it keeps closest to the wanted move: a neighbouring heading or length.
    assert out[0] != env.action_space.n - 1


def test_scores_decide_among_the_clear_moves(env, shield):
    obs = _with_person(_empty_obs(env), 0, np.array([1.2, 0.0]), np.array([-1.0, 0.0]))
    gaps = shield.predicted_gaps(obs)[0]
    scores = np.zeros((1, env.action_space.n))
    favourite = int(np.flatnonzero(gaps >= shield.margin)[-1])
    scores[0, favourite] = 5.0
    out, _ = shield.choose(obs, np.array(16), scores)
    assert out[0] == favourite


def test_when_nothing_is_clear_it_takes_the_largest_gap(env):
    shield = SafetyShield.for_env(env, margin=5.0, lookahead=1)  # no move keeps 5 m
    obs = _with_person(_empty_obs(env), 0, np.array([1.0, 0.3]), np.array([0.0, 0.0]))
    gaps = shield.predicted_gaps(obs)[0]
    out, _ = shield.choose(obs, np.array(16))
    assert gaps[out[0]] == gaps.max()


def test_never_a_masked_move_and_never_a_change_to_a_safe_one(env, shield):
    """Real observations, random (also masked) actions: the result is allowed whenever any
    move is, and an allowed action with a clear predicted gap is kept."""
    rng = np.random.default_rng(1)
    obs = _real_observations(env, range(6))
    actions = rng.integers(env.action_space.n, size=len(obs))
    out, changed = shield.choose(obs, actions)
    allowed = shield.allowed(obs)
    rows = np.arange(len(obs))
    assert allowed[rows, out].all()
    safe = allowed[rows, actions] & (shield.predicted_gaps(obs)[rows, actions] >= shield.margin)
    assert not changed[safe].any()
    assert changed[~allowed[rows, actions]].all()


def test_safe_masks_are_the_stochastic_form_of_choose(env):
    """The argmax of scores masked by ``safe_masks`` is what ``choose`` makes of the scores'
    own argmax: on real observations, random scores, also when nothing is clear."""
    rng = np.random.default_rng(2)
    obs = _real_observations(env, range(4))
    for margin in (0.1, 5.0):  # 5 m: nothing is ever clear, only the safest move is left
        shield = SafetyShield.for_env(env, margin=margin, lookahead=2)
        masks = shield.safe_masks(obs)
        allowed = shield.allowed(obs)
        assert (masks <= allowed).all() and masks.any(axis=1).all()
        if margin == 5.0:
            assert (masks.sum(axis=1) == 1).all()
        scores = rng.normal(size=masks.shape)
        out, _ = shield.choose(obs, np.argmax(np.where(allowed, scores, -np.inf), 1), scores)
        np.testing.assert_array_equal(out, np.argmax(np.where(masks, scores, -np.inf), 1))


def test_shielded_policy_passes_state_and_counts(env):
    class Recurrent:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.array(16), ("state", 0 if state is None else state[1] + 1)

    policy = ShieldedPolicy(Recurrent(), env, SafetyShield.for_env(env, margin=0.1))
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(5):
        action, state = policy.predict(obs, state)
        assert action.shape == () and env.unwrapped.action_masks()[action]
        obs, *_ = env.step(action)
    assert state == ("state", 4)
    assert policy.stats.steps == 5 and 0 <= policy.stats.changed <= 5


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"margin": -0.1}, "margin must be"), ({"lookahead": 0}, "lookahead must be")],
)
def test_bad_settings_raise(env, kwargs, message):
    with pytest.raises(ValueError, match=message):
        SafetyShield.for_env(env, **kwargs)


def test_wrong_observation_shape_raises(shield):
    with pytest.raises(ValueError, match="slots"):
        shield.predicted_gaps(np.zeros(10))
