"""The datasets shipped under demos/ load with no set-up and replay in today's env: exactly on the
machine that recorded them, elsewhere within the reproducibility contract (tests/reset_arrays)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from reset_arrays import OBS_ATOL

import crowdnav_env
from crowdnav_env.datasets import episode_seed

SHIPPED = {
    "crowdnav/circle_crossing/rrtstar-v0": "CrowdNav-CircleCrossing-v0",
    "crowdnav/room/rrtstar-v0": "CrowdNav-v0",
    "crowdnav/dense_crossing/rrtstar-v0": "CrowdNav-DenseCrossing-v0",
    "crowdnav/corridor/rrtstar-v0": "CrowdNav-Corridor-v0",
}


@pytest.mark.parametrize(("dataset_id", "env_id"), SHIPPED.items())
def test_shipped_dataset_loads_and_replays(dataset_id, env_id):
    env = gym.make(env_id)
    ds = crowdnav_env.load_demonstrations(dataset_id, env=env)
    assert ds.total_episodes == 200
    seeds = []
    for k, ep in enumerate(ds.iterate_episodes()):
        seeds.append(episode_seed(ep))
        if k < 2:  # the env is deterministic: the stored actions reproduce the observations
            obs, _ = env.reset(seed=seeds[-1], options={"scenario_seed": seeds[-1]})
            replay = [obs]
            for a in ep.actions:
                obs, *_ = env.step(int(a))
                replay.append(obs)
            np.testing.assert_allclose(np.asarray(replay), ep.observations, rtol=0, atol=OBS_ATOL)
    assert len(set(seeds)) == 200
    assert all(s in crowdnav_env.SPLITS["train"] for s in seeds)
    assert ds.observation_space.dtype == np.float32


@pytest.mark.parametrize("dataset_id", ["crowdnav/room/rrtstar-v0", "crowdnav/corridor/rrtstar-v0"])
def test_todays_expert_reproduces_the_shipped_actions(dataset_id):
    """The expert is deterministic: today's code chooses the shipped datasets' actions."""
    from crowdnav_env.planning import RRTStarExpert

    env = gym.make(SHIPPED[dataset_id])
    ds = crowdnav_env.load_demonstrations(dataset_id)
    for k, ep in enumerate(ds.iterate_episodes()):
        if k == 2:
            break
        seed = episode_seed(ep)
        obs, _ = env.reset(seed=seed, options={"scenario_seed": seed})
        expert = RRTStarExpert(env)
        actions = []
        for _ in ep.actions:
            a, _ = expert.predict(obs)
            actions.append(a)
            obs, *_ = env.step(a)
        np.testing.assert_array_equal(actions, ep.actions)
