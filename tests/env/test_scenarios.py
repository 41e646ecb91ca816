"""Scenario generators: valid, deterministic, read-only worlds."""

from __future__ import annotations

import numpy as np
import pytest
from reference import connected

from crowdnav_env import geometry
from crowdnav_env.scenarios import SCENARIOS, HumanParams, Scenario, make_scenario
from crowdnav_env.scenarios.sampling import path_exists

FAMILIES = ("circle_crossing", "square_crossing", "corridor", "room", "mixed")
DENSE_FAMILIES = ("circle_crossing", "square_crossing", "room")
SEEDS = (0, 1, 7, 123_456)

CASES = [(f, n) for f in FAMILIES for n in (0, 5, 20)] + [(f, 50) for f in DENSE_FAMILIES]


def test_registry_holds_every_family():
    assert set(FAMILIES) <= set(SCENARIOS)


def assert_valid(s: Scenario) -> None:
    smap = s.static_map
    r, rr = s.human_radii, s.robot_radius
    starts = s.human_starts
    h = s.n_humans
    assert starts.shape == (h, 2)
    assert s.human_waypoints.ndim == 3
    assert s.human_waypoints.shape[0] == h and s.human_waypoints.shape[2] == 2
    assert r.shape == (h,) and s.human_speeds.shape == (h,)
    assert np.all(r > 0) and np.all(s.human_speeds >= 0)
    x0, y0, x1, y1 = s.bounds
    assert x0 < x1 and y0 < y1

    def inside_bounds(p: np.ndarray) -> np.ndarray:
        return (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)

    # People starts: no overlap with each other or with the robot start.
    if h:
        d = np.linalg.norm(starts[:, None] - starts[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        need = r[:, None] + r[None, :]
        assert np.all(d >= need), f"people overlap by {np.max(need - d):.3f} m"
        dr = np.linalg.norm(starts - s.robot_start, axis=1)
        assert np.all(dr >= r + rr), "a person overlaps the robot start"
        # Starts and waypoints inside the bounds and not inside an obstacle.
        assert np.all(inside_bounds(starts))
        assert np.all(inside_bounds(s.human_waypoints))
        assert not smap.blocked(starts).any()
        assert not smap.blocked(s.human_waypoints).any()
        if s.obstacles:
            # A person's disc must not overlap an obstacle at its start.
            clear = geometry.point_segment_distance(starts, smap.edge_a, smap.edge_b).min(-1)
            assert np.all(clear >= r - 1e-9)
    # Robot start and goal: inside, free, with clearance of at least the robot radius.
    ends = np.stack([s.robot_start, s.robot_goal])
    assert np.all(inside_bounds(ends))
    assert not smap.blocked(ends).any()
    assert np.all(smap.clearance(ends) >= rr)


@pytest.mark.parametrize(("family", "n"), CASES)
@pytest.mark.parametrize("seed", SEEDS)
def test_scenarios_are_valid(family, n, seed):
    s = make_scenario(family, seed, HumanParams(n_humans=n))
    assert s.n_humans == n
    assert s.seed == seed
    assert_valid(s)
    if family != "mixed":
        assert s.family == family


@pytest.mark.parametrize("family", FAMILIES)
def test_scenarios_with_random_attributes_are_valid(family):
    for seed in range(4):
        s = make_scenario(family, seed, HumanParams(n_humans=12, randomize_attributes=True))
        assert_valid(s)
        assert np.all((s.human_radii >= 0.3) & (s.human_radii <= 0.5))
        walking = s.human_speeds[s.human_speeds > 0]
        assert np.all((walking >= 0.5) & (walking <= 1.5))
        assert len(np.unique(s.human_radii)) > 1


def _path_exists(s: Scenario, resolution: float = 0.1) -> bool:
    free, xs, ys = s.static_map.free_grid(s.robot_radius, resolution)
    return bool(connected(free, xs, ys, np.stack([s.robot_start, s.robot_goal]))[1])


@pytest.mark.parametrize("seed", range(12))
def test_room_has_a_path_from_start_to_goal(seed):
    s = make_scenario("room", seed, HumanParams(n_humans=5))
    assert s.obstacles, "a room has walls"
    assert _path_exists(s)
    assert np.linalg.norm(s.robot_goal - s.robot_start) >= 6.0  # min_separation


@pytest.mark.parametrize("seed", range(8))
def test_path_exists_agrees_with_labelling_the_grid(seed):
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(1, 40, 2)
    free = rng.random((ny, nx)) < rng.uniform(0.4, 0.8)
    xs, ys = -2.0 + 0.1 * np.arange(nx), 1.0 + 0.1 * np.arange(ny)
    for _ in range(30):
        a, b = rng.uniform([-2.5, 0.5], [2.5, 5.0], (2, 2))
        assert path_exists(free, xs, ys, a, b) == connected(free, xs, ys, np.stack([a, b]))[1]


def test_path_check_can_fail():
    # Sanity of the path check itself: a wall across the arena blocks the path.
    wall = geometry.box_polygon(0.0, 0.0, 0.4, 20.0)
    s = Scenario(
        family="hand",
        seed=0,
        bounds=np.array([-5.0, -5, 5, 5]),
        obstacles=(wall,),
        robot_start=np.array([-3.0, 0]),
        robot_goal=np.array([3.0, 0]),
        robot_radius=0.3,
        robot_speed=1.0,
        human_starts=np.zeros((0, 2)),
        human_waypoints=np.zeros((0, 1, 2)),
        human_radii=np.zeros(0),
        human_speeds=np.zeros(0),
        on_goal="stop",
    )
    assert not _path_exists(s)


def _arrays(s: Scenario) -> dict[str, np.ndarray]:
    out = {
        name: getattr(s, name)
        for name in (
            "bounds",
            "robot_start",
            "robot_goal",
            "human_starts",
            "human_waypoints",
            "human_radii",
            "human_speeds",
        )
    }
    for i, poly in enumerate(s.obstacles):
        out[f"obstacle{i}"] = poly
    return out


@pytest.mark.parametrize("family", FAMILIES)
def test_same_seed_same_scenario(family):
    a = make_scenario(family, 42, HumanParams(n_humans=6))
    b = make_scenario(family, 42, HumanParams(n_humans=6))
    assert a.family == b.family and len(a.obstacles) == len(b.obstacles)
    arrays_a, arrays_b = _arrays(a), _arrays(b)
    assert arrays_a.keys() == arrays_b.keys()
    for k in arrays_a:
        np.testing.assert_array_equal(arrays_a[k], arrays_b[k], err_msg=k)


@pytest.mark.parametrize("family", FAMILIES)
def test_different_seeds_differ(family):
    a = make_scenario(family, 1, HumanParams(n_humans=6))
    b = make_scenario(family, 2, HumanParams(n_humans=6))
    assert not np.array_equal(a.human_starts, b.human_starts)


def test_families_with_the_same_seed_differ():
    starts = [make_scenario(f, 5, HumanParams(n_humans=6)).human_starts for f in FAMILIES[:4]]
    for i in range(len(starts)):
        for j in range(i + 1, len(starts)):
            assert not np.array_equal(starts[i], starts[j])


@pytest.mark.parametrize("family", FAMILIES)
def test_scenario_arrays_are_read_only(family):
    s = make_scenario(family, 3, HumanParams(n_humans=4))
    for name, arr in _arrays(s).items():
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            arr.reshape(-1)[0] = 1.0
    with pytest.raises(AttributeError):
        s.robot_start = np.zeros(2)  # frozen dataclass


def test_scenario_copies_its_inputs():
    starts = np.array([[1.0, 1.0]])
    s = Scenario(
        family="hand",
        seed=0,
        bounds=np.array([-5.0, -5, 5, 5]),
        obstacles=(),
        robot_start=np.array([0.0, 0]),
        robot_goal=np.array([3.0, 0]),
        robot_radius=0.3,
        robot_speed=1.0,
        human_starts=starts,
        human_waypoints=starts[:, None],
        human_radii=np.array([0.3]),
        human_speeds=np.array([1.0]),
        on_goal="stop",
    )
    starts[0, 0] = 99.0
    assert s.human_starts[0, 0] == 1.0


@pytest.mark.parametrize("n", [5, 8, 20])
def test_room_groups_stand_still(n):
    for seed in range(4):
        s = make_scenario("room", seed, HumanParams(n_humans=n), {"group_fraction": 0.5})
        assert_valid(s)
        standing = s.human_speeds == 0
        assert standing.sum() == round(0.5 * n)
        # Standing people stay where they are: every waypoint is their start.
        np.testing.assert_array_equal(
            s.human_waypoints[standing],
            np.broadcast_to(s.human_starts[standing][:, None], s.human_waypoints[standing].shape),
        )
        # ... in groups of 2-3 ("groups of 2-3"): each has a standing neighbour within 1.2 m.
        p = s.human_starts[standing]
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        assert np.all(d.min(1) <= 1.2 + 1e-9)


def test_room_without_groups_has_no_standing_people():
    s = make_scenario("room", 0, HumanParams(n_humans=10))
    assert np.all(s.human_speeds > 0)


def test_mixed_draws_several_families():
    fams = [make_scenario("mixed", seed, HumanParams(n_humans=3)).family for seed in range(24)]
    assert len(set(fams)) >= 3
    assert set(fams) <= {"circle_crossing", "square_crossing", "corridor", "room"}
    # deterministic per seed
    assert fams == [
        make_scenario("mixed", seed, HumanParams(n_humans=3)).family for seed in range(24)
    ]


def test_mixed_respects_families_option():
    fams = {
        make_scenario(
            "mixed", seed, HumanParams(n_humans=2), {"families": ("corridor", "room")}
        ).family
        for seed in range(10)
    }
    assert fams == {"corridor", "room"}


@pytest.mark.parametrize(
    ("family", "options", "match"),
    [
        ("room", {"bogus": 1}, "valid"),
        ("room", {"room_size": 2.0}, "room_size"),
        ("room", {"group_fraction": 1.5}, "group_fraction"),
        ("room", {"n_furniture": (3, 1)}, "n_furniture"),
        ("corridor", {"width": 1.0}, "width"),
        ("square_crossing", {"square_width": 20.0}, "square_width"),
        ("mixed", {"families": ("nope",)}, "nope"),
        ("mixed", {"families": ("mixed",)}, "mixed"),
        ("nope", {}, "valid"),
    ],
)
def test_invalid_scenario_options_raise(family, options, match):
    with pytest.raises(ValueError, match=match):
        make_scenario(family, 0, HumanParams(n_humans=2), options)


def test_invalid_human_params_raise():
    with pytest.raises(ValueError, match="n_humans"):
        make_scenario("room", 0, HumanParams(n_humans=51))
    with pytest.raises(ValueError, match="on_goal"):
        make_scenario("room", 0, HumanParams(on_goal="dance"))


@pytest.mark.parametrize(
    ("family", "default"),
    [
        ("circle_crossing", "stop"),
        ("square_crossing", "stop"),
        ("corridor", "new_goal"),
        ("room", "new_goal"),
    ],
)
def test_on_goal_defaults_and_override(family, default):
    assert make_scenario(family, 0, HumanParams(n_humans=2)).on_goal == default
    other = "stop" if default == "new_goal" else "new_goal"
    assert make_scenario(family, 0, HumanParams(n_humans=2, on_goal=other)).on_goal == other


def test_circle_crossing_goals_are_opposite_starts():
    s = make_scenario("circle_crossing", 9, HumanParams(n_humans=8))
    np.testing.assert_allclose(s.human_waypoints[:, 0], -s.human_starts)
    np.testing.assert_allclose(s.robot_start, [0.0, -4.0])
    np.testing.assert_allclose(s.robot_goal, [0.0, 4.0])


def test_uniform_points_equal_numpy_uniform_bit_for_bit():
    """The generators' ``uniform_points`` gives exactly what ``Generator.uniform`` gives
    for the same box, from the same draws."""
    from crowdnav_env.scenarios.sampling import uniform_points

    a, b = np.random.default_rng(7), np.random.default_rng(7)
    low, high = np.array([-5.0, -2.5]), np.array([5.0, 7.25])
    for k in (1, 32, 288) * 50:
        np.testing.assert_array_equal(uniform_points(a, low, high, k), b.uniform(low, high, (k, 2)))
    assert a.random() == b.random()  # the streams are still in step


def _layouts(n: int) -> list:
    from crowdnav_env.scenarios.sampling import Proposals

    sides = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    return [
        Proposals.circle(4.0, 1.0),
        Proposals.square(10.0),
        Proposals.box(np.array([-5.0, -5.0, 5.0, 5.0])),
        Proposals.corridor((-1.55, 1.55), (-6.5, 6.5), 7.0, sides),
    ]


def test_proposal_layouts_equal_their_numpy_expressions():
    """Each compiled layout makes, from one round's draws, exactly the pairs the numpy
    expressions make from the same draws (drawn one array at a time)."""
    from crowdnav_env.scenarios import kernels
    from tests.reference import proposal_pairs

    k = 16
    for proposals in _layouts(2):
        for seed in range(20):
            a, b = np.random.default_rng(seed), np.random.default_rng(seed)
            draws = a.random(kernels.DRAWS_PER_PROPOSAL[proposals.kind] * k)
            s, g = np.empty((k, 2)), np.empty((k, 2))
            sides = np.zeros(2) if proposals.sides is None else proposals.sides
            prm = np.asarray(proposals.params)
            kernels._proposals(proposals.kind, prm, sides[seed % 2], draws, k, s, g)
            rs, rg = proposal_pairs(proposals, b, seed % 2, k)
            np.testing.assert_array_equal(s, rs)
            np.testing.assert_array_equal(g, rg)
            assert a.random() == b.random()  # the same number of draws


@pytest.mark.parametrize("buffered", [False, True])
def test_place_people_equals_the_one_round_per_call_loop(buffered, monkeypatch):
    """Placing many people in one compiled call (the next people's first rounds drawn ahead,
    the generator stepped back after a failed round) gives the same people, the same error
    and leaves the generator where the plain loop does; crowded enough that rounds fail.
    ``buffered``: a pending 32-bit half in the generator (kept by the step back)."""
    from crowdnav_env.scenarios import sampling
    from crowdnav_env.scenarios.sampling import ScenarioGenerationError, place_people
    from tests.reference import place_people_loop

    steps_back = []
    step_back = sampling._step_back
    monkeypatch.setattr(
        sampling, "_step_back", lambda g, d: (steps_back.append(d), step_back(g, d))
    )
    fails = 0
    for n in (3, 24, 40):
        for proposals in _layouts(n):
            for seed in range(6):
                a, b = np.random.default_rng(seed), np.random.default_rng(seed)
                if buffered:
                    a.integers(0, 7, dtype=np.uint32), b.integers(0, 7, dtype=np.uint32)
                    assert a.bit_generator.state["has_uint32"]
                radii = np.random.default_rng(99).uniform(0.3, 0.5, n)
                occ, occ_r = np.array([[1.0, 1.0]]), np.array([0.4])
                args = (radii, proposals, np.array([0.0, -4.0]), np.array([0.0, 4.0]), 0.3)
                want = place_people_loop(b, *args, occ, occ_r)
                if isinstance(want, int):
                    fails += 1
                    with pytest.raises(ScenarioGenerationError, match=f"placed {want}\\)"):
                        place_people(a, *args, "test", occupied=occ, occupied_radii=occ_r)
                else:
                    got = place_people(a, *args, "test", occupied=occ, occupied_radii=occ_r)
                    np.testing.assert_array_equal(got[0], want[0])
                    np.testing.assert_array_equal(got[1], want[1])
                assert a.bit_generator.state == b.bit_generator.state
    assert fails  # the give-up path is covered too
    assert len(steps_back) > 100  # and many rounds failed inside a window


def test_place_people_without_advance_draws_one_round_per_call():
    """A bit generator without ``advance`` (MT19937) is never stepped back: one round per
    call, the same people as the plain loop."""
    from crowdnav_env.scenarios.sampling import place_people
    from tests.reference import place_people_loop

    radii = np.full(20, 0.3)
    proposals = _layouts(20)[0]
    a, b = (np.random.Generator(np.random.MT19937(5)) for _ in range(2))
    args = (radii, proposals, np.array([0.0, -4.0]), np.array([0.0, 4.0]), 0.3)
    got = place_people(a, *args, "test")
    want = place_people_loop(b, *args, np.zeros((0, 2)), np.zeros(0))
    assert not isinstance(want, int)
    np.testing.assert_array_equal(got[0], want[0])
    assert a.random() == b.random()


def test_valid_options_are_remembered_by_value_and_type():
    """Options found valid are not checked again, but options equal in value and of
    another type (True for 1, a number as a string) still are."""
    from crowdnav_env.scenarios.base import _VALID_OPTIONS, validate_scenario_options

    validate_scenario_options("room", {"room_size": 8, "n_furniture": (1, 3)})
    assert ("room", repr(sorted({"room_size": 8, "n_furniture": (1, 3)}.items()))) in (
        _VALID_OPTIONS
    )
    for bad in ({"room_size": True, "n_furniture": (1, 3)}, {"room_size": "8"}):
        with pytest.raises(ValueError, match="room_size must be"):
            validate_scenario_options("room", bad)
    with pytest.raises(ValueError, match="scenario_options must be a dict"):
        validate_scenario_options("room", [("room_size", 8)])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("family", "options"),
    [
        ("circle_crossing", {}),
        ("circle_crossing", {"circle_radius": 1.0, "arena_half_size": 5.5}),  # grown
        ("square_crossing", {}),
        ("square_crossing", {"square_width": 6.0, "arena_half_size": 9.0}),
        ("corridor", {}),
        ("corridor", {"length": 6.0, "width": 2.0}),  # grown with the people
        ("corridor", {"width": 1.5, "on_goal": "stop"}),  # goals kept apart
    ],
)
@pytest.mark.parametrize("randomize", [False, True])
def test_open_people_equal_the_familys_scenarios(family, options, randomize):
    """The compiled open families' and corridor's people (a vector env's batched resets) are
    the family's scenario's, bit for bit, and fail where it fails, with as many placed."""
    from crowdnav_env.scenarios import ScenarioGenerationError
    from crowdnav_env.scenarios.open_kernels import open_family_arguments, open_people

    compared = failures = 0
    options = dict(options)
    on_goal = options.pop("on_goal", None)
    for n in (0, 1, 5, 20, 50):
        params = HumanParams(
            n_humans=n, randomize_attributes=randomize, human_speed=1.2, on_goal=on_goal
        )
        kind, key, size, arena, separate = open_family_arguments(family, params, options)
        for seed in range(0, 3000, 211):
            out = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)
            half, placed = open_people(
                kind, seed, key, randomize, params.human_radius, params.human_speed,
                params.robot_radius, size, arena, separate, *out,
            )  # fmt: skip
            try:
                s = make_scenario(family, seed, params, options)
            except ScenarioGenerationError as err:
                assert placed < n and f"(placed {placed})" in str(err), (n, seed)
                failures += 1
                continue
            assert placed == n, (n, seed)
            np.testing.assert_array_equal(out[0], s.human_starts)
            np.testing.assert_array_equal(out[1], s.human_waypoints[:, 0])
            np.testing.assert_array_equal(out[2], s.human_radii)
            np.testing.assert_array_equal(out[3], s.human_speeds)
            if family == "corridor":
                assert half == s.options["length"] == 2 * s.bounds[2]
            else:
                assert half == s.bounds[2] == -s.bounds[0]
            compared += 1
    assert compared >= 25 and compared + failures == 75  # most scenarios are made
