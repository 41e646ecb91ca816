"""Scenario seed splits, fixed once in code: training never touches test seeds.

Seeds index scenarios within a family (``make_scenario(family, seed)``); the same ranges
apply to every family.
"""

from __future__ import annotations

SPLITS: dict[str, range] = {
    "train": range(0, 1_000_000),
    "validation": range(1_000_000, 1_100_000),
    "test": range(2_000_000, 2_100_000),
}


def split_of(seed: int) -> str:
    """The split a scenario seed belongs to (``ValueError`` outside every split)."""
    for name, r in SPLITS.items():
        if seed in r:
            return name
    raise ValueError(f"scenario seed {seed} is in no split; splits: {SPLITS}")
