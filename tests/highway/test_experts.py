"""The highway-env experts and episode figures, on real highway-env envs (skipped without
the ``highway`` extra)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("highway_env")

from crowdnav_env.agents.demonstrators import Demonstrator
from crowdnav_highway import (
    IDMExpert,
    LookaheadExpert,
    play_episode,
    summarize,
)
from crowdnav_highway.expert import IDMParams

SEEDS = (1_000_000, 1_000_001, 1_000_002)  # validation seeds


@pytest.fixture
def highway():
    env = gym.make("highway-fast-v0")
    yield env
    env.close()


def test_experts_are_demonstrators():
    for expert in (IDMExpert(), LookaheadExpert()):
        assert isinstance(expert, Demonstrator)
        assert expert.metadata["expert"] == expert.name


def test_the_old_path_is_an_alias():
    """``crowdnav_env.highway`` (the domain's path before it became a package of its own) gives
    the same modules, so the factories earlier datasets record still resolve."""
    import importlib

    import crowdnav_highway
    from crowdnav_env.agents.demonstrators import _import_factory, get_demonstrator_factory

    old = importlib.import_module("crowdnav_env.highway")
    assert old.IDMExpert is IDMExpert and old.play_episode is play_episode
    assert importlib.import_module("crowdnav_env.highway.expert") is crowdnav_highway.expert
    assert importlib.import_module("crowdnav_env.highway.metrics") is crowdnav_highway.metrics
    assert _import_factory("crowdnav_env.highway.expert:LookaheadExpert") is LookaheadExpert
    assert get_demonstrator_factory("highway-idm") is IDMExpert


def test_idm_expert_drives_better_than_keeping_its_lane(highway):
    expert = IDMExpert()
    driven = [play_episode(highway, expert.act, s, on_reset=expert.reset) for s in SEEDS]
    idle = [play_episode(highway, lambda env, obs: 1, s) for s in SEEDS]
    ours, theirs = summarize(driven), summarize(idle)
    assert ours["crash_rate"] <= theirs["crash_rate"]
    assert ours["return"] > theirs["return"]
    assert ours["lane_changes"] > 0  # it does use MOBIL's lane changes


def test_episode_figures_agree_with_the_actions(highway):
    expert = IDMExpert()
    stats = play_episode(highway, expert.act, SEEDS[0], on_reset=expert.reset)
    assert stats.steps == len(stats.actions) > 0
    assert 0 <= stats.lane_changes <= stats.steps
    assert set(stats.actions) <= set(range(highway.action_space.n))
    again = play_episode(highway, expert.act, SEEDS[0], on_reset=expert.reset)
    assert again == stats  # seeded envs and a deterministic expert


def test_lookahead_leaves_the_env_it_plans_in_untouched(highway):
    highway.reset(seed=SEEDS[1])
    expert = LookaheadExpert(horizon=2)
    expert.reset(highway)
    ego = highway.unwrapped.vehicle
    before = (ego.position.copy(), ego.speed, highway.unwrapped.time)
    action = expert.act(highway, None)
    assert action in highway.unwrapped.action_type.get_available_actions()
    assert np.array_equal(ego.position, before[0]) and ego.speed == before[1]
    assert highway.unwrapped.time == before[2]
    assert expert.last_planning_time > 0


def test_predict_uses_the_env_given_at_construction(highway):
    highway.reset(seed=SEEDS[2])
    action, state = IDMExpert(env=highway).predict(None)
    assert state is None and int(action) in range(highway.action_space.n)
    with pytest.raises(ValueError, match="needs the env"):
        IDMExpert().predict(None)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"politeness": 1.5}, "politeness"),
        ({"min_gain": -1.0}, "min_gain"),
        ({"max_braking": 0.0}, "max_braking"),
        ({"brake": 1.0, "accelerate": 0.5}, "brake"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IDMParams(**kwargs)
    with pytest.raises(ValueError, match=match):
        IDMExpert(**kwargs)


def test_lookahead_settings_are_checked():
    with pytest.raises(ValueError, match="horizon"):
        LookaheadExpert(horizon=0)
    with pytest.raises(ValueError, match="gamma"):
        LookaheadExpert(gamma=0.0)


def test_other_action_types_are_refused():
    env = gym.make("highway-fast-v0", config={"action": {"type": "ContinuousAction"}})
    env.reset(seed=SEEDS[0])
    with pytest.raises(ValueError, match="DiscreteMetaAction"):
        IDMExpert().reset(env)
    env.close()


def test_summarize_needs_episodes():
    with pytest.raises(ValueError, match="at least one"):
        summarize([])
