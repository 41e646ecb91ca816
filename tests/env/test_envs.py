"""The registered Gymnasium ids: API checks, determinism, infos, vectorisation, modes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from _helpers import canon, rollout, rollout_digest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import crowdnav_env
from crowdnav_env import CrowdNavEnv

ENV_IDS = list(crowdnav_env.ENV_IDS)
TESTS_DIR = Path(__file__).resolve().parents[1]  # tests/, where _helpers.py lives
STEP_KEYS = {"is_success", "collision", "min_human_distance", "reward_terms"}
METRIC_KEYS = {
    "success",
    "collision",
    "timeout",
    "time_to_goal",
    "path_length",
    "min_human_distance",
    "discomfort_frequency",
    "heading_change",
    "jerk",
}
STAY = 32


def _run_checker(checker, env, allowed=()) -> list[str]:
    """Run an env checker with every warning recorded; return the ones not allowed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        checker(env)
    msgs = [f"{w.category.__name__}: {w.message}" for w in caught]
    return [m for m in msgs if not any(a in m for a in allowed)]


def _subprocess_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS_DIR), env.get("PYTHONPATH", "")])
    env["PYTHONHASHSEED"] = "4321"  # a different str-hash salt than this process
    env["SDL_VIDEODRIVER"] = "dummy"
    return env


# --------------------------------------------------------------------------- env checkers
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    unexpected = _run_checker(gym_check_env, env.unwrapped)
    env.close()
    assert unexpected == []


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id):
    env = gym.make(env_id)
    unexpected = _run_checker(lambda e: sb3_check_env(e, warn=True), env)
    env.close()
    assert unexpected == []


@pytest.mark.parametrize("observation", ["flat", "dict"])
def test_observation_bounds_are_finite(observation):
    """Every slot is bounded (distances by the arena, speeds by the speed cap); infinite
    bounds make gymnasium's checker warn ("This is probably too low/high")."""
    env = gym.make("CrowdNav-v0", observation=observation)
    space = env.observation_space
    boxes = list(space.spaces.values()) if isinstance(space, gym.spaces.Dict) else [space]
    for box in boxes:
        assert np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high))
        assert np.all(box.low <= box.high)
    env.close()


def test_dict_observation_passes_checkers():
    env = gym.make("CrowdNav-v0", observation="dict", costmap_size=36)
    assert _run_checker(gym_check_env, env.unwrapped) == []
    # SB3 treats any 3-D Box as a CnnPolicy image and warns that a float32 costmap is not a
    # uint8 image; the costmap carries signed velocities, so that cannot be avoided.
    sb3_image = ("is an image but its `dtype`", "bounds are not in [0, 255]")
    assert _run_checker(lambda e: sb3_check_env(e, warn=True), env, sb3_image) == []
    env.close()


# --------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_episode_bit_for_bit(env_id):
    a = rollout(env_id, seed=7, n_steps=120)
    b = rollout(env_id, seed=7, n_steps=120)
    assert len(a) == len(b)
    for i, (ra, rb) in enumerate(zip(a, b, strict=True)):
        assert ra == rb, f"record {i} differs"


def test_different_seeds_differ():
    a = rollout("CrowdNav-v0", seed=1, n_steps=5)
    b = rollout("CrowdNav-v0", seed=2, n_steps=5)
    assert a[0] != b[0]


def test_reset_without_seed_continues_the_rng(make_env):
    env = make_env("CrowdNav-v0")
    _, i1 = env.reset(seed=3)
    _, i2 = env.reset()
    _, i3 = env.reset(seed=3)
    assert i1["scenario_seed"] == i3["scenario_seed"] != i2["scenario_seed"]


def test_same_seed_same_digest_across_processes():
    ids = ["CrowdNav-v0", "CrowdNav-Mixed-v0", "CrowdNav-Corridor-v0"]
    code = textwrap.dedent(f"""
        import json
        from _helpers import rollout_digest
        print(json.dumps({{i: rollout_digest(i, 11, 60) for i in {ids!r}}}))
    """)
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=_subprocess_env(),
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    assert theirs == {i: rollout_digest(i, 11, 60) for i in ids}


def test_scenario_seed_option_selects_the_scenario(make_env):
    a, b = make_env("CrowdNav-v0"), make_env("CrowdNav-v0")
    obs_a, info_a = a.reset(seed=1, options={"scenario_seed": 1234})
    obs_b, info_b = b.reset(seed=99, options={"scenario_seed": 1234})
    assert info_a["scenario_seed"] == info_b["scenario_seed"] == 1234
    np.testing.assert_array_equal(obs_a, obs_b)
    sa, sb = a.unwrapped.scenario, b.unwrapped.scenario
    for name in ("robot_start", "robot_goal", "human_starts", "human_waypoints", "bounds"):
        np.testing.assert_array_equal(getattr(sa, name), getattr(sb, name))
    for _ in range(10):
        ra = a.step(5)
        rb = b.step(5)
        assert canon(ra) == canon(rb)
    # ... and equals the scenario generator's output for that seed
    from crowdnav_env.scenarios import make_scenario

    ref = make_scenario("room", 1234, a.unwrapped.config.human_params)
    np.testing.assert_array_equal(sa.human_starts, ref.human_starts)
    # another seed gives another scenario
    obs_c, _ = b.reset(options={"scenario_seed": 1235})
    assert not np.array_equal(obs_a, obs_c)


@pytest.mark.parametrize("split", ["train", "validation", "test"])
def test_reset_draws_scenario_seeds_from_the_split(make_env, split):
    from crowdnav_env.splits import SPLITS

    env = make_env("CrowdNav-CircleCrossing-v0", seed_split=split)
    seeds = [env.reset(seed=s)[1]["scenario_seed"] for s in range(5)]
    assert all(s in SPLITS[split] for s in seeds)


def test_unknown_reset_option_raises(make_env):
    env = make_env("CrowdNav-v0")
    with pytest.raises(ValueError, match=r"unknown reset option.*scenario_seed"):
        env.reset(seed=0, options={"scenario": 3})


def test_stepping_before_reset_raises(make_env):
    env = CrowdNavEnv()
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    with pytest.raises(gym.error.ResetNeeded):
        env.action_masks()
    with pytest.raises(gym.error.ResetNeeded):
        env.candidate_points()
    wrapped = make_env("CrowdNav-v0")
    with pytest.raises(gym.error.ResetNeeded):
        wrapped.step(0)


def test_invalid_actions_raise(small_env):
    for bad in (-1, small_env.action_space.n):
        with pytest.raises(ValueError, match="action"):
            small_env.unwrapped.step(bad)


# ------------------------------------------------------------------------------- infos
def _check_step_info(info):
    assert set(info) >= STEP_KEYS
    assert isinstance(info["is_success"], bool)
    assert info["collision"] in (None, "human", "obstacle")
    assert isinstance(info["min_human_distance"], float)
    assert set(info["reward_terms"]) == {"success", "collision", "discomfort", "progress"}


def _check_metrics(m, terminated, info):
    assert set(m) >= METRIC_KEYS
    assert m["success"] == info["is_success"]
    assert m["collision"] == info["collision"]
    assert m["timeout"] == (not terminated)
    assert m["path_length"] >= 0 and 0 <= m["discomfort_frequency"] <= 1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_keys_every_step_and_metrics_at_the_end(make_env, env_id):
    env = make_env(env_id)
    rng = np.random.default_rng(0)
    for episode in range(3):
        env.reset(seed=episode)
        u = env.unwrapped
        for t in range(1, 101):
            legal = np.flatnonzero(u.action_masks())
            obs, reward, terminated, truncated, info = env.step(int(rng.choice(legal)))
            _check_step_info(info)
            assert env.observation_space.contains(obs)
            assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
            if terminated or truncated:
                break
            assert "episode_metrics" not in info, f"metrics before the end (step {t})"
        assert terminated or truncated
        assert truncated == (t == 100 and not terminated)
        assert terminated == (info["is_success"] or info["collision"] is not None)
        assert "episode_metrics" in info
        _check_metrics(info["episode_metrics"], terminated, info)
        assert info["episode_metrics"]["steps"] == t


def test_truncation_at_100_steps_has_metrics(make_env):
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=0)
    obs, _ = env.reset(seed=0)
    for t in range(1, 101):
        obs, _reward, terminated, truncated, info = env.step(STAY)
        assert not terminated
        assert truncated == (t == 100)
        assert ("episode_metrics" in info) == (t == 100)
    m = info["episode_metrics"]
    assert m["timeout"] and not m["success"] and m["collision"] is None
    assert np.isnan(m["time_to_goal"]) and m["path_length"] == 0.0
    assert m["min_human_distance"] == np.inf
    assert obs[3] == 0.0  # no time left


@pytest.mark.parametrize("max_steps", [20, 150])
def test_custom_max_episode_steps_sets_the_horizon(make_env, max_steps):
    """gym.make(..., max_episode_steps=N): the TimeLimit truncates at N, so the time-left
    slot must reach 0 and episode_metrics must be reported at step N."""
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=0, max_episode_steps=max_steps)
    obs, _ = env.reset(seed=0)
    assert obs[3] == 1.0
    for t in range(1, max_steps + 1):
        obs, _reward, _terminated, truncated, info = env.step(STAY)
        assert obs[3] == pytest.approx(1.0 - t / max_steps, abs=1e-6)
    assert truncated
    assert "episode_metrics" in info


def test_time_limit_option_sets_the_horizon(make_env):
    env = make_env("CrowdNav-CircleCrossing-v0", n_humans=0, time_limit=5.0, max_episode_steps=20)
    obs, _ = env.reset(seed=0)
    for t in range(1, 21):
        obs, _reward, _terminated, truncated, info = env.step(STAY)
        assert ("episode_metrics" in info) == (t == 20)
    assert truncated and obs[3] == 0.0


# ------------------------------------------------------------------------ vectorisation
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_make_vec(mode):
    envs = gym.make_vec("CrowdNav-v0", num_envs=4, vectorization_mode=mode)
    try:
        obs, info = envs.reset(seed=0)
        assert obs.shape == (4, 83) and obs.dtype == np.float32
        assert len(set(info["scenario_seed"].tolist())) == 4
        envs.action_space.seed(0)
        ended = 0
        for _ in range(60):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
            assert obs.shape == (4, 83) and reward.shape == (4,)
            assert envs.observation_space.contains(obs)
            for k in STEP_KEYS:
                assert k in info
            ended += int(np.sum(terminated | truncated))
        assert ended > 0, "random actions should end some episodes (autoreset exercised)"
    finally:
        envs.close()


def test_sync_and_async_vector_envs_agree():
    runs = []
    for mode in ("sync", "async"):
        envs = gym.make_vec("CrowdNav-Corridor-v0", num_envs=2, vectorization_mode=mode)
        obs, _ = envs.reset(seed=5)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(20):
            obs, *_ = envs.step(rng.integers(0, 33, 2))
            out.append(obs)
        envs.close()
        runs.append(np.stack(out))
    np.testing.assert_array_equal(runs[0], runs[1])


SB3_SCRIPT = """
import crowdnav_env  # noqa: F401  (registration; the forkserver re-imports this module)
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv


if __name__ == "__main__":
    venv = make_vec_env("CrowdNav-v0", n_envs=4, vec_env_cls=SubprocVecEnv, seed=0)
    obs = venv.reset()
    assert obs.shape == (4, 83), obs.shape
    rng = np.random.default_rng(0)
    dones = 0
    for _ in range(40):
        obs, rewards, done, infos = venv.step(rng.integers(0, venv.action_space.n, 4))
        assert obs.shape == (4, 83) and rewards.shape == (4,)
        assert all("is_success" in i and "reward_terms" in i for i in infos)
        dones += int(done.sum())
        for d, i in zip(done, infos):
            if d:
                assert "episode_metrics" in i and "terminal_observation" in i
    masks = venv.env_method("action_masks")
    assert len(masks) == 4 and masks[0].shape == (33,)
    venv.close()
    print("OK", dones)
"""


@pytest.mark.slow
def test_sb3_subproc_vec_env(tmp_path):
    script = tmp_path / "sb3_subproc.py"
    script.write_text(SB3_SCRIPT)
    out = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        env=_subprocess_env(),
        timeout=300,
        check=False,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.startswith("OK"), out.stdout
    assert int(out.stdout.split()[1]) > 0


def test_sb3_dummy_vec_env_with_monitor():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("CrowdNav-CircleCrossing-v0", n_envs=2, seed=0, env_kwargs={"n_humans": 0})
    obs = venv.reset()
    assert obs.shape == (2, 83)
    for t in range(1, 101):
        obs, _rewards, done, infos = venv.step(np.array([STAY, STAY]))
        assert done.tolist() == [t == 100] * 2
    # Staying never ends an episode but the TimeLimit does: Monitor reports it.
    for info in infos:
        assert info["episode"]["l"] == 100
        assert info["TimeLimit.truncated"]
        assert info["episode_metrics"]["timeout"]
    venv.close()


# ------------------------------------------------------------------------- robot_visible
def _chase_actions(env) -> int:
    """The legal action whose end point is closest to the nearest person."""
    u = env.unwrapped
    pos, _, _ = u.world.tape.frames(np.array([u.step_count]))
    target = pos[0][np.argmin(np.linalg.norm(pos[0] - u.robot_position, axis=1))]
    cand = u.candidate_points()
    d = np.linalg.norm(cand - target, axis=1)
    d[~u.action_masks()] = np.inf
    return int(np.argmin(d))


def test_robot_visible_people_react_to_the_robot(make_env):
    vis = make_env("CrowdNav-CircleCrossing-v0", n_humans=5, robot_visible=True)
    inv = make_env("CrowdNav-CircleCrossing-v0", n_humans=5)
    vis.reset(seed=0, options={"scenario_seed": 4})
    inv.reset(seed=0, options={"scenario_seed": 4})
    actions = []
    for _ in range(100):
        a = _chase_actions(vis)
        actions.append(a)
        _, _, term_v, trunc_v, info_v = vis.step(a)
        _check_step_info(info_v)
        _, _, term_i, trunc_i, _ = inv.step(a)
        if term_v or trunc_v or term_i or trunc_i:
            break
    assert len(actions) >= 3
    tv, ti = vis.unwrapped.world.tape, inv.unwrapped.world.tape
    n = tv.length
    assert tv.recorded and n == len(actions) + 1
    ti.ensure(n - 1)
    pv, pi = tv.positions[:n], ti.positions[:n]
    np.testing.assert_array_equal(pv[0], pi[0])  # same scenario
    # walking into people changes their paths
    assert np.abs(pv - pi).max() > 0.05


def test_robot_invisible_crowd_ignores_the_robot(make_env):
    a = make_env("CrowdNav-CircleCrossing-v0", n_humans=5)
    b = make_env("CrowdNav-CircleCrossing-v0", n_humans=5)
    a.reset(seed=0, options={"scenario_seed": 4})
    b.reset(seed=0, options={"scenario_seed": 4})
    for _ in range(15):
        _, _, ta, _, _ = a.step(_chase_actions(a))
        _, _, tb, _, _ = b.step(STAY)
        if ta or tb:
            break
    a.unwrapped.world.tape.ensure(20)
    b.unwrapped.world.tape.ensure(20)
    np.testing.assert_array_equal(
        a.unwrapped.world.tape.positions[:21], b.unwrapped.world.tape.positions[:21]
    )


def test_robot_visible_episode_runs_to_the_end(make_env):
    env = make_env("CrowdNav-v0", robot_visible=True)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(100):
        legal = np.flatnonzero(env.unwrapped.action_masks())
        obs, _reward, terminated, truncated, info = env.step(int(rng.choice(legal)))
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            break
    assert "episode_metrics" in info
    assert rollout("CrowdNav-v0", 3, 40, robot_visible=True) == rollout(
        "CrowdNav-v0", 3, 40, robot_visible=True
    )


# ------------------------------------------------------------------------ dict observation
def test_dict_observation_mode(make_env):
    s = 24
    env = make_env("CrowdNav-v0", observation="dict", costmap_size=s, costmap_resolution=0.25)
    flat = make_env("CrowdNav-v0")
    obs, _ = env.reset(seed=3)
    fobs, _ = flat.reset(seed=3)
    assert isinstance(env.observation_space, gym.spaces.Dict)
    assert set(obs) == {"vector", "costmap"}
    assert obs["costmap"].shape == (5, s, s) and obs["costmap"].dtype == np.float32
    assert env.observation_space["costmap"].shape == (5, s, s)
    for _ in range(10):
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs["vector"], fobs)
        cm = obs["costmap"]
        for ch in (0, 1, 4):
            assert set(np.unique(cm[ch])) <= {0.0, 1.0}
        # the robot is in free space: the centre cells are not obstacles
        c = s // 2
        assert cm[0, c - 1 : c + 1, c - 1 : c + 1].sum() == 0
        np.testing.assert_array_equal(
            cm,
            env.unwrapped.world.costmap(
                env.unwrapped.robot_position[None], np.array([env.unwrapped.step_count])
            )[0],
        )
        obs, _, term, trunc, _ = env.step(16)
        fobs, *_ = flat.step(16)
        if term or trunc:
            break


@pytest.mark.parametrize("bad", [-1, 1.5, "7", True])
def test_invalid_scenario_seed_raises_value_error(make_env, bad):
    env = make_env("CrowdNav-v0")
    with pytest.raises(ValueError, match="scenario_seed"):
        env.reset(options={"scenario_seed": bad})
