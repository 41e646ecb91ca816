"""Bad input, nothing silent, nothing lost (issue 11): actions, scenario and reset options,
datasets bound to their world and their metadata, unambiguous ids, the planner's checked part."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env import SPLITS
from crowdnav_env.datasets import (
    DatasetExistsError,
    DatasetIntegrityError,
    generate_demonstrations,
    layout,
    list_demonstrations,
    load_demonstrations,
)
from crowdnav_env.features import CrowdSnapshot
from crowdnav_env.planning import RRTStarConfig, plan
from seqgail_algo.cli.main import main

GEN = {"scenario": "circle_crossing", "episodes": 3, "policy": "goal-seeking", "progress": False}


# ---------------------------------------------------------------------------- actions
@pytest.mark.parametrize(
    "action",
    [
        5.5,
        5.0,
        float("nan"),
        float("inf"),
        "5",
        True,
        np.True_,
        np.array(5.7),
        np.float32(5),
        np.array([5]),
        np.array([[5]]),
        None,
        [5],
    ],
    ids=repr,
)
def test_step_refuses_what_is_not_an_int(small_env, action):
    with pytest.raises(TypeError, match=r"action must be an int in \[0, 33\).*got"):
        small_env.step(action)
    assert small_env.unwrapped.step_count == 0  # nothing was stepped


@pytest.mark.parametrize("action", [33, -1, np.int64(99), np.array(-2)], ids=repr)
def test_step_refuses_ints_out_of_range(small_env, action):
    with pytest.raises(ValueError, match=r"action must be an int in \[0, 33\)"):
        small_env.step(action)


@pytest.mark.parametrize(
    "action", [5, np.int64(5), np.int32(5), np.uint8(5), np.array(5), np.array(5, np.int16)]
)
def test_step_takes_ints_numpy_integers_and_0d_integer_arrays(make_env, action):
    env = make_env("CrowdNav-v0", n_humans=3)
    env.reset(seed=0, options={"scenario_seed": 3})
    obs, *_ = env.step(action)
    ref = make_env("CrowdNav-v0", n_humans=3)
    ref.reset(seed=0, options={"scenario_seed": 3})
    np.testing.assert_array_equal(obs, ref.step(5)[0])


# ------------------------------------------------------------------- scenario options
@pytest.mark.parametrize(
    ("scenario", "options", "match"),
    [
        ("circle_crossing", {"arena_half_size": math.nan}, r"arena_half_size .*got nan"),
        ("square_crossing", {"arena_half_size": math.inf}, r"arena_half_size .*got inf"),
        ("room", {"furniture_size": (-1, 0)}, r"furniture_size must be a pair .*got \(-1, 0\)"),
        ("room", {"furniture_size": (2.0, 1.0)}, r"furniture_size"),
        ("room", {"min_separation": -5}, r"min_separation must be .* \[0, .*got -5"),
        ("circle_crossing", {"circle_radius": -1}, r"circle_radius must be .*\(0, 48\].*got -1"),
        ("square_crossing", {"square_width": -2}, r"square_width .*got -2"),
        ("room", {"n_furniture": (2.5, 3.5)}, r"n_furniture must be a pair of ints.*2\.5"),
        ("room", {"n_furniture": 3}, r"n_furniture must be a pair"),
        ("room", {"room_size": 1e5}, r"room_size must be a finite number in \[4, 50\] m"),
        ("room", {"room_size": "10"}, r"room_size .*got '10'"),
        ("room", {"group_fraction": math.nan}, r"group_fraction"),
        ("corridor", {"length": 1e9}, r"length must be a finite number in \[6, 200\]"),
        ("corridor", {"width": True}, r"width .*got True"),
        ("mixed", {"families": "room"}, r"families must be a non-empty list .*got 'room'"),
        ("mixed", {"families": []}, r"families must be a non-empty list"),
        ("mixed", {"families": ["room", 3]}, r"invalid name\(s\) \[3\]"),
    ],
)
def test_bad_scenario_options_raise_at_make(scenario, options, match):
    with pytest.raises(ValueError, match=rf"invalid options for scenario '{scenario}'.*{match}"):
        gym.make("CrowdNav-v0", scenario=scenario, scenario_options=options)


def test_good_scenario_options_still_work(make_env):
    env = make_env(
        "CrowdNav-v0",
        scenario_options={"n_furniture": [1, 2], "furniture_size": (0.5, 1), "room_size": 12},
    )
    env.reset(seed=0)
    env = make_env("CrowdNav-v0", scenario="mixed", scenario_options={"families": ["corridor"]})
    assert env.reset(seed=0)[1]["scenario"] == "corridor"


@pytest.mark.parametrize("options", ["x", ["scenario_seed"], 3])
def test_reset_options_must_be_a_dict(small_env, options):
    with pytest.raises(TypeError, match=r"reset options must be a dict or None.*scenario_seed"):
        small_env.reset(options=options)


def test_unknown_reset_options_list_the_valid_ones(small_env):
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['seed'\]; valid: "):
        small_env.reset(options={"seed": 3})


def test_costmap_size_has_an_upper_bound(make_env):
    with pytest.raises(ValueError, match=r"costmap_size must be an int in 4\.\.256, got 100000"):
        gym.make("CrowdNav-v0", observation="dict", costmap_size=100_000)
    make_env("CrowdNav-v0", observation="dict", costmap_size=256)


# --------------------------------------------------------------------------- datasets
@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """Two small goal-seeking datasets of one world (seeds 0-2 and 3-5) and a dense one."""
    root = tmp_path_factory.mktemp("made")
    return {
        "a": generate_demonstrations(**GEN, out=root, dataset_id="test/c/a-v0"),
        "b": generate_demonstrations(**GEN, out=root, dataset_id="test/c/b-v0", seed_start=3),
    }


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_a_dataset_of_another_world_is_refused():
    """The dense-crossing dataset (20 people) has CrowdNav-v0's spaces, not its world."""
    with pytest.raises(ValueError, match=r"another world.*scenario: dataset 'circle_crossing'"):
        load_demonstrations("crowdnav/dense_crossing/rrtstar-v0", env=gym.make("CrowdNav-v0"))
    with pytest.raises(ValueError, match=r"n_humans: dataset 20 vs env 5"):
        load_demonstrations(
            "crowdnav/dense_crossing/rrtstar-v0", env=gym.make("CrowdNav-CircleCrossing-v0")
        )
    load_demonstrations(
        "crowdnav/dense_crossing/rrtstar-v0", env=gym.make("CrowdNav-DenseCrossing-v0")
    )


def test_shipped_datasets_record_a_matching_checksum():
    for dataset_id in layout._ids_under(layout.DEMOS_DIR):
        meta = json.loads((layout.DEMOS_DIR / dataset_id / "data" / "metadata.json").read_text())
        assert meta["crowdnav"][layout.CHECKSUM_KEY] == layout.hdf5_sha256(
            layout.DEMOS_DIR / dataset_id / "data"
        )


def test_an_hdf5_file_swapped_under_other_metadata_is_refused(made, tmp_path):
    swapped = _copy(made["a"], tmp_path / "swapped")
    shutil.copy(made["b"] / "data" / "main_data.hdf5", swapped / "data" / "main_data.hdf5")
    with pytest.raises(DatasetIntegrityError, match=r"main_data.hdf5 .*is not the file its"):
        load_demonstrations(swapped)
    with pytest.raises(ValueError, match=r"regenerate it .*or pass verify='none'"):
        load_demonstrations(swapped, verify="full")
    assert load_demonstrations(swapped, verify="none").total_episodes == 3  # the opt-out


def _flip_middle(h5: Path, n: int = 64) -> None:
    raw = bytearray(h5.read_bytes())
    m = len(raw) // 2
    raw[m : m + n] = bytes(255 - b for b in raw[m : m + n])
    h5.write_bytes(bytes(raw))


def test_a_corrupt_hdf5_file_is_a_clear_error_at_load_and_while_iterating(made, tmp_path):
    bad = _copy(made["a"], tmp_path / "bad")
    _flip_middle(bad / "data" / "main_data.hdf5")
    with pytest.raises(DatasetIntegrityError, match=r"is not the file its metadata.json"):
        load_demonstrations(bad)
    dataset = load_demonstrations(bad, verify="none")
    with pytest.raises(DatasetIntegrityError, match=r"reading .*main_data.hdf5 failed.*corrupt"):
        for _ in dataset:
            pass


def _edit_metadata(data: Path, edit) -> None:
    meta_file = data / "metadata.json"
    meta = json.loads(meta_file.read_text())
    edit(meta)
    meta_file.write_text(json.dumps(meta))


def test_a_dataset_without_world_info_or_checksum_is_refused(made, tmp_path):
    bare = _copy(made["a"], tmp_path / "bare")
    _edit_metadata(bare / "data", lambda m: m["crowdnav"].pop(layout.CHECKSUM_KEY))
    with pytest.raises(DatasetIntegrityError, match=r"records no checksum.*verify='none'"):
        load_demonstrations(bare)
    _edit_metadata(bare / "data", lambda m: m["crowdnav"].pop("env_config"))
    with pytest.raises(DatasetIntegrityError, match=r"records no CrowdNav world.*regenerate"):
        load_demonstrations(bare)


def test_deleting_the_checksum_does_not_let_a_swapped_hdf5_file_load(made, tmp_path):
    swapped = _copy(made["a"], tmp_path / "swapped")
    shutil.copy(made["b"] / "data" / "main_data.hdf5", swapped / "data" / "main_data.hdf5")
    _edit_metadata(swapped / "data", lambda m: m["crowdnav"].pop(layout.CHECKSUM_KEY))
    for verify in ("quick", "full"):
        with pytest.raises(DatasetIntegrityError, match=r"records no checksum of main_data"):
            load_demonstrations(swapped, verify=verify)
    assert load_demonstrations(swapped, verify="none").total_episodes == 3  # the opt-out


def test_the_world_is_read_from_the_recorded_env_spec(made, tmp_path):
    """Calling a circle-crossing dataset "gymnasium" (and dropping or editing its env config)
    skips no check: its env spec is CrowdNav's, with its scenario and people."""
    room = gym.make("CrowdNav-v0")  # the same spaces as the dataset's, another world
    edited = _copy(made["a"], tmp_path / "edited")

    def as_generic(meta: dict) -> None:
        meta["crowdnav"]["domain"] = "gymnasium"
        meta["crowdnav"].pop("env_config")

    _edit_metadata(edited / "data", as_generic)
    with pytest.raises(DatasetIntegrityError, match=r"records no CrowdNav world"):
        load_demonstrations(edited, env=room)
    with pytest.raises(ValueError, match=r"another world.*scenario: dataset 'circle_crossing'"):
        load_demonstrations(edited, env=room, verify="none")
    _edit_metadata(
        edited / "data",
        lambda m: m["crowdnav"].update(env_config={"scenario": "room", "n_humans": 5}),
    )
    with pytest.raises(DatasetIntegrityError, match=r"env_config .*contradicts its env_spec"):
        load_demonstrations(edited, env=room)

    def not_crowdnav(meta: dict) -> None:
        spec = json.loads(meta["env_spec"])
        spec["entry_point"] = "highway_env.envs:HighwayEnv"
        meta["env_spec"] = json.dumps(spec)

    foreign = _copy(made["a"], tmp_path / "foreign")
    _edit_metadata(foreign / "data", not_crowdnav)
    with pytest.raises(ValueError, match=r"not in a CrowdNav world, and the env is CrowdNav"):
        load_demonstrations(foreign, env=room, verify="none")
    _edit_metadata(foreign / "data", lambda m: m.pop("env_spec"))
    with pytest.raises(DatasetIntegrityError, match=r"records no env \(its metadata.json has no"):
        load_demonstrations(foreign)


def test_an_id_never_resolves_to_a_folder_of_the_current_directory(made, tmp_path, monkeypatch):
    """A circle-crossing copy planted at ./crowdnav/room/rrtstar-v0 loads only as a path."""
    monkeypatch.chdir(tmp_path)
    _copy(made["a"], tmp_path / "crowdnav" / "room" / "rrtstar-v0")
    shipped = load_demonstrations("crowdnav/room/rrtstar-v0", env=gym.make("CrowdNav-v0"))
    assert shipped.total_episodes == 200
    assert Path(shipped.storage.data_path) == layout.DEMOS_DIR / "crowdnav/room/rrtstar-v0/data"
    for path in ("./crowdnav/room/rrtstar-v0", Path("crowdnav/room/rrtstar-v0")):
        planted = load_demonstrations(path, env=gym.make("CrowdNav-CircleCrossing-v0"))
        assert planted.total_episodes == 3
    with pytest.raises(FileNotFoundError, match=r"pass './crowdnav/room/other-v0'"):
        _copy(made["a"], tmp_path / "crowdnav" / "room" / "other-v0")
        load_demonstrations("crowdnav/room/other-v0")
    with pytest.raises(FileNotFoundError, match=r"no such file or folder \(an id is"):
        load_demonstrations("crowdnav/room/rrtstar")  # neither an id nor a path


@pytest.fixture
def isolated_paths(tmp_path, monkeypatch):
    """Minari's path and the shipped demos/ folder both point into tmp_path."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    monkeypatch.setattr(layout, "DEMOS_DIR", tmp_path / "demos")
    return tmp_path


def test_generation_never_hides_a_dataset_under_a_shipped_id(isolated_paths, capsys):
    shipped_id = "crowdnav/circle_crossing/goal-seeking-v0"  # the default id of GEN
    generate_demonstrations(**{**GEN, "episodes": 1}, out=isolated_paths / "demos")
    # The default id moves on to a free version instead of hiding behind the shipped one.
    path = generate_demonstrations(**GEN)
    assert path == isolated_paths / "minari" / "crowdnav/circle_crossing/goal-seeking-v1"
    assert load_demonstrations(shipped_id).total_episodes == 1
    assert load_demonstrations("crowdnav/circle_crossing/goal-seeking-v1").total_episodes == 3
    # An explicit id that another searched root holds is refused, naming a free one.
    with pytest.raises(DatasetExistsError, match=r"already taken by .*goal-seeking-v2"):
        generate_demonstrations(**GEN, dataset_id=shipped_id)
    argv = ["demos", "generate", "--scenario", "circle_crossing", "--episodes", "1"]
    assert main([*argv, "--policy", "goal-seeking", "--id", shipped_id, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("crowdnav: error: dataset id") and err.count("\n") == 1
    # A hidden copy (made before generation refused them) is listed where it lives.
    hidden = isolated_paths / "minari" / shipped_id
    shutil.copytree(path, hidden)
    entry = list_demonstrations()[shipped_id]
    assert entry["path"] == str(isolated_paths / "demos" / shipped_id)
    assert [h["path"] for h in entry["hidden"]] == [str(hidden)]


def test_missing_dataset_is_a_one_line_cli_error(isolated_paths, capsys):
    assert main(["demos", "list"]) == 0
    with pytest.raises(FileNotFoundError):
        load_demonstrations("crowdnav/room/nothing-v0")
    with pytest.raises(ValueError):  # DatasetNotFoundError: the CLI reports it in one line
        load_demonstrations("crowdnav/room/nothing-v0")


# ---------------------------------------------------------------------------- planning
def _min_gap(snap: CrowdSnapshot, path: np.ndarray, times: np.ndarray, lo: int, hi: int) -> float:
    """Smallest robot-person gap over the edges lo..hi-1, people at constant velocity."""
    f = np.linspace(0.0, 1.0, 41)[:, None]
    gaps = [np.inf]
    for i in range(lo, hi):
        p = path[i] + f * (path[i + 1] - path[i])
        t = times[i] + f[:, 0] * (times[i + 1] - times[i])
        people = snap.people_pos[None] + t[:, None, None] * snap.people_vel[None]
        d = np.linalg.norm(people - p[:, None], axis=2) - snap.people_radius - snap.robot_radius
        gaps.append(float(d.min()))
    return min(gaps)


def test_plan_marks_the_part_checked_against_people(make_env):
    """Room test seed 2,000,006, planner seed 6: the path crosses a predicted person after the
    4 s collision horizon; ``checked_until`` says where the checked part ends."""
    env = make_env("CrowdNav-v0")
    env.reset(options={"scenario_seed": 2_000_006})
    assert 2_000_006 in SPLITS["test"]
    snap = CrowdSnapshot.from_env(env)
    p = plan(snap, env.unwrapped.robot_position, seed=6)
    k = p.checked_until
    horizon = RRTStarConfig().collision_horizon
    assert 0 < k < len(p.path) - 1
    assert p.times[k - 1] < horizon <= p.times[k] == p.checked_time
    margin = RRTStarConfig().collision_margin
    assert _min_gap(snap, p.path, p.times, 0, k) >= margin - 1e-6
    assert _min_gap(snap, p.path, p.times, k, len(p.path) - 1) < 0  # through a person


def test_plan_checks_the_whole_path_within_the_horizon(make_env):
    env = make_env("CrowdNav-v0")
    env.reset(options={"scenario_seed": 2_000_006})
    snap = CrowdSnapshot.from_env(env)
    p = plan(snap, env.unwrapped.robot_position, RRTStarConfig(collision_horizon=1e3), seed=6)
    assert p.checked_until == len(p.path) - 1 and p.checked_time == p.times[-1]
    assert _min_gap(snap, p.path, p.times, 0, len(p.path) - 1) >= 0


# ------------------------------------------------------------------------------ memory
def test_crowd_records_live_in_numpy_memory():
    """pymunk 7.4 never frees a batch Buffer's C arrays (they leaked ~2 MB per 100k steps in
    benchmarks/soak.py): a simulator's batch records are numpy arrays that pymunk's iterators
    write in place (never reallocated), and an env copy gets its own space and records."""
    import copy

    from pymunk._chipmunk import ffi

    from crowdnav_env.scenarios import make_scenario
    from crowdnav_env.sim.crowd import CrowdSimulator

    sim = CrowdSimulator(make_scenario("room", 0), 0.25)
    twin = copy.deepcopy(sim)
    for s in (sim, twin):
        pos = np.empty((40, s.scenario.n_humans, 2))
        vel, head = np.empty_like(pos), np.empty((40, s.scenario.n_humans))
        s.run(pos, vel, head, 0, 40)
        space = s._space
        data = ffi.cast("pmBatchedData *", space.data)
        assert int(ffi.cast("uintptr_t", data.floatArray.arr)) == space.records.ctypes.data
        assert data.floatArray.num == space.records.size == 4 * (s.scenario.n_humans + 1)
        np.testing.assert_array_equal(space.records[space.rows, :2], pos[-1])
    assert sim._space.space != twin._space.space
    assert sim._space.records.ctypes.data != twin._space.records.ctypes.data
    np.testing.assert_array_equal(sim.step()[0], twin.step()[0])


def test_crowd_spaces_are_freed():
    """The C spaces the simulators build are freed with them: many episodes' worth of
    simulators leave the resident memory flat."""
    import gc

    from crowdnav_env.scenarios import HumanParams, make_scenario
    from crowdnav_env.sim.crowd import CrowdSimulator

    scenario = make_scenario("room", 0, HumanParams(n_humans=50))

    def rss_kb() -> int:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS"))

    for _ in range(300):  # warm-up: allocator pools, compiled code
        CrowdSimulator(scenario, 0.25).step()
    gc.collect()
    before = rss_kb()
    for _ in range(3000):  # ~5 KB of chipmunk objects each: 15 MB if never freed
        CrowdSimulator(scenario, 0.25).step()
    gc.collect()
    assert rss_kb() - before < 4000


def test_crowd_space_refuses_records_it_cannot_use():
    """CrowdSpace.attach names what is wrong with memory it is given for its batch records
    and structs, and moving a live space's records keeps the rows it holds."""
    from crowdnav_env.scenarios import make_scenario
    from crowdnav_env.sim.chipmunk import BLOCK_WORDS, CrowdSpace, record_rows

    scenario = make_scenario("room", 0)
    h = scenario.n_humans
    space = CrowdSpace(scenario.obstacles, np.array(scenario.human_starts), scenario.human_radii)
    block = np.zeros(BLOCK_WORDS, dtype=np.int64)
    with pytest.raises(ValueError, match=r"\(capacity, 4\) float64"):
        space.attach(np.zeros((record_rows(h), 3)), block)
    with pytest.raises(ValueError, match="C-contiguous with >= "):
        space.attach(np.zeros((record_rows(h) - 1, 4)), block)
    with pytest.raises(ValueError, match="C-contiguous"):
        space.attach(np.zeros((2 * record_rows(h), 4))[::2], block)
    with pytest.raises(ValueError, match=f"block must be \\({BLOCK_WORDS},\\) int64"):
        space.attach(np.zeros((record_rows(h), 4)), np.zeros(BLOCK_WORDS, dtype=np.int32))
    rows = space.records.copy()
    moved = np.full((record_rows(h) + 3, 4), np.nan)
    space.attach(moved, block)
    np.testing.assert_array_equal(space.records, rows)
    assert space.records.ctypes.data == moved.ctypes.data
