"""Fixtures shared by the learners' tests."""

from __future__ import annotations

import pytest

#: The shipped room demonstrations.
ROOM = "crowdnav/room/rrtstar-v0"


@pytest.fixture(scope="module")
def generator(env):
    """A small recurrent generator for the planner's tests: SeqGAIL's maximum-likelihood
    pre-training, one epoch on 20 room demonstrations, in the test module's ``env`` (a room)."""
    from seqgail_algo import SeqGAIL

    return SeqGAIL(
        "MlpLstmPolicy", env, ROOM, max_demos=20, pretrain_epochs=1, seed=0, device="cpu"
    ).learn(0)
