"""The benchmark's fixed test sets: test-split scenario seeds only.

The four CrowdNav sets of the thesis (ch. 4) are the default; ``highway`` (highway-env's
``highway-fast-v0``, an IDM / MOBIL expert; the ``highway`` extra) is chosen by name only.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

import crowdnav_env
from crowdnav_env.splits import SPLITS


def ensure_registered(env_id: str) -> None:
    """Register highway-env's ids when ``env_id`` is not registered yet (a fresh worker
    process has imported only ``crowdnav_env``); without the extra, nothing happens and
    Gymnasium names the missing id."""
    if env_id not in gym.registry:
        with contextlib.suppress(ImportError):
            import crowdnav_highway  # noqa: F401  (registers highway-env's ids)


def make_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` after :func:`ensure_registered`."""
    ensure_registered(env_id)
    return gym.make(env_id, **kwargs)


@dataclass(frozen=True)
class TestSet:
    """One test set: an env id, the demonstrations learners train on, the test seeds.

    :param name: short name used on the command line and in file names.
    :param title: human-readable title for the report.
    :param env_id: the registered env the methods are evaluated in.
    :param demos: the Minari id of the expert's demonstrations (training seeds) for this
        set: shipped (CrowdNav) or generated into the benchmark's cache (``highway``).
    :param domain: ``"crowdnav"`` or ``"highway"``: which methods apply, how episodes are
        measured and which table the report draws.
    :param expert: the demonstrator (``DEMONSTRATORS``) whose episodes the learners imitate.
    """

    __test__ = False  # not a pytest class

    name: str
    title: str
    env_id: str
    demos: str
    domain: str = "crowdnav"
    expert: str = "rrtstar"

    @property
    def crowdnav(self) -> bool:
        return self.domain == "crowdnav"

    def seeds(self, episodes: int) -> list[int]:
        """The first ``episodes`` scenario seeds of the test split."""
        test = SPLITS["test"]
        if not isinstance(episodes, int) or not 1 <= episodes <= len(test):
            raise ValueError(f"episodes must be an int in 1..{len(test)}, got {episodes!r}")
        return list(test[:episodes])

    def make_env(self, **kwargs: Any) -> gym.Env:
        """The evaluation env (``kwargs``: extra options such as ``observation="dict"``)."""
        return make_env(self.env_id, **kwargs)

    def env_options(self) -> dict[str, Any]:
        """The registered options of :attr:`env_id` (scenario family, people; none for
        another env than CrowdNav)."""
        return dict(crowdnav_env.ENV_IDS.get(self.env_id, {}))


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
        TestSet(
            "highway",
            "highway-fast-v0 (highway-env, 3 lanes, IDM / MOBIL expert)",
            "highway-fast-v0",
            "highway-fast/highway-idm-v0",
            domain="highway",
            expert="highway-idm",
        ),
    )
}

#: The sets a benchmark runs when none are named: the four CrowdNav sets.
DEFAULT_SETS: tuple[str, ...] = ("open", "room", "dense", "corridor")


def get_set(name: str) -> TestSet:
    """The test set ``name`` (``ValueError`` listing the valid names otherwise)."""
    if name not in TEST_SETS:
        raise ValueError(f"unknown test set {name!r}; valid: {sorted(TEST_SETS)}")
    return TEST_SETS[name]
