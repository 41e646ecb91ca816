"""``crowdnav tune``: search-space validation, and a tiny real sweep on a local Ray cluster
whose best budget ``crowdnav train`` takes."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from seqgail_algo.benchmark import Budget
from seqgail_algo.benchmark.budget import flat_items
from seqgail_algo.benchmark.tune import budget_items_from_file, read_search_space
from seqgail_algo.cli.main import main

SPACE = {
    "seqgail.pg_learning_rate": {"loguniform": [1e-5, 1e-3]},
    "seqgail.lambda_": {"uniform": [0.2, 0.8]},
    "seqgail.n_rollouts": {"choice": [2, 3]},
}
TINY_BUDGET = ["seqgail.pretrain_epochs=1", "seqgail_timesteps=40", "seqgail.batch_size=4"]


def _write(tmp_path: Path, space: object) -> Path:
    path = tmp_path / "space.json"
    path.write_text(json.dumps(space))
    return path


@pytest.mark.parametrize(
    "space, message",
    [
        ({}, "non-empty JSON object"),
        ({"bc.n_epochs": {"choice": [1, 2]}}, "seqgail cannot tune 'bc.n_epochs'"),
        ({"seqgail.lambda_": {"normal": [0, 1]}}, "give one distribution"),
        ({"seqgail.lambda_": {"uniform": [0.8, 0.2]}}, "low < high"),
        ({"seqgail.lambda_": {"uniform": [0.2, 1.5]}}, r"lambda_ must be in \[0, 1\]"),
        ({"seqgail.pg_learning_rate": {"loguniform": [0, 1e-3]}}, "needs low > 0"),
        ({"seqgail.n_rollouts": {"choice": [0, 2]}}, "n_rollouts must be an int >= 1"),
        ({"seqgail_lambda": {"uniform": [0.2, 0.8]}}, "seqgail cannot tune 'seqgail_lambda'"),
    ],
)
def test_bad_search_spaces_are_refused(space, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        read_search_space(_write(tmp_path, space), "seqgail")


def test_unknown_method_and_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match="supports"):
        read_search_space(_write(tmp_path, SPACE), "gail")
    with pytest.raises(ValueError, match="cannot read the search space"):
        read_search_space(tmp_path / "missing.json", "seqgail")
    (tmp_path / "b.json").write_text("{}")
    with pytest.raises(ValueError, match='no "budget" object'):
        budget_items_from_file(tmp_path / "b.json")


def test_learner_settings_are_checked_by_their_config_and_kept_out_when_unset():
    assert Budget().subset(("seqgail_timesteps", "seqgail.lambda_")) == {
        "seqgail_timesteps": 20_000,
        "settings": {"seqgail": {}},
    }
    b = Budget().replace(**{"seqgail.lambda_": 0.3, "seqgail.pg_learning_rate": 2e-4})
    assert b.subset(("seqgail.lambda_",)) == {"settings": {"seqgail": {"lambda_": 0.3}}}
    assert b.subset(("seqgail.*",))["settings"]["seqgail"] == {
        "lambda_": 0.3,
        "pg_learning_rate": 2e-4,
    }
    assert b.learner_settings("seqgail") == {"lambda_": 0.3, "pg_learning_rate": 2e-4}
    with pytest.raises(ValueError, match="d_learning_rate must be > 0"):
        Budget(settings={"seqgail": {"d_learning_rate": -1.0}})
    with pytest.raises(ValueError, match=r"unknown setting 'lambda'; valid: \["):
        Budget().replace(**{"seqgail.lambda": 0.3})
    with pytest.raises(ValueError, match="'ppo' has no config; learners with one: \\['bc', "):
        Budget().replace(**{"ppo.n_epochs": 3})
    assert Budget().replace(**{"bc.n_epochs": 3}).learner_settings("bc") == {"n_epochs": 3}
    with pytest.raises(ValueError, match=r"\(seqgail_lambda is now seqgail\.lambda_\)"):
        Budget().replace(seqgail_lambda=0.3)


@pytest.mark.ray
@pytest.mark.xdist_group("ray")
def test_tiny_sweep_writes_a_budget_that_train_takes(ray_cluster, tmp_path):
    out = tmp_path / "sweep"
    argv = ["tune", "seqgail", "--demos", "crowdnav/room/rrtstar-v0", "--num-samples", "3"]
    argv += ["--search-space", str(_write(tmp_path, SPACE)), "--iterations", "2"]
    argv += ["--episodes", "2", "--out", str(out)]
    for item in TINY_BUDGET:
        argv += ["--budget", item]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    best = json.loads((out / "best.json").read_text())
    assert set(best["budget"]) == set(SPACE)
    assert 1e-5 <= best["budget"]["seqgail.pg_learning_rate"] <= 1e-3
    assert 0.2 <= best["budget"]["seqgail.lambda_"] <= 0.8
    assert best["budget"]["seqgail.n_rollouts"] in (2, 3)
    assert len(best["trials"]) == 3 and all(t["error"] is None for t in best["trials"])
    assert all(1 <= t["iterations"] <= 2 for t in best["trials"])
    assert "validation scenario seeds 1000000..1000001" in best["metric"]
    assert "best:" in buf.getvalue()
    # crowdnav train takes best.json as it is.
    model_dir = tmp_path / "model"
    argv = ["train", "seqgail", "--demos", "crowdnav/room/rrtstar-v0", "--out", str(model_dir)]
    argv += ["--budget-file", str(out / "best.json"), "--no-progress"]
    for item in TINY_BUDGET:
        argv += ["--budget", item]
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(argv) == 0
    saved = dict(flat_items(json.loads((model_dir / "model.json").read_text())["budget"]))
    for key, value in best["budget"].items():
        assert saved[key] == pytest.approx(value)


def test_unreachable_cluster_fails_before_any_training(tmp_path, capsys):
    pytest.importorskip("ray", reason="the ray extra is not installed")
    argv = ["tune", "seqgail", "--demos", "crowdnav/room/rrtstar-v0"]
    argv += ["--search-space", str(_write(tmp_path, SPACE)), "--out", str(tmp_path / "s")]
    argv += ["--address", "127.0.0.1:9"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crowdnav: error: cannot reach a Ray cluster")
    assert not (tmp_path / "s").exists()


def test_benchmark_and_train_read_the_budget_file(tmp_path, capsys):
    bad = tmp_path / "best.json"
    bad.write_text(json.dumps({"budget": {"seqgail.lambda_": 2.0}}))
    for argv in (
        ["benchmark", "--methods", "straight", "--sets", "room", "--no-progress"],
        ["train", "seqgail", "--demos", "crowdnav/room/rrtstar-v0", "--no-progress"],
    ):
        assert main([*argv, "--budget-file", str(bad), "--out", str(tmp_path / "o")]) == 2
        assert "lambda_ must be in [0, 1], got 2.0" in capsys.readouterr().err
