"""The UPO benchmark (issue 31): folds, path metrics, a tiny end-to-end run."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from seqgail_algo.benchmark import upo
from seqgail_algo.benchmark.budget import PRESETS


def test_folds_are_disjoint_and_cover_the_kept_images() -> None:
    human = upo.folds("upo-human")
    assert [len(f.test) for f in human] == [50, 47, 48]
    assert [len(f.train) for f in human] == [95, 98, 97]
    rrt = upo.folds("upo-rrt")
    assert [len(f.test) for f in rrt] == [83, 97, 118, 97, 96]
    for group in (human, rrt):
        tested = [i for f in group for i in f.test]
        assert len(tested) == len(set(tested))  # every image tested once
        for f in group:
            upo.check_disjoint(f)  # by name, by content and (upo-rrt) by scan
            assert set(f.train) | set(f.test) == set(tested)
    excluded = set(upo.upo_scenes.excluded_files())
    assert not {f"{s}/{n}" for f in human + rrt for s, n in f.test} & excluded


def test_check_disjoint_rejects_a_shared_image() -> None:
    f = upo.folds("upo-human")[0]
    bad = upo.UpoFold(f.benchmark, f.index, f.train + f.test[:1], f.test, f.network)
    with pytest.raises(ValueError, match="both sides"):
        upo.check_disjoint(bad)
    with pytest.raises(ValueError, match="unknown UPO benchmark"):
        upo.folds("upo-nothing")


@pytest.fixture(scope="module")
def scene() -> upo.Scene:
    image = upo.folds("upo-human")[0].test[0]
    env = upo.make_upo_env("human_set1")
    upo.reset_to(env, "human_set1", image)
    out = upo.Scene.of(env, image)
    env.close()
    return out


def test_metrics_of_the_label_and_of_a_straight_line(scene: upo.Scene) -> None:
    own = upo.score_path(scene.label, scene)
    assert own["mu"] == pytest.approx(0.0, abs=1e-12)
    assert own["f1_error"] == own["weighted_error"] == 0.0
    # the label shifted 3 cm: mu at most the shift (less along its diagonal segments)
    moved = upo.score_path(scene.label + np.array([0.0, 0.03]), scene)
    assert 0.01 < moved["mu"] <= 0.03 + 1e-9
    line = upo.score_path(np.array([[0.0, 0.0], scene.goal]), scene)
    assert (
        line["mu"] > 0
        and line["f1_error"] >= 0
        and line["length"] == pytest.approx(float(np.linalg.norm(scene.goal)))
    )
    short = upo.score_path(np.array([[0.0, 0.0], 0.5 * scene.goal]), scene)
    assert not short["success"]  # does not reach the goal
    with pytest.raises(ValueError, match="finite"):
        upo.score_path(np.zeros((0, 2)), scene)


def test_the_label_followed_on_the_lattice_scores_its_fidelity() -> None:
    from seqgail_algo.benchmark.upo_rows import label_row

    image = upo.folds("upo-human")[0].test[0]
    env = upo.make_upo_env("human_set1")
    upo.reset_to(env, "human_set1", image)
    scene = upo.Scene.of(env, image)
    r = upo.score_path(label_row().generate(env, scene), scene)
    env.close()
    assert r["success"] and r["mu"] < 0.06  # the shipped dataset's fidelity: 0.030 mean


def test_tiny_run_writes_a_report(tmp_path: Path) -> None:
    from seqgail_algo.benchmark.upo_run import UpoRun, run_upo

    # room-seqgail: the shipped room model acts in the plain env (the flat observation)
    rows = ("straight", "fcn", "fcn-rrtstar", "room-seqgail")
    run = UpoRun(sets=("upo-human",), rows=rows, max_test=2, fold_indices=(1,))
    report = run_upo(run, tmp_path, log=lambda *_: None)
    text = report.read_text()
    assert "straight line" in text and "FCN (authors)" in text
    assert "| FCN-RRT* (authors) - FCN (authors) | mu |" in text
    assert "the authors' network human_set1" in text
    assert "SeqGAIL room (sim-to-real)" in text
    assert (tmp_path / "results.csv").read_text().count("\n") == 1 + 4 * 2
    assert (tmp_path / "fig_paths.png").stat().st_size > 0
    # the report rewritten from the run's files, in a process with other torch threads, is
    # the same report (the run's machine line and folds are in run.json)
    import torch as th

    from seqgail_algo.benchmark.upo_run import rewrite_report

    threads = th.get_num_threads()
    th.set_num_threads(threads + 1)
    try:
        assert rewrite_report(tmp_path).read_text() == text
    finally:
        th.set_num_threads(threads)
    with pytest.raises(ValueError, match="unknown UPO rows"):
        UpoRun(rows=("nothing",)).check()
    with pytest.raises(ValueError, match="unknown CrowdNav option"):
        UpoRun(learner_env={"costtogo": True}).check()


def test_a_pool_of_sets_plays_their_images_in_order() -> None:
    from crowdnav_env.scenarios import make_scenario
    from crowdnav_env.scenarios import upo as scenes

    sc = make_scenario("upo", 0, options={"set": "human_set2+human_set3", "index": 47})
    assert sc.options["set"] == "human_set3" and sc.options["pool"] == "human_set2+human_set3"
    assert sc.options["file"] == scenes.set_images("human_set3")[0]
    one = make_scenario("upo", 0, options={"set": "human_set2", "index": 0})
    assert "pool" not in one.options
    with pytest.raises(ValueError, match="joined by"):
        make_scenario("upo", 0, options={"set": "human_set2+nothing"})
    from seqgail_algo.benchmark.upo_rows import fold_demonstrations

    fold = upo.folds("upo-human")[0]
    demos = fold_demonstrations(fold)
    assert sorted(int(d.seed) for d in demos) == list(range(len(fold.train)))


def test_learned_rows_train_per_seed_and_plan_with_the_folds_irl_weights(tmp_path: Path) -> None:
    """A tiny run of a learned row: SeqGAIL+plan-rrt (IRL weights) gets a path per test
    image and training seed, the fold's IRL weights are fitted once (its note) and the
    planner row is compared with the IRL-weighted RRT* alone in the report."""

    from seqgail_algo.benchmark.upo_rows import CANDIDATE_SLOTS
    from seqgail_algo.benchmark.upo_run import UpoRun, run_upo

    budget = PRESETS["quick"]["budget"].replace(
        **{"seqgail_timesteps": 0, "seqgail.pretrain_epochs": 1}
    )
    run = UpoRun(
        sets=("upo-human",),
        rows=("rrtstar-irl", "seqgail+plan-rrt-irl"),
        seeds=(1,),
        budget=budget,
        max_test=1,
        fold_indices=(1,),
        irl_demos=3,
        irl_iterations=1,
        learner_env=CANDIDATE_SLOTS,
    )
    lines: list[str] = []
    text = run_upo(run, tmp_path, log=lines.append).read_text()
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    seen = sorted((r["row"], r["seed"]) for r in rows)
    assert seen == [
        ("RRT* (IRL weights)", ""),
        ("SeqGAIL+plan-rrt (IRL weights)", "1"),
    ]
    assert sum("IRL weights [" in line for line in lines) == 1
    assert "| SeqGAIL+plan-rrt (IRL weights) - RRT* (IRL weights) | mu |" in text
    assert "env options: cost_to_go=True, predicted_gaps=True (the candidate slots)" in text
    saved = tmp_path / "models" / "upo-human" / "fold1" / "seed1" / "seqgail.zip"
    assert saved.is_file()
    # the learners train and act with the candidate slots, as the run asked
    from seqgail_algo.seqgail.seqgail import SeqGAIL

    pool = upo.folds("upo-human")[0].pool
    with_slots = upo.make_upo_env(pool, **CANDIDATE_SLOTS)
    plain = upo.make_upo_env(pool)
    space = SeqGAIL.load(saved, device="cpu").observation_space
    assert space == with_slots.observation_space != plain.observation_space
    with_slots.close()
    plain.close()
    # a run.json from before the option was recorded: its learners had the plain env
    import json

    from seqgail_algo.benchmark.upo_run import rewrite_report

    meta = json.loads((tmp_path / "run.json").read_text())
    del meta["learner_env"]
    (tmp_path / "run.json").write_text(json.dumps(meta))
    assert "env options: none (the flat observation)" in rewrite_report(tmp_path).read_text()
