"""The room family's compiled generator makes the scenarios of its former numpy generator."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from crowdnav_env.scenarios import HumanParams, make_scenario
from crowdnav_env.scenarios.base import SCENARIOS, _family_key
from crowdnav_env.scenarios.sampling import ScenarioGenerationError
from crowdnav_env.scenarios.seeds import seeded_generator
from tests.room_reference import reference_room

DEFAULTS: dict[str, Any] = {
    "room_size": 10.0,
    "n_furniture": (2, 5),
    "furniture_size": (0.4, 2.0),
    "min_separation": 6.0,
    "group_fraction": 0.0,
}
OPTIONS: list[dict[str, Any]] = [
    {},
    {"group_fraction": 0.4},
    {"group_fraction": 1.0, "n_furniture": (0, 8)},
    {"room_size": 6.0, "n_furniture": (3, 10), "min_separation": 3.0},
    {"room_size": 20.0, "furniture_size": (1.0, 4.0), "group_fraction": 0.25},
]
PEOPLE = [(5, False), (12, True), (0, True), (1, True), (3, False), (7, True)]


def _same(a, b) -> None:
    for name in ("bounds", "robot_start", "robot_goal", "human_starts", "human_waypoints"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.human_radii, b.human_radii)
    np.testing.assert_array_equal(a.human_speeds, b.human_speeds)
    assert len(a.obstacles) == len(b.obstacles)
    for p, q in zip(a.obstacles, b.obstacles, strict=True):
        np.testing.assert_array_equal(p, q)
    assert (a.on_goal, a.options, a.robot_radius) == (b.on_goal, b.options, b.robot_radius)


def _live(rng: np.random.Generator) -> tuple:
    """The state that decides the next draws (a half-word that is not held is stale)."""
    st = rng.bit_generator.state
    return st["state"], st["has_uint32"], st["uinteger"] if st["has_uint32"] else None


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(o) or "defaults")
def test_compiled_room_equals_the_numpy_generator_bit_for_bit(options):
    compared = 0
    for n, randomize in PEOPLE:
        params = HumanParams(n_humans=n, randomize_attributes=randomize)
        for seed in range(25):
            mine = seeded_generator(seed, _family_key("room"))
            theirs = seeded_generator(seed, _family_key("room"))
            try:
                want = reference_room(theirs, seed, params, **{**DEFAULTS, **options})
            except ScenarioGenerationError as err:
                with pytest.raises(ScenarioGenerationError, match=str(err)[:40]):
                    SCENARIOS["room"](mine, seed, params, **options)
                continue
            _same(SCENARIOS["room"](mine, seed, params, **options), want)
            # the generator is handed back where the numpy generator left it
            assert _live(mine) == _live(theirs)
            compared += 1
    assert compared > 100


def test_compiled_room_fails_as_the_numpy_generator_does():
    """Each way a room cannot be made, with the numpy generator's message."""
    cases = [
        (HumanParams(n_humans=50), {"room_size": 4.0, "n_furniture": (0, 0)}, "placed"),
        (HumanParams(n_humans=40), {"room_size": 5.0, "group_fraction": 1.0}, "standing"),
        (HumanParams(n_humans=3), {"room_size": 4.0, "n_furniture": (50, 50)}, "layout"),
    ]
    for params, options, what in cases:
        options = {"min_separation": 2.0, **options}
        with pytest.raises(ScenarioGenerationError) as want:
            reference_room(seeded_generator(1, _family_key("room")), 1, params,
                           **{**DEFAULTS, **options})  # fmt: skip
        with pytest.raises(ScenarioGenerationError) as got:
            make_scenario("room", 1, params, options)
        assert str(got.value) == str(want.value)
        assert what in str(got.value)


def test_mixed_rooms_continue_the_mixed_generator():
    """The mixed family draws a family first (a buffered 32-bit half): its rooms equal the
    numpy generator's from that state."""
    params = HumanParams(n_humans=6, randomize_attributes=True)
    rooms = 0
    for seed in range(40):
        scenario = make_scenario("mixed", seed, params, {"families": ["room", "corridor"]})
        if scenario.family != "room":
            continue
        rng = seeded_generator(seed, _family_key("mixed"))
        assert int(rng.integers(2)) == 0
        _same(scenario, reference_room(rng, seed, params, **DEFAULTS))
        rooms += 1
    assert rooms >= 10
