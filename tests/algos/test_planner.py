"""The planner: a trained generator sampling whole paths on the predicted crowd."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env.episodes import run_episode
from crowdnav_env.features import DEFAULT_WEIGHTS, CrowdSnapshot
from crowdnav_env.safety import SafetyShield
from crowdnav_env.sim.predicted import predicted_world
from seqgail_algo import BC
from seqgail_algo.planner import PathPlanner, PlannerConfig, sample_candidates

ROOM = "crowdnav/room/rrtstar-v0"


@pytest.fixture(scope="module")
def env():
    return gym.make("CrowdNav-v0")


def _candidates(env, model, k=8, horizon=12, seed=0):
    u = env.unwrapped
    world = predicted_world(CrowdSnapshot.from_env(env), u.scenario, u.config, u.horizon, 0)
    shield = SafetyShield.for_env(env)
    start = (u.robot_position, u.last_displacement, u.step_count)
    rng = np.random.default_rng(seed)
    return world, shield, sample_candidates(world, model, None, start, k, horizon, rng, shield)


def test_candidates_are_paths_the_world_walks_and_the_first_is_greedy(env, generator):
    """Each row's positions are its moves walked through the world's transitions, only the
    layer's moves are taken, and row 0 is the generator's argmax path."""
    env.reset(seed=2)
    world, shield, c = _candidates(env, generator)
    assert c.actions.shape == (8, 12) and c.positions.shape == (8, 13, 2)
    state = None
    for row in range(8):
        pos = c.positions[row, :1].copy()
        disp = np.zeros((1, 2))
        if row == 0:
            state = None
        for h in range(int(c.n_steps[row])):
            step = np.array([h])
            vec, _ = world.observe(pos, disp, step)
            a = c.actions[row, h]
            assert shield.safe_masks(vec)[0, a]
            if row == 0:
                scores, state = generator.scored_step(vec, state, np.zeros(1, dtype=bool))
                safe = shield.safe_masks(vec)[0]
                assert a == np.argmax(np.where(safe, scores[0], -np.inf))
            tr = world.transition(pos, np.array([a]), step)
            disp, pos = tr.positions - pos, tr.positions
            np.testing.assert_array_equal(pos[0], c.positions[row, h + 1])
        assert (c.actions[row, c.n_steps[row] :] == -1).all()
    assert not np.array_equal(c.actions[0], c.actions[1])  # sampled, not all greedy


def test_the_planner_acts_safely_and_replans_on_schedule(env, generator):
    """Whole episodes: every move allowed and clear by the layer's rule, a plan every
    ``replan_every`` decisions or sooner, and the same path twice for the same seed."""
    planner = PathPlanner(generator, env, n_candidates=8, plan_horizon=16, replan_every=4)
    paths = []
    for _ in range(2):
        obs, _ = env.reset(options={"scenario_seed": 1_000_000})
        state, start = None, np.ones(1, dtype=bool)
        while True:
            safe = planner.shield.safe_masks(obs)[0]
            action, state = planner.predict(obs, state, start)
            assert safe[int(action)]
            start = np.zeros(1, dtype=bool)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        paths.append(env.unwrapped.robot_path)
    np.testing.assert_array_equal(paths[0], paths[1])
    s = planner.stats
    assert s.decisions == 2 * (len(paths[0]) - 1)
    assert s.decisions / 4 <= s.plans <= s.decisions


def test_it_plans_with_a_memoryless_learner_too(env):
    """BC has no recurrent state; the planner samples from its scores all the same."""
    bc = BC("MlpPolicy", env, ROOM, n_epochs=1, seed=0).learn()
    rec = run_episode(env, PathPlanner(bc, env, n_candidates=4, plan_horizon=8), 1_000_001)
    assert len(rec.robot_path) > 1


def test_bad_input_is_refused(env, generator):
    with pytest.raises(ValueError, match="n_candidates must be an int >= 1"):
        PathPlanner(generator, env, n_candidates=0)
    with pytest.raises(ValueError, match="unknown setting 'candidates'"):
        PlannerConfig.from_kwargs(candidates=3)
    with pytest.raises(TypeError, match="ActionScorer"):
        PathPlanner(object(), env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="acts in one env"):
        PathPlanner(generator, env).predict(np.stack([obs, obs]))


def test_refined_plans_are_followed_safely(env, generator):
    """With refinement the planner follows the shortcut path by the expert's rule; every
    executed move is still one the layer allows."""
    planner = PathPlanner(generator, env, n_candidates=8, plan_horizon=16, refine=True)
    obs, _ = env.reset(options={"scenario_seed": 1_000_002})
    state, start = None, np.ones(1, dtype=bool)
    for _ in range(30):
        safe = planner.shield.safe_masks(obs)[0]
        action, state = planner.predict(obs, state, start)
        assert safe[int(action)] and state.path is not None
        start = np.zeros(1, dtype=bool)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    assert planner.stats.plans >= 1


def test_the_candidate_seeded_rrtstar_samples_near_the_candidates_from_its_own_stream(
    env, generator
):
    """``rrt_samples``: the RRT*'s biased samples are the candidates' points (with no
    jitter), and its random stream is not the one an RRT* expert seeded alike draws from (no
    samples shared with the reference expert)."""
    from crowdnav_env.planning.rrtstar import RRTStarConfig, plan
    from seqgail_algo.planner.config import Refinement
    from seqgail_algo.planner.planner import candidate_resampler, seeded_rrtstar

    env.reset(options={"scenario_seed": 1_000_002})
    snapshot = CrowdSnapshot.from_env(env)
    _, _, cands = _candidates(env, generator)
    hook = candidate_resampler(cands, Refinement(rrt_bias=1.0, rrt_jitter=0.0), snapshot.bounds)
    samples = np.full((50, 2), np.nan)
    hook(np.random.default_rng(0), samples)
    live = ~cands.collided if (~cands.collided).any() else np.ones(len(cands.collided), bool)
    points = np.concatenate(
        [cands.positions[k, 1 : cands.n_steps[k] + 1] for k in np.flatnonzero(live)]
    )
    assert all(np.isclose(points, s).all(axis=1).any() for s in samples)

    seq = np.random.SeedSequence([0, 1_000_002, 0])  # as the expert seeds its plan here
    expert = plan(
        snapshot,
        env.unwrapped.robot_position,
        RRTStarConfig(n_samples=200),
        seed=int(seq.generate_state(1)[0]),
    )
    ours = seeded_rrtstar(
        cands, snapshot, Refinement(rrt_samples=200, rrt_bias=0.0), DEFAULT_WEIGHTS, seq
    )
    assert ours.n_nodes != expert.n_nodes or not np.array_equal(ours.path, expert.path)


def test_rrt_refined_plans_are_followed_safely(env, generator):
    planner = PathPlanner(generator, env, n_candidates=8, plan_horizon=16, rrt_samples=150)
    obs, _ = env.reset(options={"scenario_seed": 1_000_002})
    state, start, paths = None, np.ones(1, dtype=bool), 0
    for _ in range(20):
        safe = planner.shield.safe_masks(obs)[0]
        action, state = planner.predict(obs, state, start)
        assert safe[int(action)]
        paths += state.path is not None
        start = np.zeros(1, dtype=bool)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    assert paths >= 1


def test_the_plan_rrt_rows_refine_by_the_chosen_rrtstar_unless_the_budget_says(env, generator):
    from seqgail_algo.benchmark.budget import Budget, parse_budget
    from seqgail_algo.benchmark.methods import PLAN_RRT_SETTINGS, get_methods

    defaults = {m.name for m in get_methods(None, ablations=False)}
    assert {"bc-lstm+plan-rrt", "seqgail+plan-rrt"} <= defaults
    row = next(m for m in get_methods(["seqgail+plan-rrt"]))
    refinement = row.policy(generator, env, Budget()).config.refinement
    assert refinement.rrt_samples == PLAN_RRT_SETTINGS["rrt_samples"] > 0
    assert refinement.rrt_bias == PLAN_RRT_SETTINGS["rrt_bias"]
    budget = parse_budget(["planner.rrt_samples=300"], Budget())
    assert row.policy(generator, env, budget).config.refinement.rrt_samples == 300
    plain = next(m for m in get_methods(["seqgail+plan"]))
    assert plain.policy(generator, env, Budget()).config.refinement.rrt_samples == 0
