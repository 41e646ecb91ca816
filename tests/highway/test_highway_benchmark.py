"""The benchmark's ``highway`` set end to end at a tiny budget: the IDM expert's
demonstrations generated into the cache, every learner that applies (BC, BC-LSTM, SeqGAIL on
env copies, GAIL, PPO) trained through its normal constructor in real highway-env, evaluated
on test seeds, reported and saved (skipped without the ``highway`` extra)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("highway_env")

from seqgail_algo.benchmark import BenchmarkConfig, Budget, run_benchmark
from seqgail_algo.benchmark.data import CACHE_VARIABLE, demo_episodes
from seqgail_algo.benchmark.highway import play_highway, summarize_highway
from seqgail_algo.benchmark.jobs import Job, plan_jobs, read_metrics
from seqgail_algo.benchmark.methods import GENERIC_METHODS, load_model
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS

TINY = Budget(
    demo_episodes=3,
    seqgail_timesteps=20,
    gail_timesteps=64,
    ppo_timesteps=64,
    n_envs=2,
    settings={
        "bc": {"n_epochs": 2},
        "gail": {"bc_warm_start_epochs": 1},
        "seqgail": {"pretrain_epochs": 2, "n_rollouts": 1, "batch_size": 2},
    },
)


def test_the_highway_set_is_optional_and_runs_the_generic_methods_only():
    from seqgail_algo.benchmark.methods import get_methods

    assert "highway" not in DEFAULT_SETS
    assert BenchmarkConfig.from_preset("quick", workers=1).sets == DEFAULT_SETS
    jobs = plan_jobs(get_methods(None, False), [TEST_SETS["highway"]], [0, 1])
    assert {j.method for j in jobs} == set(GENERIC_METHODS)
    assert Job("ppo", "highway", 0).needs() == []  # no reference paths to wait for
    assert Job("seqgail", "highway", 0).needs() == [Job("bc-lstm", "highway", 0)]
    assert demo_episodes(TEST_SETS["highway"], Budget()) == 200  # nothing shipped


def test_agreement_is_one_for_the_expert_and_counts_steps():
    from crowdnav_highway import IDMExpert

    env = gym.make("highway-fast-v0")
    seeds = [1_000_000, 1_000_001]  # validation seeds
    rows = play_highway(env, IDMExpert(env), seeds)
    assert [r["agreement"] for r in rows] == [1.0, 1.0]

    class Idle:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.array(1), state

    idle = play_highway(env, Idle(), seeds)
    assert all(0.0 <= r["agreement"] < 1.0 and r["lane_changes"] == 0 for r in idle)
    s = summarize_highway(idle)
    steps = sum(r["steps"] for r in idle)
    assert s["agreement"] == pytest.approx(sum(r["agreement"] * r["steps"] for r in idle) / steps)
    assert s["crash_rate"] == np.mean([r["crashed"] for r in idle])


def test_tiny_highway_benchmark_trains_every_learner(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "cache"))
    out = tmp_path / "bench"
    config = BenchmarkConfig.from_preset(
        "quick",
        sets=["highway"],
        seeds=[0],
        episodes=2,
        budget=TINY,
        out=out,
        workers=1,
        progress=False,
    )
    outcome = run_benchmark(config)
    assert not outcome.run.failed, outcome.run.failed
    assert {j.method for j in outcome.jobs} == set(GENERIC_METHODS)
    assert (tmp_path / "cache" / "highway-fast" / "highway-idm-n3-v0" / "data").is_dir()
    report = (out / "report.md").read_text()
    assert "agreement with the expert" in report and "| seqgail | 1 |" in report
    assert (out / "figures" / "highway.png").is_file()
    env = gym.make("highway-fast-v0")
    for method in GENERIC_METHODS:
        job = Job(method, "highway", None if method == "expert" else 0)
        rows = read_metrics(job, out)["rows"]
        assert [r["seed"] for r in rows] == [2_000_000, 2_000_001]  # test seeds
        assert all(0.0 <= r["agreement"] <= 1.0 and r["steps"] >= 1 for r in rows)
        if method == "expert":
            continue
        model, info = load_model(job.model_path(out), env)
        assert info.env_id == "highway-fast-v0" and info.env_kwargs == {}
        action, _ = model.predict(env.reset(seed=3)[0], deterministic=True)
        assert 0 <= int(action) < 5
    seqgail = read_metrics(Job("seqgail", "highway", 0), out)["summary"]["model"]
    assert seqgail["mc_steps"] > 0  # Monte-Carlo completions on env copies ran


def test_an_explicit_seqgail_lambda_is_not_replaced_off_crowdnav():
    """Off CrowdNav lambda_ defaults to 1; a budget's seqgail.lambda_ is kept (SeqGAIL's
    engine then names the problem) instead of being silently replaced."""
    from seqgail_algo.benchmark.methods import seqgail_arguments

    budget = Budget(settings={"seqgail": {"lambda_": 0.5}})
    assert seqgail_arguments(False, {}) == {"lambda_": 1.0}
    assert seqgail_arguments(False, budget.learner_settings("seqgail")) == {"lambda_": 0.5}
    assert seqgail_arguments(True, {}) == {}
