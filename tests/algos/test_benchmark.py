"""``crowdnav benchmark``: a tiny run's files, resuming, determinism, bad flags."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import pytest

from seqgail_algo.benchmark import PRESETS, Budget, parse_budget
from seqgail_algo.benchmark.jobs import Job, plan_jobs
from seqgail_algo.benchmark.methods import (
    METHODS,
    SEQGAIL_ABLATIONS,
    TRAINERS,
    TrainContext,
    get_methods,
    is_ablation,
    train_model,
    training_world,
)
from seqgail_algo.benchmark.run import BenchmarkConfig
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS
from seqgail_algo.cli.main import main

#: Cheap methods: a reference, a fixed rule, SeqGAIL (whose BC-LSTM pre-training is trained
#: on the way, not being selected) with a tiny budget, and SeqGAIL as a small planner.
TINY = [
    "--methods",
    "straight,seqgail,seqgail+plan",
    "--sets",
    "room",
    "--episodes",
    "2",
    "--no-progress",
    "--budget",
    "seqgail.pretrain_epochs=1",
    "--budget",
    "seqgail_timesteps=40",
    "--budget",
    "seqgail.batch_size=4",
    "--budget",
    "seqgail.n_rollouts=2",
    "--budget",
    "planner.n_candidates=4",
    "--budget",
    "planner.plan_horizon=8",
]


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def _without_wall(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[Path, str]:
    """The tiny benchmark in two worker processes, and its printed output."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("bench") / "a"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["benchmark", *TINY, "--workers", "2", "--out", str(out)])
    assert code == 0, buf.getvalue()
    return out, buf.getvalue()


def test_tiny_run_writes_report_csv_models_and_figures(tiny_run):
    out, printed = tiny_run
    report = (out / "report.md").read_text()
    assert "Set-2 cluttered room" in report
    for method in ("expert", "straight", "seqgail", "seqgail+plan"):
        assert f"| {method} |" in report
        assert f"| {method} |" in printed
    assert "seqgail_timesteps=40" in report  # the budgets table
    assert "cpu_count" in report
    assert "## The planner" in report and "| seqgail+plan | room |" in report
    rows = _rows(out)
    assert sorted({r["method"] for r in rows}) == ["expert", "seqgail", "seqgail+plan", "straight"]
    assert len(rows) == 4 * 2
    assert {r["test_seed"] for r in rows} == {"2000000", "2000001"}
    expert = [r for r in rows if r["method"] == "expert"]
    assert all(float(r["distance_metric"]) == 0.0 for r in expert)
    job = out / "jobs" / "room" / "seqgail" / "seed0"
    info = json.loads((job / "model.json").read_text())
    assert info["kind"] == "seqgail" and info["env_steps"] >= 40
    assert info["extra"]["init"].endswith("bc-lstm/seed0/model.zip")
    assert (out / "jobs" / "room" / "bc-lstm" / "seed0" / "model.zip").is_file()
    assert (job / "progress.csv").is_file()
    for name in ("distance_and_fc_error", "distance_vs_expert_length", "paths_room"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000
    assert (out / "figures" / "learning_curves.png").is_file()


def test_rerun_skips_finished_jobs(tiny_run, capsys):
    out, _ = tiny_run
    metrics = sorted((out / "jobs").rglob("metrics.json"))
    models = sorted((out / "jobs").rglob("model.zip"))
    before = {p: p.stat().st_mtime_ns for p in metrics + models}
    assert main(["benchmark", *TINY, "--workers", "1", "--out", str(out)]) == 0
    assert "0 jobs run, 4 already finished" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in metrics + models} == before


def test_same_seeds_give_the_same_metrics(tiny_run, tmp_path, capsys):
    out, _ = tiny_run
    again = tmp_path / "b"
    assert main(["benchmark", *TINY, "--workers", "1", "--out", str(again)]) == 0
    assert "4 jobs run" in capsys.readouterr().out
    assert _without_wall(_rows(again)) == _without_wall(_rows(out))


def test_another_budget_in_the_same_folder_is_refused(tiny_run, capsys):
    out, _ = tiny_run
    argv = ["benchmark", *TINY, "--budget", "seqgail_timesteps=80", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "crowdnav: error:" in err and "another budget" in err and "--overwrite" in err


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--methods", "sqgail"], "unknown method(s) ['sqgail']"),
        (["--sets", "mall"], "unknown test set 'mall'"),
        (["--budget", "gail_steps=5"], "unknown budget key(s) ['gail_steps']"),
        (["--budget", "gail_timesteps"], "--budget takes KEY=VALUE"),
        (["--budget", "gail_timesteps=lots"], "is not a number"),
        (["--budget", "bc.n_epochs=0"], "n_epochs must be an int >= 1"),
        (["--budget", "bc_epochs=3"], "(bc_epochs is now bc.n_epochs)"),
        (["--episodes", "0"], "episodes must be an int in 1.."),
        (["--workers", "0"], "workers must be an int >= 1"),
        (["--seeds", "-1"], "seeds must be ints >= 0"),
        (["--seeds", "1", "1"], "seeds must be distinct"),
        (["--preset", "huge"], "unknown preset 'huge'"),
    ],
)
def test_bad_flags_give_clear_errors(flags, message, tmp_path, capsys):
    assert main(["benchmark", *flags, "--no-progress", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("crowdnav: error:") and message in err, err
    assert not (tmp_path / "report.md").exists()


def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        main(["benchmark", "--help"])
    text = capsys.readouterr().out
    for flag in ("--preset", "--methods", "--sets", "--seeds", "--episodes", "--budget"):
        assert flag in text
    for flag in ("--workers", "--out", "--overwrite", "--no-figures", "--list"):
        assert flag in text


def test_jobs_need_the_expert_and_their_base_model():
    jobs = plan_jobs([METHODS["seqgail"], METHODS["fcn-rrtstar"]], [TEST_SETS["room"]], [0, 1])
    assert Job("expert", "room") in jobs and len(jobs) == 5
    assert Job("seqgail", "room", 1).needs() == [Job("expert", "room"), Job("bc-lstm", "room", 1)]
    assert Job("fcn-rrtstar", "room", 0).needs()[1] == Job("fcn", "room", 0)
    assert set(METHODS["fcn-rrtstar"].budget_keys()) >= {"fcn.*", "fcn_bias"}


def test_ablation_rows_continue_from_bc_lstm_with_their_setting(tmp_path):
    budget = Budget(
        seqgail_timesteps=20,
        settings={"seqgail": {"pretrain_epochs": 1, "batch_size": 2, "n_rollouts": 1}},
    )
    ctx = TrainContext("CrowdNav-v0", {}, "crowdnav/room/rrtstar-v0", 0, budget)
    base = tmp_path / "bc-lstm" / "model.zip"
    train_model(TRAINERS["bc-lstm"], ctx, base)
    for kind, (_, settings) in SEQGAIL_ABLATIONS.items():
        path = tmp_path / kind / "model.zip"
        model, info = train_model(TRAINERS[kind], dataclasses.replace(ctx, init=base), path)
        assert info.kind == kind and model.num_timesteps >= 20
        assert all(getattr(model, k) == v for k, v in settings.items()), kind
        assert METHODS[kind].needs == "bc-lstm" and f"{kind}+shield" in METHODS
    plain = METHODS["seqgail"].budget_keys()
    assert all(METHODS[k].budget_keys() == plain for k in SEQGAIL_ABLATIONS)


def test_ablation_rows_run_only_when_named_or_in_a_preset_that_has_them(monkeypatch):
    quick = BenchmarkConfig.from_preset("quick", workers=1).methods
    assert not [m for m in quick if is_ablation(m)] and "seqgail+shield" in quick
    named = BenchmarkConfig.from_preset("quick", methods=["seqgail-no-mc"], workers=1).methods
    assert named == ("seqgail-no-mc",)
    monkeypatch.setitem(PRESETS, "with-scope", {**PRESETS["full"], "leave_out": ()})
    every = BenchmarkConfig.from_preset("with-scope", workers=1).methods
    assert set(every) == set(METHODS)


def test_full_preset_leaves_out_its_rows_unless_named():
    full = set(BenchmarkConfig.from_preset("full", workers=1).methods)
    gone = {"dagger", "dagger+shield", "ppo", "ppo+shield", "fcn+shield", "bc-lstm+plan"}
    gone |= {f"{k}{s}" for k in SEQGAIL_ABLATIONS for s in ("", "+shield")}
    gone |= {f"{b}+plan-{s}" for b in ("bc-lstm", "seqgail") for s in ("critic", "irl", "both")}
    assert not full & gone and full | gone == set(METHODS)
    assert {"maskable-ppo+shield", "fcn", "fcn-rrtstar", "bc-lstm+plan-rrt", "seqgail+plan"} <= full
    named = BenchmarkConfig.from_preset("full", methods=["dagger", "ppo+shield"], workers=1)
    assert named.methods == ("dagger", "ppo+shield")


def test_full_preset_runs_the_ablation_rows_on_fewer_sets_and_seeds():
    methods = ["seqgail", "seqgail-no-mc", "seqgail+plan-critic"]
    config = BenchmarkConfig.from_preset("full", workers=1)
    jobs = plan_jobs(
        get_methods(methods),
        [TEST_SETS[n] for n in config.sets],
        config.seeds,
        config.ablation_sets,
        config.ablation_seeds,
    )
    ablation_jobs = {(j.set, j.seed) for j in jobs if is_ablation(j.method)}
    assert ablation_jobs == {("room", 0)}
    seqgail_jobs = {(j.set, j.seed) for j in jobs if j.method == "seqgail"}
    assert seqgail_jobs == {(s, k) for s in DEFAULT_SETS for k in (0, 1, 2)}
    # Named methods get the named sets and seeds, not the preset's ablation scope.
    named = BenchmarkConfig.from_preset("full", methods=["seqgail-no-mc"], workers=1)
    assert named.ablation_sets is None and named.ablation_seeds is None
    with pytest.raises(ValueError, match="unknown test set"):
        BenchmarkConfig.from_preset("full", workers=1, ablation_sets=("moon",))


def test_budget_validation():
    b = parse_budget(["gail_timesteps=1_000", "fcn.max_episodes=none", "fcn_bias=0.2"], Budget())
    assert (b.gail_timesteps, b.learner_settings("fcn")["max_episodes"], b.fcn_bias) == (
        1000,
        None,
        0.2,
    )
    with pytest.raises(ValueError, match="valid: "):
        Budget().replace(ppo_steps=3)
    with pytest.raises(ValueError, match="fcn_bias must be in"):
        Budget(fcn_bias=2.0)


def test_training_world_is_the_datasets_and_must_match_the_set():
    env_id, kwargs = training_world("crowdnav/dense_crossing/rrtstar-v0", None)
    assert env_id == "CrowdNav-CircleCrossing-v0"
    assert kwargs == {"scenario": "circle_crossing", "n_humans": 20}
    assert training_world(TEST_SETS["dense"].demos, TEST_SETS["dense"].env_id)[1] == kwargs
    with pytest.raises(ValueError, match="was recorded in"):
        training_world("crowdnav/room/rrtstar-v0", "CrowdNav-Corridor-v0")
    with pytest.raises(ValueError, match="unknown env id"):
        training_world(None, "CrowdNav-v9")


def test_length_table_compares_the_shortest_and_longest_quarters():
    from seqgail_algo.benchmark.jobs import Job
    from seqgail_algo.benchmark.report import JobResult, length_table

    def rows(metric):
        return [
            {"seed": s, "expert_path_length": float(s), "distance_metric": metric(s)}
            for s in range(1, 9)
        ]

    results = [
        JobResult(Job("expert", "room"), rows(lambda s: 0.0), {}),
        JobResult(Job("bc", "room", 0), rows(lambda s: 0.1 * s), {}),
        JobResult(Job("bc", "room", 1), rows(lambda s: 0.1 * s), {}),
        JobResult(Job("bc", "open", 0), rows(lambda s: 9.0), {}),
    ]
    table = length_table(results, "room")
    # quartiles of lengths 1..8: 2.75 and 6.25; shortest {1, 2}, longest {7, 8}
    assert "| bc | 0.15 | 0.75 | 5.00 |" in table
    assert "expert |" not in table and "9.00" not in table
    assert length_table(results[:1][:0], "room") == ""


def test_the_benchmark_generates_and_reuses_its_demonstration_cache(tmp_path, monkeypatch):
    """``demo_episodes``: the set's world, generated once into the cache, then reused; the
    learners' saved budget records it and the report names the dataset."""
    from crowdnav_env.datasets import dataset_info, load_demonstrations
    from seqgail_algo.benchmark.data import CACHE_VARIABLE, cached_id, training_demos

    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "cache"))
    argv = [
        "benchmark",
        "--methods",
        "bc",
        "--sets",
        "corridor",
        "--episodes",
        "1",
        "--no-progress",
        "--no-figures",
        "--workers",
        "1",
        "--budget",
        "demo_episodes=3",
        "--budget",
        "bc.n_epochs=1",
    ]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    tset = TEST_SETS["corridor"]
    folder = tmp_path / "cache" / cached_id(tset, 3)
    assert training_demos(tset, Budget(demo_episodes=3)) == str(folder)
    data = load_demonstrations(str(folder))
    info = dataset_info(data)
    assert data.total_episodes == 3 and info["env_kwargs"] == tset.env_options()
    assert info["seeds"] == {"start": 0, "stop": 3}
    stamp = (folder / "data" / "main_data.hdf5").stat().st_mtime_ns
    model_json = json.loads((tmp_path / "a/jobs/corridor/bc/seed0/model.json").read_text())
    assert model_json["budget"]["demo_episodes"] == 3
    assert cached_id(tset, 3) in (tmp_path / "a" / "report.md").read_text()
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0  # another run: the cache reused
    assert (folder / "data" / "main_data.hdf5").stat().st_mtime_ns == stamp
    with pytest.raises(ValueError, match="no cached dataset of 7 demonstrations"):
        training_demos(tset, Budget(demo_episodes=7))


def test_every_trainer_saves_with_a_log_dir(tmp_path):
    """``train_model`` with a csv log folder, as the runner calls it, for the trainers whose
    models have no SB3 logger (the FCN) and for those that have one."""
    budget = PRESETS["quick"]["budget"].replace(
        **{"fcn.n_epochs": 1, "fcn.max_episodes": 4, "bc.n_epochs": 1}
    )
    for kind in ("fcn", "bc"):
        ctx = TrainContext(
            "CrowdNav-v0", {}, "crowdnav/room/rrtstar-v0", 0, budget, log_dir=tmp_path / kind
        )
        (tmp_path / kind).mkdir()
        suffix = TRAINERS[kind].suffix
        _, info = train_model(TRAINERS[kind], ctx, tmp_path / kind / f"model{suffix}")
        assert info.kind == kind and (tmp_path / kind / f"model{suffix}").is_file()


def test_candidate_slots_reach_every_learner_in_training_and_on_the_test_set(tmp_path, capsys):
    """``--budget candidate_slots=1``: the models train and play on the env with the slots
    (recorded in their json), untrained rows on the plain env; a budget without it does not
    reuse those models."""
    out = tmp_path / "slots"
    argv = [
        "benchmark",
        "--methods",
        "expert,bc+shield,bc-lstm,maskable-ppo,fcn",
        "--sets",
        "room",
        "--episodes",
        "2",
        "--no-progress",
        "--workers",
        "1",
        "--out",
        str(out),
        "--budget",
        "candidate_slots=1",
    ]
    small = ["bc.n_epochs=1", "seqgail.pretrain_epochs=1", "ppo_timesteps=64", "n_envs=2"]
    small += ["fcn.n_epochs=1", "fcn.max_episodes=4", "fcn_images=4"]
    for item in small:
        argv += ["--budget", item]
    assert main(argv) == 0, capsys.readouterr().out
    for method in ("bc", "bc-lstm", "maskable-ppo", "fcn"):
        info = json.loads(
            next((out / "jobs" / "room" / method).glob("seed0/model.json")).read_text()
        )
        assert info["env_kwargs"]["cost_to_go"] and info["env_kwargs"]["predicted_gaps"], method
        assert info["budget"]["candidate_slots"] is True, method
    rows = {r["method"]: r for r in _rows(out)}
    assert set(rows) >= {"expert", "bc+shield", "bc-lstm", "maskable-ppo", "fcn"}
    with pytest.raises(ValueError, match="candidate_slots must be True or False"):
        Budget(candidate_slots=1)
    with pytest.raises(ValueError, match="not 0, 1, true or false"):
        parse_budget(["candidate_slots=maybe"], Budget())
    assert "candidate_slots" not in Budget().subset(METHODS["bc"].budget_keys())
    assert info["env_kwargs"]["gap_lookahead"] == 2  # explicit, whatever the env's default
    assert "gap_lookahead" not in info["budget"]
    longer = parse_budget(["candidate_slots=true", "gap_lookahead=16"], Budget())
    assert longer.env_options() == {"cost_to_go": True, "predicted_gaps": True, "gap_lookahead": 16}
    assert longer.subset(METHODS["seqgail"].budget_keys())["gap_lookahead"] == 16
