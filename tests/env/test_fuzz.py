"""Seeded fuzzing of the env's inputs (issue 11): config and scenario options, reset options
and actions, valid or not. Every outcome is a clean episode or a ``ValueError`` /
``TypeError`` raised by ``gym.make``, ``reset`` or ``step`` with a message naming what is
wrong: never a deep numpy error, a hang, or a non-finite observation or reward."""

from __future__ import annotations

import dataclasses
import math
import os
import time
import traceback
import warnings

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from crowdnav_env import SCENARIOS
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.scenarios import scenario_option_names
from crowdnav_env.scenarios.base import _option_defaults

NUMBERS = st.one_of(
    st.sampled_from([-1.0, 0.0, 1e-9, 0.1, 0.3, 1.0, 2.5, 7.0, 50.0, 1e5, 1e308]),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.floats(0.05, 20.0),
    st.floats(0.05, 20.0),
    st.integers(-3, 60),
)
ODD = st.sampled_from([None, True, "5", "room", (), (1,), (2, 1), (0.5, 1.5), [1, 3], {}])
WILD = st.one_of(NUMBERS, ODD, st.tuples(NUMBERS, NUMBERS))
#: Plausible values of the config fields (near the defaults; a few out of range).
TYPED = {
    "n_humans": st.integers(0, 52),
    "randomize_attributes": st.booleans(),
    "robot_visible": st.booleans(),
    "on_goal": st.sampled_from([None, "stop", "new_goal"]),
    "observation": st.sampled_from(["flat", "dict"]),
    "seed_split": st.sampled_from(["train", "validation", "test"]),
    "speed_fractions": st.lists(st.floats(0.05, 2.0), min_size=1, max_size=4),
    "n_headings": st.integers(1, 40),
    "k_nearest": st.integers(0, 12),
    "n_rays": st.integers(0, 40),
    "costmap_size": st.integers(4, 64),
    "tape_chunk": st.integers(1, 64),
    "time_limit": st.none(),
    "collision_penalty": st.floats(-1.0, 0.0),
    "sensor_range": st.one_of(st.just(math.inf), st.floats(0.5, 10.0)),
}
FIELDS = [f.name for f in dataclasses.fields(CrowdNavConfig)]
#: Config fields fuzzed (scenario and scenario_options are drawn separately).
FUZZED = [f for f in FIELDS if f not in ("scenario", "scenario_options")]
DEFAULTS = {f.name: f.default for f in dataclasses.fields(CrowdNavConfig)}


def near(default: object) -> st.SearchStrategy:
    """Numbers around a positive default (0.5x..2x), else any number."""
    if isinstance(default, int | float) and not isinstance(default, bool) and default > 0:
        return st.floats(0.5 * default, 2.0 * default)
    return NUMBERS


def plausible(name: str) -> st.SearchStrategy:
    return TYPED[name] if name in TYPED else near(DEFAULTS[name])


def plausible_option(family: str, name: str) -> st.SearchStrategy:
    if name == "families":
        return st.lists(st.sampled_from(sorted(set(SCENARIOS) - {"mixed"})), min_size=1)
    if name == "n_furniture":
        return st.tuples(st.integers(0, 4), st.integers(4, 8))
    if name == "furniture_size":
        return st.tuples(st.floats(0.2, 0.8), st.floats(0.8, 2.5))
    return near(_option_defaults(SCENARIOS[family])[name])


WILD_FAMILIES = st.one_of(
    st.lists(st.sampled_from([*sorted(SCENARIOS), "moon", 3]), max_size=3),
    st.sampled_from(["room", None, ()]),
)


@st.composite
def configs(draw):
    """A plausible config (which may still not fit: too many people for the space), or one
    with one wild value (a wrong type, a non-finite or out-of-range number, an unknown key)."""
    family = draw(st.sampled_from(sorted(SCENARIOS)))
    names = scenario_option_names(family)
    keys = draw(st.lists(st.sampled_from(names), max_size=2, unique=True))
    options = {k: draw(plausible_option(family, k)) for k in keys}
    config = {"scenario": family, "scenario_options": options}
    for name in draw(st.lists(st.sampled_from(FUZZED), max_size=4, unique=True)):
        config[name] = draw(plausible(name))
    wild = draw(st.sampled_from(["none", "none", "field", "option", "key"]))
    if wild == "field":
        config[draw(st.sampled_from(FIELDS))] = draw(WILD)
    elif wild == "option":
        name = draw(st.sampled_from(names))
        options[name] = draw(WILD_FAMILIES if name == "families" else WILD)
    elif wild == "key":
        options["bogus"] = 1
    return config


RESET_OPTIONS = st.one_of(
    st.none(),
    st.just({}),
    st.fixed_dictionaries({"scenario_seed": st.one_of(st.integers(-2, 3_000_000), WILD)}),
    st.sampled_from(["x", ["scenario_seed"], 3, {"bogus": 1}]),
)
ACTIONS = st.one_of(
    st.integers(0, 32),
    st.integers(0, 32),
    st.integers(-2, 40),
    st.sampled_from([np.int64(4), np.array(7), np.array([3]), np.array(2.0), np.uint8(1)]),
    WILD,
)

#: Wall-clock bound of one example (make + reset + steps), s: a slower one is a "hang".
SLOW = 5.0


def _clear(e: BaseException) -> bool:
    """A clear error: a ValueError or TypeError with a message, raised by crowdnav_env's own
    checks (not deep inside numpy, scipy or pymunk)."""
    where = traceback.extract_tb(e.__traceback__)[-1].filename
    ours = f"{os.sep}crowdnav_env{os.sep}" in where
    return isinstance(e, ValueError | TypeError) and len(str(e)) > 10 and ours


def _is_action(a: object, n: int) -> bool:
    """What ``step`` must accept: an int in [0, n), a numpy integer or a 0-d integer array."""
    if isinstance(a, np.ndarray):
        return a.ndim == 0 and a.dtype.kind in "iu" and 0 <= int(a) < n
    return isinstance(a, int | np.integer) and not isinstance(a, bool) and 0 <= a < n


def _check_obs(env: gym.Env, obs: object) -> None:
    vec = obs["vector"] if isinstance(obs, dict) else obs
    assert np.all(np.isfinite(vec)), f"non-finite observation {vec}"
    assert env.observation_space.contains(obs), "observation outside the observation space"


@seed(20261216)
@settings(
    deadline=None,
    max_examples=max(400, settings.default.max_examples),  # ~6 s; more with "thorough"
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(config=configs(), reset_options=RESET_OPTIONS, actions=st.lists(ACTIONS, max_size=8))
def test_fuzzed_inputs_give_clean_episodes_or_clear_errors(config, reset_options, actions):
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # overflow / invalid value in numpy
        try:
            env = gym.make("CrowdNav-v0", disable_env_checker=True, **config)
        except Exception as e:
            assert _clear(e), f"gym.make({config}) raised {type(e).__name__}: {e}"
            return
        try:
            obs, _ = env.reset(seed=0, options=reset_options)
        except Exception as e:
            assert _clear(e), f"reset({reset_options}) of {config}: {type(e).__name__}: {e}"
            return
        _check_obs(env, obs)
        for a in actions:
            try:
                obs, reward, terminated, truncated, _ = env.step(a)
            except Exception as e:
                assert _clear(e), f"step({a!r}) of {config}: {type(e).__name__}: {e}"
                assert not _is_action(a, env.action_space.n), f"step({a!r}) raised {e}"
                continue
            assert _is_action(a, env.action_space.n), f"step({a!r}) ran silently"
            _check_obs(env, obs)
            assert math.isfinite(reward), f"reward {reward}"
            if terminated or truncated:
                break
        env.close()
    assert time.perf_counter() - started < SLOW, f"{config} took more than {SLOW} s"
