"""DAgger: the expert labels the learner's states; BC retrains on the aggregate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env.splits import SPLITS
from seqgail_algo import BC, DAgger
from seqgail_algo.common.demonstrations import load_episodes

CIRCLE = "crowdnav/circle_crossing/rrtstar-v0"


@pytest.fixture(scope="module")
def env():
    return gym.make("CrowdNav-CircleCrossing-v0")


def test_rounds_add_expert_labels_of_the_learners_states(env):
    dagger = DAgger(env, CIRCLE, rounds=1, episodes_per_round=2, bc_kwargs={"n_epochs": 1})
    model = dagger.learn()
    assert isinstance(model, BC)
    demo_pairs = sum(e.length for e in load_episodes(CIRCLE))
    (round0,) = dagger.history
    assert round0["episodes"] == 2 and round0["labels"] > 0
    assert dagger.n_labels == demo_pairs + round0["labels"]
    # The labels are the expert's choices in the states the learner visited, reproducibly.
    learner = BC("MlpPolicy", env, CIRCLE, n_epochs=1, seed=0).learn()
    first, _ = dagger.label(learner, dagger.round_seeds(0))
    again, _ = dagger.label(learner, dagger.round_seeds(0))
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.observations, b.observations)
        assert len(a.observations) == a.length + 1
        assert (a.observations[:-1, env.unwrapped.mask_slice][np.arange(a.length), a.actions]).all()


def test_round_seeds_are_training_seeds_apart_from_the_datasets(env):
    shipped = {int(e.seed) for e in load_episodes(CIRCLE)}
    for seed in (0, 1):
        dagger = DAgger(env, CIRCLE, rounds=4, episodes_per_round=150, seed=seed)
        seeds = [s for r in range(4) for s in dagger.round_seeds(r)]
        assert len(set(seeds)) == 600 and not set(seeds) & shipped
        assert all(s in SPLITS["train"] for s in seeds)
    a = DAgger(env, CIRCLE, seed=0).round_seeds(3)
    b = DAgger(env, CIRCLE, seed=1).round_seeds(0)
    assert not set(a) & set(b)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rounds": -1}, "rounds must be"),
        ({"episodes_per_round": 0}, "episodes_per_round must be"),
        ({"rounds": 100, "episodes_per_round": 200}, "rounds \\* episodes_per_round"),
    ],
)
def test_bad_settings_raise(env, kwargs, message):
    with pytest.raises(ValueError, match=message):
        DAgger(env, CIRCLE, **kwargs)
