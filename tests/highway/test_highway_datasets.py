"""Demonstration datasets of a non-CrowdNav env: highway-env's ``highway-fast-v0`` played by
the IDM expert through ``generate_demonstrations`` (real highway-env, real Minari files;
skipped without the ``highway`` extra)."""

from __future__ import annotations

import json

import gymnasium as gym
import h5py
import numpy as np
import pytest

pytest.importorskip("highway_env")

from crowdnav_env.datasets import (
    DatasetIntegrityError,
    dataset_info,
    episode_seed,
    generate_demonstrations,
    load_demonstrations,
)
from crowdnav_highway import IDMExpert
from seqgail_algo.common.demonstrations import load_episodes

ENV = "highway-fast-v0"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("highway-demos")
    path = generate_demonstrations(
        env_id=ENV, policy="highway-idm", episodes=3, seed_start=7, out=out, progress=False
    )
    return out, path


def test_generic_dataset_records_the_env_and_its_episodes(dataset):
    out, path = dataset
    assert path == out / "highway-fast" / "highway-idm-v0"
    env = gym.make(ENV)
    data = load_demonstrations(path, env=env, verify="full")
    info = dataset_info(data)
    assert info["domain"] == "gymnasium" and info["env_id"] == ENV
    assert info["env_spec"]["id"] == ENV and info["scenario"] is None
    assert info["seeds"] == {"start": 7, "stop": 10}
    assert info["demonstrator"]["factory"] == "crowdnav_highway.expert:IDMExpert"
    assert "env_config" not in info and "plan_storage" not in info
    assert data.total_episodes == 3
    expert = IDMExpert()
    for ep, seed in zip(data.iterate_episodes(), (7, 8, 9), strict=True):
        assert episode_seed(ep) == seed
        assert ep.observations.shape == (len(ep.actions) + 1, 5, 5)
        assert {"seed", "planning_time", "speed", "crashed"} <= set(ep.infos)
        # The recorded episode is the expert's drive from that reset seed, step for step.
        obs, _ = env.reset(seed=seed)
        expert.reset(env)
        np.testing.assert_array_equal(ep.observations[0], obs)
        for t, a in enumerate(ep.actions):
            assert expert.act(env, obs) == a
            obs, reward, *_ = env.step(int(a))
            np.testing.assert_array_equal(ep.observations[t + 1], obs)
            assert ep.rewards[t] == pytest.approx(reward)
    metrics = json.loads(data.storage.get_episode_metadata([0])[0]["metrics"])
    assert metrics["length"] == len(next(data.iterate_episodes([0])).actions)


def test_learners_read_the_dataset_flattened_with_its_reset_seeds(dataset):
    _, path = dataset
    episodes = load_episodes(path, env=gym.make(ENV))
    assert [e.seed for e in episodes] == [7, 8, 9]
    assert all(e.observations.shape[1] == 25 and e.positions is None for e in episodes)


def test_loading_checks_the_env(dataset):
    _, path = dataset
    with pytest.raises(ValueError, match="observation space"):
        load_demonstrations(path, env=gym.make("CrowdNav-v0"))
    meta_file = path / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    broken = json.loads(meta_file.read_text())
    del broken["env_spec"]  # Minari's record of the env
    meta_file.write_text(json.dumps(broken))
    try:
        with pytest.raises(DatasetIntegrityError, match="records no env"):
            load_demonstrations(path)
    finally:
        meta_file.write_text(json.dumps(meta))
    load_demonstrations(path)


def test_generic_requests_are_checked(tmp_path):
    def generate(**kwargs):
        args = dict(env_id=ENV, policy="highway-idm", episodes=1, out=tmp_path, progress=False)
        return generate_demonstrations(**{**args, **kwargs})

    with pytest.raises(ValueError, match="scenario and n_humans are CrowdNav's"):
        generate(scenario="room")
    with pytest.raises(ValueError, match="scenario and n_humans are CrowdNav's"):
        generate(n_humans=3)
    with pytest.raises(ValueError, match="choose the demonstrator"):
        generate(policy=None)
    with pytest.raises(ValueError, match="unknown env id 'NoSuchEnv-v0'"):
        generate(env_id="NoSuchEnv-v0")
    with pytest.raises(ValueError, match="bad env_options for highway-fast-v0"):
        generate(env_options={"no_such_option": 1})
    with pytest.raises(ValueError, match="leave the training split"):
        generate(seed_start=2_000_000)
    # A CrowdNav id is its scenario family and people, which must agree with it.
    with pytest.raises(ValueError, match="CrowdNav-Corridor-v0 is n_humans=10, not 3"):
        generate(env_id="CrowdNav-Corridor-v0", policy="goal-seeking", n_humans=3)
    assert not any(tmp_path.iterdir())  # nothing written


def test_generic_generation_resumes_its_chunks(tmp_path):
    """An interrupted generation keeps its finished chunks and resumes from them."""
    seen: list[dict] = []

    def stop_after_first(chunk: dict) -> None:
        seen.append(chunk)
        if len(seen) == 1:
            raise KeyboardInterrupt

    args = dict(env_id=ENV, policy="highway-idm", episodes=2, chunk_size=1, out=tmp_path)
    with pytest.raises(KeyboardInterrupt):
        generate_demonstrations(**args, progress=False, on_chunk=stop_after_first)
    path = generate_demonstrations(**args, progress=False, on_chunk=seen.append)
    assert [c["reused"] for c in seen[1:]] == [True, False]
    assert load_demonstrations(path).total_episodes == 2


def _hdf5_contents(path) -> dict[str, object]:
    """Every array of a dataset's hdf5 file (by name) and every attribute, but the measured
    (wall-clock) planning times."""
    out: dict[str, object] = {}

    def visit(name: str, obj) -> None:
        out.update({f"{name}@{k}": v for k, v in obj.attrs.items()})
        if isinstance(obj, h5py.Dataset) and not name.endswith("infos/planning_time"):
            out[name] = obj[()]

    with h5py.File(path / "data" / "main_data.hdf5", "r") as f:
        f.visititems(visit)
    return out


def test_two_identical_runs_write_identical_files(tmp_path):
    """highway-env's reset info ``action`` is an unseeded sample: it is not recorded."""
    args = dict(env_id=ENV, policy="highway-idm", episodes=4, progress=False)
    args["env_options"] = {"config": {"duration": 5}}
    a, b = (_hdf5_contents(generate_demonstrations(**args, out=tmp_path / r)) for r in "ab")
    assert a.keys() == b.keys() and "episode_3/infos/speed" in a
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert not any(k.endswith("infos/action") for k in a)
