"""The benchmark's four fixed test sets (thesis ch. 4): test-split scenario seeds only."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym

import crowdnav_env
from crowdnav_env.splits import SPLITS


@dataclass(frozen=True)
class TestSet:
    """One test set: an env id, the demonstrations learners train on, the test seeds.

    :param name: short name used on the command line and in file names.
    :param title: human-readable title for the report.
    :param env_id: the registered env the methods are evaluated in.
    :param demos: the Minari id of the RRT* demonstrations (training seeds) for this set.
    """

    __test__ = False  # not a pytest class

    name: str
    title: str
    env_id: str
    demos: str

    def seeds(self, episodes: int) -> list[int]:
        """The first ``episodes`` scenario seeds of the test split."""
        test = SPLITS["test"]
        if not isinstance(episodes, int) or not 1 <= episodes <= len(test):
            raise ValueError(f"episodes must be an int in 1..{len(test)}, got {episodes!r}")
        return list(test[:episodes])

    def make_env(self, **kwargs: Any) -> gym.Env:
        """The evaluation env (``kwargs``: extra options such as ``observation="dict"``)."""
        return gym.make(self.env_id, **kwargs)

    def env_options(self) -> dict[str, Any]:
        """The registered options of :attr:`env_id` (scenario family, people)."""
        return dict(crowdnav_env.ENV_IDS[self.env_id])


TEST_SETS: dict[str, TestSet] = {
    s.name: s
    for s in (
        TestSet(
            "open",
            "Set-1 open crossing (circle crossing, 5 people)",
            "CrowdNav-CircleCrossing-v0",
            "crowdnav/circle_crossing/rrtstar-v0",
        ),
        TestSet(
            "room",
            "Set-2 cluttered room (furniture, 5 people)",
            "CrowdNav-v0",
            "crowdnav/room/rrtstar-v0",
        ),
        TestSet(
            "dense",
            "Set-3 dense crowd (circle crossing, 20 people)",
            "CrowdNav-DenseCrossing-v0",
            "crowdnav/dense_crossing/rrtstar-v0",
        ),
        TestSet(
            "corridor",
            "Set-4 corridor (10 people)",
            "CrowdNav-Corridor-v0",
            "crowdnav/corridor/rrtstar-v0",
        ),
    )
}


def get_set(name: str) -> TestSet:
    """The test set ``name`` (``ValueError`` listing the valid names otherwise)."""
    if name not in TEST_SETS:
        raise ValueError(f"unknown test set {name!r}; valid: {sorted(TEST_SETS)}")
    return TEST_SETS[name]
