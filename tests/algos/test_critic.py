"""The planner's learned score: the sequence discriminator trained as a critic, and the
selection modes that rank candidates by it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from crowdnav_env.episodes import run_episode
from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.safety import SafetyShield
from crowdnav_env.sim.predicted import predicted_world
from seqgail_algo.planner import (
    PathPlanner,
    PlannerConfig,
    sample_candidates,
    selection_scores,
    train_critic,
)

ROOM = "crowdnav/room/rrtstar-v0"


@pytest.fixture(scope="module")
def env():
    return gym.make("CrowdNav-v0")


@pytest.fixture(scope="module")
def critic(env, generator):
    th.manual_seed(0)
    return train_critic(
        generator, env, ROOM, max_demos=48, val_fraction=0.25, epochs=30, patience=4
    )


def test_training_separates_expert_from_generated_sequences_on_held_out_data(critic):
    """The copy of the barely pre-trained D starts near chance; trained, it tells the
    held-out demonstrations from the generator's paths on their scenarios."""
    s = critic.stats
    assert s["n_val"] == 12 and s["n_train"] == 36
    assert s["val_loss"] < s["start_val_loss"]
    assert s["val_accuracy"] >= max(0.7, s["start_val_accuracy"] + 0.1)
    assert s["val_prefix_accuracy"] > 0.6


def test_candidate_logits_are_the_sequence_logits_of_history_and_candidate(env, generator, critic):
    """Stepping D along a history then along each candidate gives D's logit of the whole
    (history + candidate) sequence, as D's own forward pass computes it."""
    env.reset(seed=3)
    u = env.unwrapped
    world = predicted_world(CrowdSnapshot.from_env(env), u.scenario, u.config, u.horizon, 0)
    start = (u.robot_position, u.last_displacement, u.step_count)
    shield = SafetyShield.for_env(env)
    rng = np.random.default_rng(0)
    c = sample_candidates(
        world, generator, None, start, 4, 6, rng, shield, record_observations=True
    )
    assert c.observations is not None and c.observations.shape[:2] == (4, 6)
    got = critic.candidate_logits(c, critic.initial_state())
    d = critic.discriminator
    for k in range(4):
        n = int(c.n_steps[k])
        obs = th.as_tensor(c.observations[k : k + 1, :n])
        act = th.as_tensor(c.actions[k : k + 1, :n])
        with th.no_grad():
            want = float(d(obs, act, th.tensor([n]))[0])
        assert got[k] == pytest.approx(want, abs=1e-5)
        assert not c.observations[k, n:].any()  # zeros after the row stopped


def test_selection_modes_rank_as_documented():
    collided = np.array([False, True, False])
    cost = np.array([3.0, 1.0, 2.0])
    logits = np.array([-2.0, 5.0, 4.0])  # the critic likes 1 best, then 2
    score = {
        mode: selection_scores(PlannerConfig.from_kwargs(selection=mode), collided, cost, logits)
        for mode in ("cost", "critic", "both")
    }
    np.testing.assert_array_equal(score["cost"], cost)  # the cost as it is: argmin 1
    assert np.argmin(score["cost"]) == 1
    neg_log_d = np.log1p(np.exp(-logits))
    np.testing.assert_allclose(score["critic"], neg_log_d + 100.0 * collided)
    assert np.argmin(score["critic"]) == 2  # the best-liked that does not collide
    np.testing.assert_allclose(score["both"], cost + neg_log_d)
    heavy = PlannerConfig.from_kwargs(selection="both", critic_weight=10.0)
    np.testing.assert_allclose(
        selection_scores(heavy, collided, cost, logits), cost + 10 * neg_log_d
    )
    with pytest.raises(ValueError, match=r"selection='both' needs \['critic_logits'\]"):
        selection_scores(PlannerConfig.from_kwargs(selection="both"), collided, cost)


def test_the_planner_ranks_by_its_critic(env, generator, critic):
    planner = PathPlanner(
        generator, env, n_candidates=4, plan_horizon=8, selection="critic", critic=critic
    )
    rec = run_episode(env, planner, 1_000_002)
    assert len(rec.robot_path) > 1 and planner.stats.plans >= 1


def test_config_errors_are_clear(env, generator, critic):
    with pytest.raises(ValueError, match="selection must be one of"):
        PathPlanner(generator, env, selection="discriminator")
    with pytest.raises(ValueError, match="selection='critic' ranks by a critic: pass critic="):
        PathPlanner(generator, env, selection="critic")
    with pytest.raises(ValueError, match="selection='cost' ignores the critic"):
        PathPlanner(generator, env, critic=critic)
    with pytest.raises(ValueError, match="critic_weight must be"):
        PlannerConfig.from_kwargs(critic_weight=-1.0)
    with pytest.raises(ValueError, match="n_negatives must be an int >= 1, got 0; epochs"):
        train_critic(generator, env, ROOM, n_negatives=0, epochs=0)
    with pytest.raises(ValueError, match="robot_visible=False"):
        train_critic(generator, gym.make("CrowdNav-v0", robot_visible=True), ROOM)


def test_the_selection_rows_are_listed_but_not_in_a_quick_default():
    from seqgail_algo.benchmark.methods import METHODS, get_methods, is_ablation

    rows = [f"{b}+plan-{s}" for b in ("bc-lstm", "seqgail") for s in ("critic", "irl", "both")]
    assert all(METHODS[r].needs == r.split("+")[0] and is_ablation(r) for r in rows)
    assert not is_ablation("seqgail+plan") and not is_ablation("bc+plan-critic")
    assert not set(rows) & {m.name for m in get_methods(None, ablations=False)}
