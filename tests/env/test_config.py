"""CrowdNavConfig: option names, validation messages, derived sizes."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from crowdnav_env import CrowdNavConfig, CrowdNavEnv

VALID_NAMES = [f.name for f in dataclasses.fields(CrowdNavConfig)]

#: CrowdNav's 5 exponentially spaced speeds, as fractions of the preferred speed.
CROWDNAV_SPEEDS = tuple((np.exp((i + 1) / 5) - 1) / (np.e - 1) for i in range(5))


def test_unknown_option_lists_valid_options():
    with pytest.raises(ValueError) as exc:
        CrowdNavConfig.from_kwargs({"n_humanz": 3})
    msg = str(exc.value)
    assert "n_humanz" in msg
    for name in VALID_NAMES:
        assert name in msg


def test_unknown_option_through_gym_make():
    with pytest.raises(ValueError, match=r"n_humanz.*valid options.*n_humans"):
        gym.make("CrowdNav-v0", n_humanz=3)


def test_unknown_option_with_explicit_config():
    with pytest.raises(ValueError, match="valid options"):
        CrowdNavEnv(config=CrowdNavConfig(), bogus=1)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"n_humans": -1}, r"n_humans must be an int in 0\.\.50, got -1"),
        ({"n_humans": 51}, r"n_humans .*got 51"),
        ({"n_humans": "5"}, r"n_humans .*got '5'"),
        ({"n_humans": 2.5}, r"n_humans .*got 2\.5"),
        ({"scenario": "nope"}, r"scenario must be one of \[.*'room'.*\], got 'nope'"),
        (
            {"scenario_options": {"bogus": 1}},
            r"unknown option\(s\) \['bogus'\].*valid: \[.*room_size",
        ),
        (
            {"scenario": "corridor", "scenario_options": {"room_size": 8}},
            r"\['room_size'\] for scenario 'corridor'.*length",
        ),
        ({"speed_fractions": ()}, r"speed_fractions must be 1\.\.16 distinct values in \(0, 2\]"),
        ({"speed_fractions": (0.5, 0.5)}, r"speed_fractions .*distinct"),
        ({"speed_fractions": (0.0, 1.0)}, r"speed_fractions"),
        ({"speed_fractions": (3.0,)}, r"speed_fractions"),
        ({"observation": "x"}, r"observation must be one of \('flat', 'dict'\), got 'x'"),
        ({"seed_split": "x"}, r"seed_split must be one of \[.*'train'.*\], got 'x'"),
        ({"dt": 0.0}, r"dt must be > 0"),
        ({"robot_radius": -0.3}, r"robot_radius must be > 0"),
        ({"sensor_range": 0.0}, r"sensor_range must be > 0"),
        ({"n_headings": 0}, r"n_headings must be an int in 1\.\.360"),
        ({"k_nearest": -1}, r"k_nearest must be an int in 0\.\.50"),
        ({"costmap_size": 2}, r"costmap_size must be an int in 4\.\.256"),
        ({"tape_chunk": 0}, r"tape_chunk must be an int in 1\.\.4096"),
        ({"time_limit": 0.1}, r"time_limit must be >= dt"),
        ({"on_goal": "dance"}, r"on_goal must be one of"),
        ({"collision_penalty": 0.5}, r"collision_penalty must be <= 0"),
        ({"progress_coef": -1.0}, r"progress_coef"),
    ],
)
def test_invalid_values_raise_helpful_value_error(options, match):
    with pytest.raises(ValueError, match=match):
        CrowdNavConfig.from_kwargs(options)
    with pytest.raises(ValueError, match=match):
        gym.make("CrowdNav-v0", **options)


def test_all_errors_are_reported_at_once():
    with pytest.raises(ValueError) as exc:
        CrowdNavConfig.from_kwargs({"n_humans": -1, "observation": "x", "seed_split": "x"})
    msg = str(exc.value)
    assert "n_humans" in msg and "observation" in msg and "seed_split" in msg


@pytest.mark.parametrize(
    "options",
    [
        {"speed_fractions": 0.5},  # a scalar, not a sequence
        {"dt": "0.25"},  # a string
        {"time_limit": "10"},
        {"scenario_options": None},
        {"progress_coef": float("nan")},
        {"collision_penalty": float("nan")},
    ],
    ids=[
        "speed_fractions-scalar",
        "dt-str",
        "time_limit-str",
        "scenario_options-None",
        "progress_coef-nan",
        "collision_penalty-nan",
    ],
)
def test_wrongly_typed_or_nan_values_raise_value_error(options):
    """The env docstring promises ValueError for invalid options, not TypeError or NaN rewards."""
    with pytest.raises(ValueError, match=next(iter(options))):
        CrowdNavConfig.from_kwargs(options)


def test_invalid_scenario_option_values_raise_at_make():
    with pytest.raises(ValueError, match="room_size"):
        gym.make("CrowdNav-v0", scenario_options={"room_size": 2.0})


def test_time_limit_conflicting_with_max_episode_steps_raises():
    """10 s at dt = 0.25 is 40 steps, but the registered TimeLimit truncates at 100: a
    ValueError naming max_episode_steps, at make, at reset or at the latest while stepping."""
    with pytest.raises(ValueError, match=r"max_episode_steps"):
        env = gym.make("CrowdNav-v0", n_humans=0, time_limit=10.0)
        env.reset(seed=0)
        for _ in range(100):
            env.step(env.action_space.n - 1)  # stay: the episode cannot end early


def test_time_limit_consistent_with_max_episode_steps_is_accepted():
    env = gym.make("CrowdNav-v0", time_limit=10.0, max_episode_steps=40)
    env.reset(seed=0)
    assert env.unwrapped.horizon == 40


@pytest.mark.parametrize(
    ("n_headings", "fractions", "expected"),
    [(16, (0.5, 1.0), 33), (16, CROWDNAV_SPEEDS, 81), (8, (1.0,), 9), (1, (0.25, 0.5, 2.0), 4)],
)
def test_n_actions_is_headings_times_speeds_plus_stay(n_headings, fractions, expected):
    cfg = CrowdNavConfig.from_kwargs({"n_headings": n_headings, "speed_fractions": fractions})
    assert cfg.n_actions == n_headings * len(fractions) + 1 == expected
    env = gym.make("CrowdNav-v0", n_headings=n_headings, speed_fractions=fractions)
    assert env.action_space.n == expected
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4 + 6 * 5 + 16 + expected,)
    assert env.unwrapped.candidate_points().shape == (expected, 2)
    assert env.unwrapped.action_masks().shape == (expected,)


def test_speed_fractions_list_is_normalised_to_a_tuple():
    cfg = CrowdNavConfig.from_kwargs({"speed_fractions": [0.5, 1]})
    assert cfg.speed_fractions == (0.5, 1.0)
    assert isinstance(cfg.speed_fractions, tuple)


def test_defaults_and_obs_dim():
    cfg = CrowdNavConfig()
    assert cfg.n_actions == 33
    env = gym.make("CrowdNav-v0")
    assert env.observation_space.shape == (83,)
    env = gym.make("CrowdNav-v0", k_nearest=2, n_rays=4)
    assert env.observation_space.shape == (4 + 12 + 4 + 33,)


def test_config_is_frozen_and_replace_revalidates():
    cfg = CrowdNavConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.n_humans = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="n_humans"):
        dataclasses.replace(cfg, n_humans=99)


def test_human_params_follow_the_config():
    cfg = CrowdNavConfig(n_humans=7, human_radius=0.4, robot_radius=0.25, on_goal="stop")
    hp = cfg.human_params
    assert (hp.n_humans, hp.human_radius, hp.robot_radius, hp.on_goal) == (7, 0.4, 0.25, "stop")


def test_render_mode_is_validated():
    with pytest.raises(ValueError, match="render_mode"):
        CrowdNavEnv(render_mode="ascii")


def test_numpy_integers_are_accepted_and_bools_are_not_counts():
    cfg = CrowdNavConfig.from_kwargs({"n_humans": np.int64(4), "n_headings": np.int32(8)})
    assert cfg.n_humans == 4 and cfg.n_actions == 8 * 2 + 1
    with pytest.raises(ValueError, match="n_humans"):
        CrowdNavConfig.from_kwargs({"n_humans": True})
