"""``mixed``: each seed draws one of the other families."""

from __future__ import annotations

import numpy as np

from crowdnav_env.scenarios.base import SCENARIOS, HumanParams, Scenario, register_scenario

MIXED_FAMILIES = ("circle_crossing", "square_crossing", "corridor", "room")


@register_scenario("mixed")
def mixed(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    families: tuple[str, ...] = MIXED_FAMILIES,
) -> Scenario:
    """Draw a family uniformly from ``families`` and generate it with its default options.

    :param families: the families to mix (names of registered scenarios other than mixed).
    """
    bad = [f for f in families if f not in SCENARIOS or f == "mixed"]
    if bad or not families:
        valid = sorted(set(SCENARIOS) - {"mixed"})
        raise ValueError(f"mixed: invalid families {list(bad) or families}; valid: {valid}")
    family = families[int(rng.integers(len(families)))]
    return SCENARIOS[family](rng, seed, params)
