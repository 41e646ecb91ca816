"""SeqGAIL's generic engine on highway-env: Monte-Carlo completions on env copies, in this
process or in worker processes, give the same rewards (skipped without the ``highway``
extra)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

pytest.importorskip("highway_env")

from crowdnav_highway import IDMExpert
from seqgail_algo import SeqGAIL

#: 6 steps an episode, so that completing every prefix stays cheap.
SHORT = {"config": {"duration": 6}}


def _demos(env: gym.Env, seeds: range) -> list[dict]:
    expert, out = IDMExpert(), []
    for s in seeds:
        obs, _ = env.reset(seed=s)
        expert.reset(env)
        observations, actions, done = [obs], [], False
        while not done:
            a = expert.act(env, obs)
            obs, _, terminated, truncated, _ = env.step(a)
            observations.append(obs)
            actions.append(a)
            done = terminated or truncated
        out.append(
            {"observations": np.array(observations), "actions": np.array(actions), "seed": s}
        )
    return out


def test_paths_and_completions_in_worker_processes_equal_those_in_this_one():
    env = gym.make("highway-fast-v0", **SHORT)
    model = SeqGAIL(
        "MlpLstmPolicy",
        env,
        _demos(env, range(4)),
        lambda_=1.0,
        pretrain_epochs=1,
        d_pretrain_epochs=0,
        val_fraction=0.0,
        seed=0,
        device="cpu",
    )
    model.learn(0)
    engine = model.prepare().engine

    def generate(workers: int, trace: bool = True):
        engine.workers = workers
        gen = th.Generator().manual_seed(1)
        return engine.generate(
            model.policy, model.discriminator, np.arange(4), generator=gen, trace=trace
        )

    paths = generate(1)
    assert int(paths.lengths.min()) >= 2
    for other in (generate(2), generate(1, trace=False)):  # the same paths
        assert th.equal(paths.actions, other.actions) and th.equal(paths.lengths, other.lengths)
        np.testing.assert_array_equal(paths.d_prob, other.d_prob)
    assert generate(2, trace=False).trace is None
    assert [len(s) for s in generate(2).trace.snapshots] == paths.lengths.tolist()
    with pytest.raises(ValueError, match="needs paths made by its generate"):
        engine.step_rewards(generate(1, trace=False), model.rollout_policy, model.discriminator, 2)

    def rewards(workers: int):
        engine.workers = workers
        return engine.step_rewards(
            paths,
            model.rollout_policy,
            model.discriminator,
            2,
            generator=th.Generator().manual_seed(5),
            state_values=True,
        )

    one, two = rewards(1), rewards(2)
    assert one.mc_steps == two.mc_steps > 0
    assert th.equal(one.rewards, two.rewards) and th.equal(one.values, two.values)
    # Another seed samples other completions.
    engine.workers = 1
    other = engine.step_rewards(
        paths, model.rollout_policy, model.discriminator, 2, generator=th.Generator().manual_seed(6)
    )
    assert not th.equal(other.rewards, one.rewards)


def test_rollout_workers_reach_the_engine_and_are_checked():
    env = gym.make("highway-fast-v0", **SHORT)
    demos = _demos(env, range(2))
    with pytest.raises(ValueError, match="rollout_workers must be an int >= 1"):
        SeqGAIL("MlpLstmPolicy", env, demos, lambda_=1.0, rollout_workers=0)
    model = SeqGAIL("MlpLstmPolicy", env, demos, lambda_=1.0, pretrain_epochs=0, seed=0)
    assert model.prepare().engine.workers == 1
    model.configure(rollout_workers=2)
    assert model.prepare().engine.workers == 2  # the engine is rebuilt
