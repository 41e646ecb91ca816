"""``mixed``: each seed draws one of the other families."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from crowdnav_env.scenarios.base import SCENARIOS, HumanParams, Scenario, register_scenario

MIXED_FAMILIES = ("circle_crossing", "square_crossing", "corridor", "room")


def _check(options: Mapping[str, Any]) -> Iterator[str]:
    families = options["families"]
    valid = sorted(set(SCENARIOS) - {"mixed"})
    if not isinstance(families, list | tuple) or not families:
        yield f"families must be a non-empty list of scenario names from {valid}, got {families!r}"
        return
    bad = [f for f in families if not isinstance(f, str) or f not in valid]
    if bad:
        yield f"families: invalid name(s) {bad} in {list(families)}; valid: {valid}"


@register_scenario("mixed", check=_check)
def mixed(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    families: tuple[str, ...] = MIXED_FAMILIES,
) -> Scenario:
    """Draw a family uniformly from ``families`` and generate it with its default options.

    :param families: the families to mix: a non-empty list or tuple of names of registered
        scenarios other than mixed (a repeated name is drawn more often).
    """
    family = families[int(rng.integers(len(families)))]
    return SCENARIOS[family](rng, seed, params)
