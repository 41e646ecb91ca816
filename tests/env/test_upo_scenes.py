"""The UPO scans as scenarios (crowdnav_env.scenarios.upo): the parser redraws its inputs, the
people face the way their images show and stand still, the data rule and the scans are the
committed tables, and the shipped label datasets replay."""

from __future__ import annotations

import collections

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image
from reset_arrays import OBS_ATOL

import crowdnav_env
from crowdnav_env.datasets import episode_plans, episode_seed
from crowdnav_env.metrics import distance_metric
from crowdnav_env.planning.label_follower import UpoLabelFollower
from crowdnav_env.scenarios import (
    SCENARIOS,
    HumanParams,
    make_scenario,
    scenario_option_names,
    upo,
    upo_labels,
)
from crowdnav_env.sim.crowd import CrowdSimulator
from crowdnav_env.sim.tape import CrowdTape

#: Every 25th RRT* input and every 5th input of each human set (50 images).
SUBSET = [
    (s, n)
    for s in upo.SETS
    for n in upo.set_images(s, keep_excluded=True)[:: 25 if s == "rrt_test_500" else 5]
]
DATASETS = {
    "rrt_test_500": "crowdnav/upo-rrt/label-v0",
    "human_set1": "crowdnav/upo-human-set1/label-v0",
    "human_set2": "crowdnav/upo-human-set2/label-v0",
    "human_set3": "crowdnav/upo-human-set3/label-v0",
}


def _image(set_name: str, name: str) -> np.ndarray:
    return upo.read_image(upo_labels.image_path(set_name, name))


def test_redrawn_scenes_match_their_inputs():
    """Over all 650 inputs (scripts/upo_redraw_iou.py): people mean 0.998, min 0.976; goal
    1.000, 1.000; obstacles 1.000, 0.997; triangles alone 0.987, 0.908."""
    ious = collections.defaultdict(list)
    for s, n in SUBSET:
        for k, v in upo.redraw_iou(_image(s, n)).items():
            ious[k].append(v)
    mean = {k: np.mean(v) for k, v in ious.items()}
    low = {k: np.min(v) for k, v in ious.items()}
    assert mean["people"] > 0.99 and low["people"] > 0.95, (mean, low)
    assert mean["goal"] > 0.99 and low["goal"] > 0.95, (mean, low)
    assert mean["obstacles"] > 0.99 and low["obstacles"] > 0.98, (mean, low)
    assert mean["triangles"] > 0.95 and low["triangles"] > 0.85, (mean, low)


def test_headings_are_those_seen_by_eye():
    # human_set1's first input: three people whose triangles point down-left, up-right and
    # left (slightly down) in the image, i.e. -135, 45 and about -155 degrees in the world.
    scene = upo.parse_image(_image("human_set1", "sc1-2017-08-16_12-32-01.bag.jpg"))
    seen = {(3.45, -0.8): -135.0, (0.9, -1.7): 45.0, (2.65, -3.5): -155.0}
    assert len(scene.people) == 3
    for (x, y), degrees in seen.items():
        k = int(np.argmin(np.linalg.norm(scene.people - [x, y], axis=1)))
        assert np.linalg.norm(scene.people[k] - [x, y]) < 0.05
        error = np.angle(np.exp(1j * (scene.headings[k] - np.radians(degrees))))
        assert abs(np.degrees(error)) < 10


def test_the_family_serves_the_kept_images_by_seed_or_index():
    assert "upo" in SCENARIOS and scenario_option_names("upo") == ["set", "index"]
    names = upo.set_images("human_set2")
    assert len(names) == 47 and len(upo.set_images("human_set2", keep_excluded=True)) == 50
    a = make_scenario("upo", 3, options={"set": "human_set2"})
    b = make_scenario("upo", 3 + len(names), options={"set": "human_set2"})
    c = make_scenario("upo", 0, options={"set": "human_set2", "index": 3})
    d = upo.upo_scenario(upo_labels.image_path("human_set2", names[3]))
    assert a.options["file"] == b.options["file"] == c.options["file"] == names[3]
    assert d.options == {"file": names[3], "set": "human_set2"}
    for sc in (b, c, d):
        for field in ("bounds", "robot_start", "robot_goal", "human_starts", "human_waypoints"):
            np.testing.assert_array_equal(getattr(sc, field), getattr(a, field))
        assert len(sc.obstacles) == len(a.obstacles)
    assert np.all(a.human_speeds == 0) and a.on_goal == "stop" and a.family == "upo"
    np.testing.assert_array_equal(a.robot_start, [0.0, 0.0])
    np.testing.assert_array_equal(a.bounds, [-5.5, -5.5, 5.5, 5.5])
    # the robot's radius and speed are the params'; the people's come from the image
    e = make_scenario("upo", 3, HumanParams(n_humans=40, robot_radius=0.25), {"set": "human_set2"})
    assert e.robot_radius == 0.25 and e.n_humans == a.n_humans


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"set": "nope"}, r"set must be one of \['rrt_test_500'"),
        ({"set": 3}, "set must be one of"),
        ({"set": "human_set1", "index": 50}, r"index must be None or an int in \[0, 50\)"),
        ({"set": "human_set3", "index": -1}, r"in \[0, 48\)"),
        ({"index": 1.5}, "index must be None or an int"),
        ({"index": True}, "index must be None or an int"),
    ],
)
def test_bad_options_are_named(options, match):
    with pytest.raises(ValueError, match=match):
        make_scenario("upo", 0, options=options)


def test_bad_images_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no UPO image"):
        upo.read_image(tmp_path / "missing.jpg")
    Image.fromarray(np.zeros((100, 120), dtype=np.uint8)).save(tmp_path / "small.png")
    with pytest.raises(ValueError, match=r"200 x 200 greyscale.*\(100, 120\)"):
        upo.read_image(tmp_path / "small.png")
    Image.fromarray(np.zeros((200, 200, 3), dtype=np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(ValueError, match=r"greyscale.*mode RGB"):
        upo.read_image(tmp_path / "rgb.png")
    (tmp_path / "text.jpg").write_text("not an image")
    with pytest.raises(ValueError, match="is not an image"):
        upo.read_image(tmp_path / "text.jpg")
    with pytest.raises(ValueError, match="no goal disc"):
        upo.parse_image(np.zeros((200, 200), dtype=np.uint8))
    with pytest.raises(ValueError, match="200 x 200"):
        upo.parse_image(np.zeros((10, 10), dtype=np.uint8))


def test_people_stand_still_facing_their_headings():
    name = "sc1-2017-08-16_12-32-01.bag.jpg"
    sc = upo.upo_scenario(upo_labels.image_path("human_set1", name))
    scene = upo.parse_image(_image("human_set1", name))
    np.testing.assert_allclose(upo.scenario_headings(sc), scene.headings, atol=1e-12)
    tape = CrowdTape(CrowdSimulator(sc, 0.25))
    tape.ensure(40)
    np.testing.assert_allclose(
        tape.positions[:41], np.broadcast_to(sc.human_starts, (41, 3, 2)), atol=1e-6
    )
    np.testing.assert_allclose(tape.headings[:41], np.broadcast_to(scene.headings, (41, 3)))


def test_the_data_rule_finds_exactly_the_committed_exclusions():
    found = upo_labels.exclusion_reasons()
    assert found == upo.excluded_files()
    assert len(found) == 14
    assert found["human_set2/sc10-2017-08-16_12-45-14.bag.jpg"] == (
        "duplicate-of:human_set1/sc10-2017-08-16_12-45-14.bag.jpg"
    )
    assert found["human_set3/sc15-2017-08-14_11-21-46.bag.jpg"] == "disconnected"
    assert sum("leaves-image" in r for r in found.values()) == 11


def test_the_scans_are_the_committed_grouping():
    groups = upo_labels.scan_groups()
    assert groups == upo_labels.read_scans()
    sizes = collections.Counter(groups.values())
    assert len(sizes) == 25 and sorted(sizes.values()) == [3, 18, 19, *[20] * 21, 40]


def test_label_polylines_run_through_the_path_from_the_robot_to_the_goal():
    for s, n in SUBSET[::3]:
        if f"{s}/{n}" in upo.excluded_files():
            continue
        line = upo_labels.label_polyline(s, n)
        goal = upo.parse_image(_image(s, n)).goal
        assert np.linalg.norm(line[0]) < 0.1 and np.linalg.norm(line[-1] - goal) < 0.15
        mask = upo_labels.path_mask(upo.read_image(upo_labels.image_path(s, n, "labels")))
        rows, cols = upo.world_to_pixel(line)
        assert mask[rows, cols].all()


@pytest.mark.parametrize(("set_name", "dataset_id"), DATASETS.items())
def test_shipped_label_datasets_replay(set_name, dataset_id):
    env = gym.make("CrowdNav-v0", scenario="upo", n_humans=0, scenario_options={"set": set_name})
    ds = crowdnav_env.load_demonstrations(dataset_id, env=env)
    names = upo.set_images(set_name)
    assert ds.total_episodes == len(names)
    assert crowdnav_env.datasets.dataset_info(ds)["demonstrator"]["metadata"]["files"] == list(
        names
    )
    follower = UpoLabelFollower(set_name)
    for k, ep in enumerate(ds.iterate_episodes()):
        seed = episode_seed(ep)
        assert seed == k
        line = upo_labels.label_polyline(set_name, names[seed])
        np.testing.assert_array_equal(episode_plans(ep)[0], line)
        if ep.infos["is_success"][-1]:
            assert distance_metric(ep.infos["robot_position"], line) < 0.08  # max 0.060
        if k < 2:  # today's follower takes the same actions and sees the same observations
            obs, _ = env.reset(seed=seed, options={"scenario_seed": seed})
            follower.reset(env)
            replay = [obs]
            for a in ep.actions:
                assert follower.act(env, obs) == a
                obs, *_ = env.step(int(a))
                replay.append(obs)
            np.testing.assert_allclose(np.asarray(replay), ep.observations, rtol=0, atol=OBS_ATOL)


def test_the_follower_refuses_other_scenarios():
    env = gym.make("CrowdNav-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="follows the labels of 'upo' scenarios"):
        UpoLabelFollower().reset(env)
    env = gym.make("CrowdNav-v0", scenario="upo", scenario_options={"set": "human_set1"})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="follows 'human_set2'"):
        UpoLabelFollower("human_set2").reset(env)
