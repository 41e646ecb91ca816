"""The natively batched vector env: bit-identical to single envs, Gymnasium's vector API."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import crowdnav_env
from crowdnav_env.vector import CrowdNavVectorEnv, make_vec


def _assert_infos_equal(a: dict, b: dict, where: str = "info") -> None:
    assert set(a) == set(b), f"{where}: keys differ: {sorted(set(a) ^ set(b))}"
    for key in a:
        if isinstance(a[key], dict):
            _assert_infos_equal(a[key], b[key], f"{where}[{key!r}]")
            continue
        x, y = a[key], b[key]
        assert x.dtype == y.dtype, f"{where}[{key!r}]: {x.dtype} vs {y.dtype}"
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{where}[{key!r}]"


def _random_valid_actions(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random allowed action per row (any action where none is allowed)."""
    return np.array([rng.choice(np.flatnonzero(m) if m.any() else len(m)) for m in masks])


def _sync_of(env_id: str, n: int, **options) -> gym.vector.SyncVectorEnv:
    return gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **options) for _ in range(n)])


@pytest.mark.parametrize(
    ("env_id", "options", "steps"),
    [
        ("CrowdNav-v0", {}, 260),
        (
            "CrowdNav-v0",
            {"cost_to_go": True, "predicted_gaps": True, "max_episode_steps": 15},
            60,
        ),
        ("CrowdNav-CircleCrossing-v0", {"max_episode_steps": 12}, 60),
        ("CrowdNav-DenseCrossing-v0", {}, 150),
        # fewer people in sight than observation slots: the empty slots are zeros
        ("CrowdNav-CircleCrossing-v0", {"n_humans": 2, "sensor_range": 3.0}, 120),
        ("CrowdNav-v0", {"n_humans": 3, "sensor_range": 2.5, "max_episode_steps": 30}, 60),
        (
            "CrowdNav-SquareCrossing-v0",
            {"randomize_attributes": True, "on_goal": "new_goal", "max_episode_steps": 30},
            90,
        ),
        (
            "CrowdNav-CircleCrossing-v0",
            {
                "randomize_attributes": True,
                "scenario_options": {"circle_radius": 2.0, "arena_half_size": 6.0},
                "max_episode_steps": 20,
            },
            60,
        ),
        ("CrowdNav-Corridor-v0", {"observation": "dict", "costmap_size": 8}, 40),
        ("CrowdNav-Mixed-v0", {"robot_visible": True, "max_episode_steps": 20}, 60),
        ("CrowdNav-Mixed-v0", {"randomize_attributes": True, "max_episode_steps": 25}, 100),
    ],
)
def test_trajectories_match_single_envs_across_autoresets(env_id, options, steps):
    """Observations, masks, rewards, terminations, truncations and infos (layout, dtypes,
    values) equal a SyncVectorEnv of gym.make envs reset with the same seeds, bit for bit,
    through many autoresets (random valid actions, some masked ones too)."""
    n = 5
    single = {k: v for k, v in options.items() if k != "max_episode_steps"}
    make_kw = {k: v for k, v in options.items() if k == "max_episode_steps"}
    ref = gym.vector.SyncVectorEnv(
        [lambda: gym.make(env_id, **single, **make_kw) for _ in range(n)]
    )
    vec = make_vec(env_id, num_envs=n, **options)
    obs, info = vec.reset(seed=7)
    obs_ref, info_ref = ref.reset(seed=7)
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(steps + 1):
        if isinstance(obs, dict):
            for key in obs:
                assert np.array_equal(obs[key], obs_ref[key]), (t, key)
        else:
            assert np.array_equal(obs, obs_ref), t
        _assert_infos_equal(info, info_ref, f"step {t}")
        masks = vec.action_masks()
        assert masks.shape == (n, vec.single_action_space.n)
        assert np.array_equal(masks, np.stack(ref.call("action_masks")))
        if t == steps:
            break
        actions = _random_valid_actions(masks, rng)
        if t % 17 == 3:
            actions[0] = rng.integers(vec.single_action_space.n)  # maybe masked: a collision
        obs, reward, term, trunc, info = vec.step(actions)
        obs_ref, reward_ref, term_ref, trunc_ref, info_ref = ref.step(actions)
        assert np.array_equal(reward, reward_ref), t
        assert np.array_equal(term, term_ref), t
        assert np.array_equal(trunc, trunc_ref), t
        ends += int((term | trunc).sum())
    assert ends >= n  # the comparison went through autoresets


def test_reset_options_seeds_and_reset_mask():
    vec = make_vec("CrowdNav-CircleCrossing-v0", num_envs=3)
    _, info = vec.reset(seed=[1, None, 3], options={"scenario_seed": [10, 11, None]})
    assert info["scenario_seed"][:2].tolist() == [10, 11]
    assert info["_scenario_seed"].all()
    single = gym.make("CrowdNav-CircleCrossing-v0")
    _, single_info = single.reset(seed=3)
    assert info["scenario_seed"][2] == single_info["scenario_seed"]
    obs, info = vec.reset(options={"scenario_seed": 5})
    assert (info["scenario_seed"] == 5).all()
    assert np.array_equal(obs[0], obs[1])
    vec.step(np.zeros(3, dtype=np.int64))
    obs, info = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert info["_scenario_seed"].tolist() == [False, True, False]
    assert vec.step_counts.tolist() == [1, 0, 1]


def test_vector_api_and_autoreset_metadata():
    vec = make_vec("CrowdNav-v0", num_envs=4)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert isinstance(vec, gym.vector.VectorEnv)
    assert vec.single_action_space == gym.spaces.Discrete(33)
    assert vec.action_space == gym.spaces.MultiDiscrete([33] * 4)
    obs, _ = vec.reset(seed=0)
    assert obs.dtype == np.float32 and obs in vec.observation_space
    rng = np.random.default_rng(1)
    for _ in range(30):
        obs, reward, term, trunc, _ = vec.step(_random_valid_actions(vec.action_masks(), rng))
        assert obs in vec.observation_space
        assert reward.shape == term.shape == trunc.shape == (4,)
        assert reward.dtype == np.float64 and term.dtype == trunc.dtype == np.bool_
    # Gymnasium's own vector wrappers accept it.
    wrapped = gym.wrappers.vector.RecordEpisodeStatistics(vec)
    wrapped.reset(seed=0)
    wrapped.step(vec.action_space.sample())
    wrapped.close()


def test_step_before_reset_raises():
    vec = make_vec("CrowdNav-v0", num_envs=2)
    with pytest.raises(gym.error.ResetNeeded):
        vec.step(np.zeros(2, dtype=np.int64))
    with pytest.raises(gym.error.ResetNeeded):
        vec.action_masks()


@pytest.mark.parametrize(
    ("actions", "error", "match"),
    [
        (np.zeros(3, dtype=np.int64), ValueError, r"shape \(2,\)"),
        (np.zeros((2, 1), dtype=np.int64), ValueError, r"shape \(2,\)"),
        (np.zeros(2), TypeError, "integers"),
        (np.array([True, False]), TypeError, "integers"),
        (["a", "b"], TypeError, "integers"),
        (np.array([0, 33]), ValueError, r"\[0, 33\)"),
        (np.array([-1, 0]), ValueError, r"\[0, 33\)"),
        (5, ValueError, r"shape \(2,\)"),
    ],
)
def test_bad_actions_raise_clear_errors(actions, error, match):
    vec = make_vec("CrowdNav-v0", num_envs=2)
    vec.reset(seed=0)
    with pytest.raises(error, match=match):
        vec.step(actions)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_envs": 0}, "num_envs must be >= 1"),
        ({"num_envs": 2, "n_humanz": 3}, "n_humanz"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, "render_mode"),
        ({"num_envs": 2, "time_limit": 10.0, "max_episode_steps": 100}, "max_episode_steps"),
    ],
)
def test_bad_construction_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CrowdNavVectorEnv(**kwargs)


def test_bad_reset_options_raise():
    vec = make_vec("CrowdNav-v0", num_envs=2)
    with pytest.raises(TypeError, match="reset_mask"):  # as Gymnasium's SyncVectorEnv
        vec.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="unknown reset option"):
        vec.reset(options={"scenario": 1})
    with pytest.raises(ValueError, match="scenario_seed must be >= 0"):
        vec.reset(options={"scenario_seed": -1})
    with pytest.raises(ValueError, match="2 seeds"):
        vec.reset(seed=[1, 2, 3])


def _state(vec: CrowdNavVectorEnv) -> tuple:
    return (
        vec.step_counts.tolist(),
        vec.scenario_seeds.tolist(),
        vec.robot_positions.tolist(),
        [None if r is None else r.bit_generator.state for r in vec._rngs],
    )


def _single_error(seed) -> tuple[type, str]:
    try:
        gym.make("CrowdNav-v0").reset(seed=seed)
    except Exception as e:
        return type(e), str(e)
    raise AssertionError(f"the single env takes seed={seed!r}")


@pytest.mark.parametrize("seed", [[5, -1], [5, 1.5], 1.5, "7", -1, [5, np.int64(3)]], ids=repr)
def test_a_refused_seed_changes_no_env(seed):
    """Each bad seed is the single env's error, raised before any env changes."""
    vec = make_vec("CrowdNav-v0", num_envs=2)
    vec.reset(seed=0)
    vec.step(np.zeros(2, dtype=np.int64))
    before = _state(vec)
    error, message = _single_error(seed[1] if isinstance(seed, list) else seed)
    with pytest.raises(error) as e:
        vec.reset(seed=seed)
    assert str(e.value) == message
    assert _state(vec) == before
    vec.step(np.zeros(2, dtype=np.int64))  # the episodes go on
    assert vec.step_counts.tolist() == [2, 2]


def test_a_reset_mask_must_cover_the_envs_never_reset():
    vec = make_vec("CrowdNav-v0", num_envs=2)
    with pytest.raises(ValueError, match=r"leaves envs \[1\] that were never reset"):
        vec.reset(seed=0, options={"reset_mask": np.array([True, False])})
    assert vec.step_counts.tolist() == [0, 0] and vec._rngs == [None, None]
    with pytest.raises(gym.error.ResetNeeded):  # still nothing was reset
        vec.step(np.zeros(2, dtype=np.int64))
    vec.reset(seed=0)
    vec.step(np.zeros(2, dtype=np.int64))
    obs, _ = vec.reset(options={"reset_mask": np.array([True, False])})  # now fine
    assert vec.step_counts.tolist() == [0, 1] and obs.shape == (
        2,
        *vec.single_observation_space.shape,
    )


@pytest.mark.parametrize(
    ("mask", "error"),
    [
        ([True, False], TypeError),
        (np.array([1, 0]), TypeError),
        (np.array([True]), ValueError),
        (np.array([False, False]), ValueError),
    ],
    ids=["list", "int-array", "shape", "all-false"],
)
def test_bad_reset_masks_are_gymnasiums_errors_and_change_nothing(mask, error):
    vec = make_vec("CrowdNav-v0", num_envs=2)
    vec.reset(seed=0)
    vec.step(np.zeros(2, dtype=np.int64))
    before = _state(vec)
    sync = _sync_of("CrowdNav-v0", 2)
    sync.reset(seed=0)
    with pytest.raises(error) as expected:
        sync.reset(options={"reset_mask": mask})
    with pytest.raises(error) as e:
        vec.reset(options={"reset_mask": mask})
    assert str(e.value) == str(expected.value)
    assert _state(vec) == before


def test_make_vec_of_every_id_matches_its_spec():
    for env_id, options in crowdnav_env.ENV_IDS.items():
        vec = make_vec(env_id, num_envs=2)
        assert vec.spec is not None and vec.spec.id == env_id
        assert vec.horizon == 100
        assert vec.config.scenario == options["scenario"]
        assert vec.config.n_humans == options["n_humans"]
    with pytest.raises(ValueError, match="not a CrowdNav id"):
        make_vec("CartPole-v1")


def test_batched_crowds_survive_padded_arrays_growing():
    """Crowds of different sizes in one WorldBatch: loading a larger crowd grows the padded
    arrays and moves the live spaces' batch records, and every env's frames still equal a
    CrowdTape's of its scenario, bit for bit (chunked in batch, mid-episode growth)."""
    from crowdnav_env.config import CrowdNavConfig
    from crowdnav_env.env import new_crowd
    from crowdnav_env.scenarios import HumanParams, make_scenario
    from crowdnav_env.vector.batch import WorldBatch

    config = CrowdNavConfig(scenario="room")
    batch = WorldBatch(3, config, horizon=40)
    sizes = [(0, "room", 2), (1, "circle_crossing", 0), (2, "room", 9)]
    scenarios = {
        e: make_scenario(family, 11 + e, HumanParams(n_humans=h)) for e, family, h in sizes
    }
    batch.load(0, scenarios[0])
    batch.load(1, scenarios[1])
    batch.ensure(np.array([0, 1]), np.array([5, 5]))
    before = batch.records.shape
    batch.load(2, scenarios[2])  # 9 people: more rows for everyone
    assert batch.records.shape[1] > before[1]
    rows = np.arange(3)
    for t in (7, 23, 40):
        batch.ensure(rows, np.full(3, t))
    for e, scenario in scenarios.items():
        _, tape = new_crowd(scenario, config)
        tape.ensure(40)
        h = scenario.n_humans
        assert batch.filled[e] == 41
        np.testing.assert_array_equal(batch.tape_pos[e, :, :h], tape.positions[:41])
        np.testing.assert_array_equal(batch.tape_vel[e, :, :h], tape.velocities[:41])


@pytest.mark.parametrize("env_id", sorted(crowdnav_env.ENV_IDS))
def test_gymnasium_make_vec_builds_the_native_vector_env(env_id):
    """gym.make_vec(id, N, vectorization_mode="vector_entry_point") (and the default mode) is
    the native vector env, equal to N envs of gym.make, through an autoreset."""
    n, steps = 4, 14
    vec = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=10
    )
    assert isinstance(vec, CrowdNavVectorEnv) and vec.horizon == 10
    assert vec.spec is not None and vec.spec.id == env_id
    default = gym.make_vec(env_id, num_envs=2)
    assert isinstance(default, CrowdNavVectorEnv)
    default.close()
    ref = _sync_of(env_id, n, max_episode_steps=10)
    obs, info = vec.reset(seed=3)
    obs_ref, info_ref = ref.reset(seed=3)
    rng = np.random.default_rng(1)
    ends = 0
    for t in range(steps):
        assert np.array_equal(obs, obs_ref), t
        _assert_infos_equal(info, info_ref, f"step {t}")
        actions = _random_valid_actions(vec.action_masks(), rng)
        obs, reward, term, trunc, info = vec.step(actions)
        obs_ref, reward_ref, term_ref, trunc_ref, info_ref = ref.step(actions)
        assert np.array_equal(reward, reward_ref), t
        assert np.array_equal(term, term_ref) and np.array_equal(trunc, trunc_ref), t
        ends += int((term | trunc).sum())
    assert ends >= n  # through the 10-step limit and the autoreset
    vec.close()
    ref.close()


@pytest.mark.parametrize(
    ("env_id", "options"),
    [
        ("CrowdNav-CircleCrossing-v0", {}),
        ("CrowdNav-v0", {}),  # the room
        ("CrowdNav-Corridor-v0", {"n_humans": 12}),
        ("CrowdNav-Corridor-v0", {"on_goal": "stop", "scenario_options": {"width": 2.0}}),
        ("CrowdNav-Mixed-v0", {"randomize_attributes": True}),
        ("CrowdNav-v0", {"n_humans": 9, "scenario_options": {"group_fraction": 0.5}}),
    ],
)
def test_batched_resets_make_the_single_envs_worlds(env_id, options):
    """The batched resets of every family but the UPO scenes: each env's scenario (made
    from its seed when asked), world, robot start and candidates are a single env's."""
    from crowdnav_env.sim.chipmunk import NATIVE_DISCS  # batched where compiled discs run

    vec = make_vec(env_id, num_envs=3, **options)
    assert vec.worlds.batched == NATIVE_DISCS
    assert not make_vec(env_id, num_envs=1, robot_visible=True, **options).worlds.batched
    upo = {"scenario": "mixed", "scenario_options": {"families": ["upo", "room"]}}
    assert not make_vec("CrowdNav-v0", num_envs=1, **upo).worlds.batched  # UPO: in Python
    _, infos = vec.reset(seed=5)
    for e in range(3):
        single = gym.make(env_id, **options)
        _, info = single.reset(seed=5 + e)
        assert infos["scenario"][e] == info["scenario"]
        want, got = single.unwrapped.scenario, vec.env_attr(e, "scenario")
        assert got.seed == want.seed and got.family == want.family
        for name in ("human_starts", "human_waypoints", "human_radii", "bounds", "robot_start"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        for mine, theirs in zip(got.obstacles, want.obstacles, strict=True):
            np.testing.assert_array_equal(mine, theirs)
        np.testing.assert_array_equal(vec.candidate_points(e), single.unwrapped.candidate_points())
        np.testing.assert_array_equal(vec.worlds.goals[e], want.robot_goal)


def test_batched_resets_fail_and_free_as_the_single_envs():
    """A scenario that cannot be made raises the single env's error (open families and each
    way a room fails); the batch's own chipmunk spaces are freed with it."""
    import gc

    from crowdnav_env.scenarios import ScenarioGenerationError

    crowded = {"n_humans": 20, "scenario_options": {"square_width": 2.0, "arena_half_size": 5.0}}
    with pytest.raises(ScenarioGenerationError) as single_error:
        gym.make("CrowdNav-SquareCrossing-v0", **crowded).reset(seed=0)
    with pytest.raises(ScenarioGenerationError) as vector_error:
        make_vec("CrowdNav-SquareCrossing-v0", num_envs=2, **crowded).reset(seed=0)
    assert str(vector_error.value) == str(single_error.value)
    rooms = [
        {
            "n_humans": 50,
            "scenario_options": {"room_size": 4.0, "n_furniture": (0, 0), "min_separation": 2.0},
        },
        {
            "n_humans": 40,
            "scenario_options": {"room_size": 5.0, "group_fraction": 1.0, "min_separation": 2.0},
        },
        {
            "n_humans": 3,
            "scenario_options": {"room_size": 4.0, "n_furniture": (50, 50), "min_separation": 2.0},
        },
    ]
    mixed = {"scenario": "mixed", "n_humans": 50, "human_radius": 0.5}  # the family's message
    mixes = [{**mixed, "scenario_options": {"families": [f]}} for f in ("room", "corridor")]
    for room in [*rooms, *mixes, {**mixed, "scenario_options": {"families": ["square_crossing"]}}]:
        with pytest.raises(ScenarioGenerationError) as single_error:
            gym.make("CrowdNav-v0", **room).reset(seed=0)
        with pytest.raises(ScenarioGenerationError) as vector_error:
            make_vec("CrowdNav-v0", num_envs=2, **room).reset(seed=0)
        assert str(vector_error.value) == str(single_error.value)
    for _ in range(30):  # build and free many batches' spaces
        for env_id in ("CrowdNav-DenseCrossing-v0", "CrowdNav-v0"):
            v = make_vec(env_id, num_envs=8)
            v.reset(seed=1)
            v.step(np.zeros(8, dtype=np.int64))
            del v
    gc.collect()


def test_a_vector_env_cannot_be_copied_or_pickled():
    """Its crowds' chipmunk spaces are freed by the batch itself: a copy would step freed
    memory (it crashed the interpreter), so copying and pickling fail with a clear error."""
    import copy
    import pickle

    for env_id in ("CrowdNav-CircleCrossing-v0", "CrowdNav-v0"):
        vec = make_vec(env_id, num_envs=2)
        vec.reset(seed=0)
        for attempt in (copy.deepcopy, copy.copy, pickle.dumps):
            target = vec.worlds if attempt is copy.copy else vec
            with pytest.raises(TypeError, match="cannot be copied or pickled"):
                attempt(target)
        vec.step(np.zeros(2, dtype=np.int64))  # the original is untouched
