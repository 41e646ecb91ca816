"""Demonstration datasets: generation (parallel, resumable, atomic), loading and its errors."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest

import crowdnav_env
from crowdnav_env.agents.demonstrators import (
    DEMONSTRATORS,
    Demonstrator,
    GoalSeekingDemonstrator,
    make_demonstrator,
    register_demonstrator,
)
from crowdnav_env.datasets import (
    DatasetExistsError,
    DatasetLockedError,
    GenerationInterrupted,
    dataset_info,
    episode_plans,
    episode_seed,
    generate_demonstrations,
    layout,
    list_demonstrations,
    load_demonstrations,
)
from seqgail_algo.cli.main import main

REPO_DEMOS = layout.DEMOS_DIR  # before the autouse fixture points it elsewhere
CIRCLE = "CrowdNav-CircleCrossing-v0"
REF_ID = "test/circle/goal-seeking-v0"
GEN = {"scenario": "circle_crossing", "episodes": 6, "policy": "goal-seeking", "progress": False}


@pytest.fixture(autouse=True)
def isolated_paths(tmp_path, monkeypatch):
    """Minari's path and the shipped demos/ folder both point into tmp_path."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    monkeypatch.setattr(layout, "DEMOS_DIR", tmp_path / "demos")
    return tmp_path


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """6 goal-seeking episodes on circle crossing, 2 worker processes (uninterrupted)."""
    root = tmp_path_factory.mktemp("reference")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        return generate_demonstrations(**GEN, workers=2, out=root, dataset_id=REF_ID)


def _contents(ds) -> list:
    """Everything of every episode but the measured (wall-clock) planning times."""
    meta = list(ds.storage.get_episode_metadata(range(ds.total_episodes)))
    out = []
    for ep, m in zip(ds.iterate_episodes(), meta, strict=True):
        infos = {k: v for k, v in ep.infos.items() if k != "planning_time"}
        m = {k: v for k, v in m.items() if k != "id"}
        out.append((ep.observations, ep.actions, ep.rewards, ep.terminations, ep.truncations))
        out.append((infos, m))
    return out


def _assert_same(a, b) -> None:
    ca, cb = _contents(a), _contents(b)
    assert len(ca) == len(cb)
    for x, y in zip(ca, cb, strict=True):
        if isinstance(x[0], dict):
            assert x[0].keys() == y[0].keys()
            for k in x[0]:
                np.testing.assert_array_equal(x[0][k], y[0][k], err_msg=k)
            assert repr(x[1]) == repr(y[1])
        else:
            for u, v in zip(x, y, strict=True):
                assert u.dtype == v.dtype
                np.testing.assert_array_equal(u, v)


def _stop_after_first_new_chunk(event: dict) -> None:
    if not event["reused"]:
        raise GenerationInterrupted("simulated interruption")


# ------------------------------------------------------------------ generated content
def test_generated_dataset_content(reference):
    env = gym.make(CIRCLE)
    ds = load_demonstrations(reference, env=env, verify="full")
    assert ds.total_episodes == 6 and ds.id == REF_ID
    n = env.action_space.n
    seeds = []
    for ep, m in zip(ds, ds.storage.get_episode_metadata(range(6)), strict=True):
        T = len(ep.actions)
        assert ep.observations.dtype == np.float32
        assert ep.observations.shape == (T + 1, *env.observation_space.shape)
        assert all(env.observation_space.contains(o) for o in ep.observations)
        assert ep.actions.dtype == np.int64 and ((ep.actions >= 0) & (ep.actions < n)).all()
        s = episode_seed(ep)
        seeds.append(s)
        assert (ep.infos["scenario_seed"] == s).all()
        assert m["seed"] == s and m["options"] == {"scenario_seed": s}
        assert m["scenario"] == "circle_crossing"
        # Episode ends: only the last step ends it, terminated on success/collision, else
        # truncated at the 100-step limit.
        assert not ep.terminations[:-1].any() and not ep.truncations[:-1].any()
        success, collision = ep.infos["is_success"][-1], ep.infos["collision"][-1]
        assert ep.terminations[-1] == (success or collision != 0)
        assert ep.truncations[-1] == (not ep.terminations[-1] and T == 100)
        metrics = json.loads(m["metrics"])
        assert metrics["steps"] == T and metrics["success"] == success
        # Plans: goal-seeking plans the straight segment robot -> goal at each observation.
        plans = episode_plans(ep)
        assert len(plans) == T + 1 and len(plans[-1]) == 0
        env.reset(options={"scenario_seed": s})
        goal = env.unwrapped.scenario.robot_goal
        for t, p in enumerate(plans[:-1]):
            assert p.shape == (2, 2)
            np.testing.assert_array_equal(p[0], ep.infos["robot_position"][t])
            np.testing.assert_array_equal(p[1], goal)
        assert (ep.infos["planning_time"][:-1] > 0).all() and ep.infos["planning_time"][-1] == 0
    assert seeds == list(range(6))
    assert all(s in crowdnav_env.SPLITS["train"] for s in seeds)

    meta = ds.storage.metadata
    assert meta["algorithm_name"] == "goal-seeking"
    assert ds.env_spec.id == CIRCLE and ds.env_spec.kwargs["n_humans"] == 5
    info = dataset_info(ds)
    assert info["demonstrator"]["metadata"] == {"avoid_people": True, "margin": 0.1}
    assert info["crowdnav_version"] == crowdnav_env.__version__
    assert "git_commit" in info and info["seed_split"] == "train"
    assert info["seeds"] == {"start": 0, "stop": 6}
    assert info["arguments"]["workers"] == 2 and info["env_config"]["n_headings"] == 16
    # Minari's own loader reads it too (a standard dataset).
    recovered = ds.recover_environment()
    assert recovered.observation_space == env.observation_space


def test_replaying_actions_reproduces_observations(reference):
    ds = load_demonstrations(reference)
    env = ds.recover_environment()
    for ep in ds:
        obs, _ = env.reset(options={"scenario_seed": episode_seed(ep)})
        replayed, rewards = [obs], []
        for a in ep.actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            replayed.append(obs)
            rewards.append(reward)
        np.testing.assert_array_equal(np.stack(replayed), ep.observations)
        np.testing.assert_array_equal(rewards, ep.rewards)
        assert (terminated, truncated) == (ep.terminations[-1], ep.truncations[-1])


# ------------------------------------------------------- interruption, resume, atomicity
def test_interrupted_run_resumes_and_matches_uninterrupted(reference, isolated_paths):
    with pytest.raises(GenerationInterrupted):
        generate_demonstrations(
            **GEN, workers=1, dataset_id=REF_ID, on_chunk=_stop_after_first_new_chunk
        )
    # A half-finished generation is not a dataset: not loadable, not listed.
    with pytest.raises(FileNotFoundError):
        load_demonstrations(REF_ID)
    assert list_demonstrations() == {}
    assert REF_ID not in minari.list_local_datasets()

    events: list[dict] = []
    path = generate_demonstrations(**GEN, workers=2, dataset_id=REF_ID, on_chunk=events.append)
    reused = sorted((e["start"], e["stop"]) for e in events if e["reused"])
    played = sorted((e["start"], e["stop"]) for e in events if not e["reused"])
    assert reused == [(0, 1)] and played == [(s, s + 1) for s in range(1, 6)]
    assert all(e["pid"] != os.getpid() for e in events if not e["reused"])  # in workers
    assert path == isolated_paths / "minari" / REF_ID
    assert not (isolated_paths / "minari" / layout.WORK_DIRNAME).exists()
    _assert_same(load_demonstrations(REF_ID), load_demonstrations(reference))


def test_different_configuration_refuses_to_mix():
    gen = {**GEN, "scenario": "room", "episodes": 3, "dataset_id": "test/room/mix-v0"}
    with pytest.raises(GenerationInterrupted):  # interrupting 2 workers stops both
        generate_demonstrations(**gen, workers=2, on_chunk=_stop_after_first_new_chunk)
    with pytest.raises(ValueError, match="different configuration"):
        generate_demonstrations(**{**gen, "n_humans": 3})
    ds = load_demonstrations(generate_demonstrations(**{**gen, "n_humans": 3}, overwrite=True))
    assert ds.total_episodes == 3 and ds.env_spec.kwargs["n_humans"] == 3


def test_failed_build_leaves_no_dataset_and_rerun_reuses_all(monkeypatch):
    real = minari.create_dataset_from_buffers

    def crash_midway(*args, **kwargs):
        real(*args, **kwargs)  # the hdf5 file is written ...
        raise RuntimeError("killed while writing")  # ... but the run dies before finishing

    monkeypatch.setattr(minari, "create_dataset_from_buffers", crash_midway)
    gen = {**GEN, "episodes": 2, "dataset_id": "test/circle/crash-v0"}
    with pytest.raises(RuntimeError, match="killed"):
        generate_demonstrations(**gen)
    with pytest.raises(FileNotFoundError):
        load_demonstrations("test/circle/crash-v0")
    assert list_demonstrations() == {}
    monkeypatch.setattr(minari, "create_dataset_from_buffers", real)
    events: list[dict] = []
    generate_demonstrations(**gen, on_chunk=events.append)
    assert len(events) == 2 and all(e["reused"] for e in events)
    assert load_demonstrations("test/circle/crash-v0").total_episodes == 2


def test_existing_id_is_refused_unless_overwrite():
    gen = {**GEN, "episodes": 2, "dataset_id": "test/circle/exists-v0"}
    generate_demonstrations(**gen)
    with pytest.raises(DatasetExistsError, match="already exists"):
        generate_demonstrations(**gen)
    assert issubclass(DatasetExistsError, ValueError)
    generate_demonstrations(**{**gen, "episodes": 3}, overwrite=True)
    assert load_demonstrations("test/circle/exists-v0").total_episodes == 3


@pytest.mark.parametrize(
    "seed_start, episodes",
    [
        (crowdnav_env.SPLITS["validation"].start, 2),
        (crowdnav_env.SPLITS["test"].start, 2),
        (crowdnav_env.SPLITS["train"].stop - 1, 2),
        (-1, 2),
    ],
)
def test_only_training_seeds(seed_start, episodes, isolated_paths):
    with pytest.raises(ValueError, match="training split"):
        generate_demonstrations(**{**GEN, "episodes": episodes}, seed_start=seed_start)
    assert not (isolated_paths / "minari" / layout.WORK_DIRNAME).exists()


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown demonstrator"):
        generate_demonstrations(**{**GEN, "policy": "nope"})
    with pytest.raises(ValueError, match="malformed dataset id"):
        generate_demonstrations(**GEN, dataset_id="no version")
    with pytest.raises(ValueError, match="unknown scenario"):
        generate_demonstrations(**{**GEN, "scenario": "moon"})


# ---------------------------------------------------------------------------- loading
def test_ids_are_found_in_demos_first(isolated_paths):
    assert Path(crowdnav_env.__file__).resolve().parent / "demos" == REPO_DEMOS
    gen = {**GEN, "episodes": 1, "dataset_id": "crowdnav/circle_crossing/goal-seeking-v0"}
    generate_demonstrations(**gen, out=isolated_paths / "demos")  # "shipped"
    # Generation refuses a second dataset of that id; one made before it did (a copy here):
    made = generate_demonstrations(**{**gen, "episodes": 2, "dataset_id": "old/c/gs-v0"})
    path = isolated_paths / "minari" / "crowdnav/circle_crossing/goal-seeking-v0"
    shutil.copytree(made, path)
    assert load_demonstrations("crowdnav/circle_crossing/goal-seeking-v0").total_episodes == 1
    listed = list_demonstrations()
    entry = listed["crowdnav/circle_crossing/goal-seeking-v0"]
    assert entry["episodes"] == 1 and entry["root"] == str(isolated_paths / "demos")
    assert [(h["path"], h["episodes"]) for h in entry["hidden"]] == [(str(path), 2)]
    # A path (str or Path) opens that dataset.
    assert load_demonstrations(str(path)).total_episodes == 2
    assert load_demonstrations(path / "data" / "main_data.hdf5").total_episodes == 2


def test_missing_id_lists_where_it_looked(reference, isolated_paths):
    shutil.copytree(reference, isolated_paths / "demos" / REF_ID)
    with pytest.raises(FileNotFoundError) as e:
        load_demonstrations("crowdnav/room/nothing-v0")
    msg = str(e.value)
    assert "crowdnav/room/nothing-v0" in msg and REF_ID in msg
    assert str(isolated_paths / "demos") in msg and str(isolated_paths / "minari") in msg
    with pytest.raises(FileNotFoundError, match="no Minari dataset"):
        load_demonstrations(isolated_paths)  # an existing folder that is not a dataset
    with pytest.raises(FileNotFoundError):
        load_demonstrations(isolated_paths / "nowhere")


@pytest.mark.parametrize("damage", ["truncate", "scramble", "metadata", "no-hdf5"])
def test_corrupt_dataset_is_a_clear_value_error(reference, tmp_path, damage):
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    h5 = copy / "data" / "main_data.hdf5"
    raw = h5.read_bytes()
    if damage == "truncate":
        h5.write_bytes(raw[: len(raw) // 2])
    elif damage == "scramble":
        rng = np.random.default_rng(0)
        h5.write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes() + raw[4096:])
    elif damage == "metadata":
        (copy / "data" / "metadata.json").write_text('{"total_episodes": 6, ')
    else:
        h5.unlink()
    with pytest.raises(ValueError, match=r"corrupt|unreadable"):
        load_demonstrations(copy)


def test_space_mismatch_is_a_value_error(reference):
    with pytest.raises(ValueError, match="observation space"):
        load_demonstrations(reference, env=gym.make(CIRCLE, n_headings=8))
    other_actions = gym.make(CIRCLE)
    other_actions.action_space = gym.spaces.Discrete(20)  # same observations, other actions
    with pytest.raises(ValueError, match="action space is Discrete"):
        load_demonstrations(reference, env=other_actions)
    load_demonstrations(reference, env=gym.make(CIRCLE))  # the matching env is fine


# ------------------------------------------------------------------- demonstrators, CLI
def test_demonstrator_registry():
    demo = make_demonstrator("goal-seeking", margin=0.2)
    assert isinstance(demo, Demonstrator) and demo.metadata["margin"] == 0.2
    with pytest.raises(ValueError, match="already registered"):
        register_demonstrator("goal-seeking", lambda: None)
    register_demonstrator("lazy-goal", "crowdnav_env.agents.demonstrators:GoalSeekingDemonstrator")
    try:
        assert isinstance(make_demonstrator("lazy-goal"), GoalSeekingDemonstrator)
    finally:
        del DEMONSTRATORS["lazy-goal"]


def test_cli_generate_and_list(capsys, isolated_paths):
    argv = ["demos", "generate", "--scenario", "room", "--episodes", "3", "--policy"]
    argv += ["goal-seeking", "--id", "cli/room/gs-v0", "--no-progress"]
    assert main(argv) == 0
    assert "wrote cli/room/gs-v0: 3 episodes" in capsys.readouterr().out
    info = dataset_info(load_demonstrations("cli/room/gs-v0"))
    assert info["command"].startswith("crowdnav demos generate --scenario room --episodes 3")
    assert main(argv) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["demos", "list"]) == 0
    out = capsys.readouterr().out
    assert "cli/room/gs-v0" in out and "3 episodes" in out
    test_seeds = ["demos", "generate", "--episodes", "2", "--seed-start", "2000000"]
    assert main([*test_seeds, "--policy", "goal-seeking", "--no-progress"]) == 2
    assert "training split" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["demos", "generate", "--help"])
    assert e.value.code == 0
    help_text = capsys.readouterr().out
    for flag in ("--scenario", "--episodes", "--workers", "--out", "--id", "--policy"):
        assert flag in help_text
    for flag in ("--n-humans", "--seed-start", "--overwrite"):
        assert flag in help_text


def test_a_running_generation_locks_its_id(isolated_paths, capsys):
    """An OS lock: a live holder is a one-line CLI error; a leftover lock file, whatever it
    holds (nothing, a stale pid, the pid of another live program), never blocks."""
    gen = {**GEN, "episodes": 1, "dataset_id": "test/circle/locked-v0"}
    work = isolated_paths / "minari" / layout.WORK_DIRNAME
    work.mkdir(parents=True)
    lock = work / "test__circle__locked-v0.lock"
    lock.write_text("4242")
    with open(lock) as held:  # a live generation holds the lock
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(DatasetLockedError, match=r"another generation \(pid 4242\)"):
            generate_demonstrations(**gen)
        argv = ["demos", "generate", "--scenario", "circle_crossing", "--episodes", "1"]
        argv += ["--policy", "goal-seeking", "--id", "test/circle/locked-v0", "--no-progress"]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("crowdnav: error: another generation") and err.count("\n") == 1
    for leftover in ("", "999999999", str(os.getppid())):  # empty, stale, another program
        lock.parent.mkdir(parents=True, exist_ok=True)
        lock.write_text(leftover)
        generate_demonstrations(**gen, overwrite=True)
        assert not lock.exists()


# ------------------------------------------------------------- chunks hold no pickle
class _Payload:
    """Unpickling it creates ``marker`` (what a planted file could do instead)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return Path.touch, (self.marker,)


def test_chunks_round_trip_as_plain_arrays(tmp_path):
    from crowdnav_env.agents.demonstrators import get_demonstrator_factory
    from crowdnav_env.datasets.recording import record_episode
    from crowdnav_env.datasets.work import _load_chunk, _save_chunk

    flat = record_episode(gym.make(CIRCLE), get_demonstrator_factory("goal-seeking")(), 3)
    dict_obs = {"vector": np.ones((3, 4), np.float32), "costmap": np.zeros((3, 2, 5, 5), np.uint8)}
    for episode in (flat, {**flat, "observations": dict_obs, "options": None}):
        chunk = {"config_hash": "h", "start": 3, "stop": 4, "episodes": [episode]}
        _save_chunk(tmp_path / "c.npz", chunk)
        back = _load_chunk(tmp_path / "c.npz")
        assert back.keys() == chunk.keys() and back["episodes"][0].keys() == episode.keys()
        _assert_same_tree(back["episodes"][0], episode)


def _assert_same_tree(a, b) -> None:
    if isinstance(b, dict):
        assert a.keys() == b.keys()
        for k in b:
            _assert_same_tree(a[k], b[k])
    elif isinstance(b, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b and type(a) is type(np.asarray(b).item() if np.ndim(b) == 0 else b)


def test_a_planted_chunk_never_runs_code(tmp_path, capsys):
    """A pickle planted as a chunk (the old format) or an npz holding a pickled array is never
    unpickled: the next ``demos generate --out OUT`` plays those seeds again."""
    import pickle

    out = tmp_path / "OUT"
    gen = {**GEN, "episodes": 3, "dataset_id": "test/circle/planted-v0", "out": out}
    with pytest.raises(GenerationInterrupted):
        generate_demonstrations(**gen, workers=1, on_chunk=_stop_after_first_new_chunk)
    work = out / layout.WORK_DIRNAME / "test__circle__planted-v0"
    assert (work / "chunk_0000000_0000001.npz").exists()
    marker = tmp_path / "marker"
    (work / "chunk_0000001_0000002.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with open(work / "chunk_0000002_0000003.npz", "wb") as f:
        np.savez(f, layout=np.array([_Payload(marker)], dtype=object), allow_pickle=True)
    argv = ["demos", "generate", "--scenario", "circle_crossing", "--episodes", "3"]
    argv += ["--policy", "goal-seeking", "--id", "test/circle/planted-v0", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 2  # the npz is refused and deleted
    err = capsys.readouterr().err
    assert err.startswith("crowdnav: error: unreadable chunk") and err.count("\n") == 1
    assert not marker.exists()
    assert main([*argv, "--no-progress"]) == 0  # the rerun plays the two seeds again
    assert not marker.exists()
    assert load_demonstrations(out / "test/circle/planted-v0").total_episodes == 3


def test_a_compressed_chunk_is_refused_unread(tmp_path):
    """A chunk expands to no more than its file: a planted deflated npz (1 GB of zeros in about
    1 MB) is refused before anything is decompressed, and deleted."""
    import tracemalloc

    from crowdnav_env.datasets.work import _read_chunks

    path = tmp_path / "chunk_0000000_0000001.npz"
    zeros = bytes(2**24)
    with (
        zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive,
        archive.open("a0.npy", "w", force_zip64=True) as f,
    ):
        for _ in range(64):
            f.write(zeros)
    assert path.stat().st_size < 2**21
    tracemalloc.start()
    with pytest.raises(ValueError, match="is compressed"):
        _read_chunks(tmp_path, [(0, 1)], "any")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2**24 and not path.exists()


def test_a_generated_dataset_has_an_author_and_reference_scores(tmp_path):
    """``minari.get_normalized_score`` works on a generated dataset: 0 at the random policy's
    mean return, 1 at the demonstrator's (its episodes' mean return)."""
    import minari

    from crowdnav_env.datasets.build import AUTHOR
    from crowdnav_env.datasets.scores import RANDOM_EPISODES

    gen = {**GEN, "episodes": 2, "n_humans": 2}
    path = generate_demonstrations(**gen, out=tmp_path, dataset_id="tiny/scores-v0")
    dataset = load_demonstrations(path)
    meta = dataset.storage.metadata
    assert meta["author"] == {AUTHOR} and meta["num_episodes_average_score"] == 2
    returns = [float(np.sum(e.rewards)) for e in dataset.iterate_episodes()]
    assert meta["ref_max_score"] == pytest.approx(np.mean(returns))
    assert meta["ref_min_score"] != meta["ref_max_score"] and RANDOM_EPISODES >= 2
    scores = minari.get_normalized_score(dataset, np.array([meta["ref_min_score"], *returns]))
    assert scores[0] == pytest.approx(0.0) and np.mean(scores[1:]) == pytest.approx(1.0)
