"""``crowdnav train`` -> ``crowdnav evaluate`` / ``crowdnav render`` round trip."""

from __future__ import annotations

import json
import zipfile

import pytest

from seqgail_algo.cli.main import main

ROOM = "crowdnav/room/rrtstar-v0"


@pytest.fixture(scope="module")
def bc_model(tmp_path_factory):
    """A BC model trained on 2,000 demonstration pairs by ``crowdnav train``."""
    out = tmp_path_factory.mktemp("train") / "bc"
    argv = ["train", "bc", "--demos", ROOM, "--timesteps", "2000", "--out", str(out)]
    assert main([*argv, "--seed", "3", "--no-progress"]) == 0
    return out


def test_train_saves_the_model_and_its_json(bc_model, capsys):
    info = json.loads((bc_model / "model.json").read_text())
    assert info["kind"] == "bc" and info["seed"] == 3
    assert (info["env_id"], info["env_kwargs"]) == (
        "CrowdNav-v0",
        {"scenario": "room", "n_humans": 5},
    )
    assert info["demos"] == ROOM and info["budget"]["bc_pairs"] == 2000
    assert info["env_steps"] == 2000  # demonstration pairs processed
    assert (bc_model / "model.zip").is_file() and (bc_model / "progress.csv").is_file()


def test_evaluate_prints_and_saves_metrics_against_the_expert(bc_model, capsys):
    argv = ["evaluate", str(bc_model / "model.zip"), "--set", "room", "--episodes", "2"]
    assert main([*argv, "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "| bc | 2 |" in printed and "| expert | 2 |" in printed
    saved = json.loads((bc_model / "eval_room" / "metrics.json").read_text())
    assert [r["seed"] for r in saved["rows"]] == [2_000_000, 2_000_001]
    assert all(r["distance_metric"] >= 0 and "f1_error" in r for r in saved["rows"])
    # the same model, by its folder, plays the same paths
    assert (
        main(["evaluate", str(bc_model), "--set", "room", "--episodes", "2", "--no-progress"]) == 0
    )
    again = json.loads((bc_model / "eval_room" / "metrics.json").read_text())
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in again["rows"]]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time_s"} for r in saved["rows"]]


def test_evaluate_behind_the_safety_layer(bc_model, tmp_path, capsys):
    out = tmp_path / "shielded"
    argv = ["evaluate", str(bc_model), "--set", "room", "--episodes", "2", "--no-progress"]
    assert main([*argv, "--shield", "--shield-margin", "0.15", "--out", str(out)]) == 0
    assert "| bc+shield | 2 |" in capsys.readouterr().out
    rows = json.loads((out / "metrics.json").read_text())["rows"]
    assert [r["seed"] for r in rows] == [2_000_000, 2_000_001]
    assert main([*argv, "--shield", "--shield-lookahead", "0"]) == 2
    assert "lookahead must be" in capsys.readouterr().err


def test_evaluate_as_a_planner(bc_model, tmp_path, capsys):
    """--plan plays the model as the receding-horizon planner, its settings by --planner
    (checked before the model loads)."""
    out = tmp_path / "planned"
    argv = ["evaluate", str(bc_model), "--set", "room", "--episodes", "2", "--no-progress"]
    assert main([*argv, "--plan", "--planner", "n_candidates=4", "--out", str(out)]) == 0
    assert "| bc+plan | 2 |" in capsys.readouterr().out
    rows = json.loads((out / "metrics.json").read_text())["rows"]
    assert [r["seed"] for r in rows] == [2_000_000, 2_000_001]
    assert main([*argv, "--plan", "--planner", "n_candidate=4"]) == 2
    assert "unknown setting 'n_candidate'" in capsys.readouterr().err
    assert main([*argv, "--planner", "n_candidates=4"]) == 2
    assert "--planner needs --plan" in capsys.readouterr().err


def test_train_slim_saves_the_generator_only(tmp_path, capsys):
    out = tmp_path / "bc-lstm"
    argv = ["train", "bc-lstm", "--demos", ROOM, "--slim", "--out", str(out), "--no-progress"]
    tiny = ["--budget", "seqgail.pretrain_epochs=1", "--budget", "seqgail.max_demos=10"]
    assert main([*argv, *tiny]) == 0
    with zipfile.ZipFile(out / "model.zip") as z:
        names = set(z.namelist())
    assert "policy.pth" in names and "discriminator.pth" not in names
    assert (out / "model.zip").stat().st_size < 500_000


def test_evaluate_and_render_a_shipped_model_by_name(tmp_path, capsys, monkeypatch):
    """A shipped model's name: its own set by default, written under eval/ here."""
    monkeypatch.chdir(tmp_path)
    assert main(["evaluate", "crowdnav/room/bc-lstm", "--episodes", "2", "--no-progress"]) == 0
    assert "| bc-lstm | 2 |" in capsys.readouterr().out
    rows = json.loads((tmp_path / "eval/crowdnav-room-bc-lstm/room/metrics.json").read_text())
    assert [r["seed"] for r in rows["rows"]] == [2_000_000, 2_000_001]
    gif = tmp_path / "shipped.gif"
    assert main(["render", "crowdnav/open/seqgail", "--out", str(gif)]) == 0
    assert "seqgail model on circle_crossing" in capsys.readouterr().out and gif.is_file()


def test_render_a_saved_model_beside_the_expert(bc_model, tmp_path, capsys):
    gif = tmp_path / "bc.gif"
    assert main(["render", str(bc_model), "--with-expert", "--out", str(gif)]) == 0
    printed = capsys.readouterr().out
    assert "bc model on room" in printed and "RRT* expert on the same scenario" in printed
    assert gif.stat().st_size > 0 and gif.with_suffix(".png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "gail", "--out", "{tmp}"], "gail learns from demonstrations"),
        (["train", "bc-lstm", "--demos", ROOM, "--timesteps", "5", "--out", "{tmp}"], "must be 0"),
        (["train", "ppo", "--env", "CrowdNav-v9", "--out", "{tmp}"], "unknown env id"),
        (["train", "bc", "--demos", ROOM, "--budget", "bc_epoch=1", "--out", "{tmp}"], "valid:"),
        (["evaluate", "{tmp}/none.zip", "--set", "room"], "no model file"),
        (["evaluate", "{tmp}", "--set", "room"], "holds no model.zip or model.pt"),
        (["render", "{tmp}/none.zip"], "policy must be one of"),
    ],
)
def test_bad_arguments_give_clear_errors(argv, message, tmp_path, capsys):
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("crowdnav: error:") and message in err, err


def test_evaluate_needs_the_json_beside_the_model(bc_model, tmp_path, capsys):
    lone = tmp_path / "model.zip"
    lone.write_bytes((bc_model / "model.zip").read_bytes())
    assert main(["evaluate", str(lone), "--set", "room", "--episodes", "1"]) == 2
    assert "has no model.json beside it" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["train", "evaluate", "render"])
def test_help_explains_the_flags(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    flags = {
        "train": ("--demos", "--env", "--timesteps", "--seed", "--out", "--budget", "--preset"),
        "evaluate": ("--set", "--episodes", "--out", "--fcn-rrtstar"),
        "render": ("--with-expert", "--fcn-rrtstar", "--figure", "MODEL"),
    }[command]
    assert all(f in text for f in flags), text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demos", "generate", "--env-options", "notjson"], "--env-options must be a JSON object"),
        (["demos", "generate", "--policy-kwargs", "[1]"], "--policy-kwargs must be a JSON object"),
    ],
)
def test_expected_errors_are_one_line_and_tracebacks_need_debug(argv, message, tmp_path, capsys):
    argv = [*argv, "--episodes", "1", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("crowdnav: error: ") and message in err and err.count("\n") == 1
    with pytest.raises(ValueError, match=message):
        main(["--debug", *argv])
