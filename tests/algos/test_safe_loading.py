"""Loading a model runs no code from the file (issues 11, 29): SeqGAIL, BC, GAIL, PPO and
MaskablePPO zips and FCN files round-trip through the default (safe) load; a crafted pickle in a
zip's ``data`` entry or in an FCN file is never unpickled (a ``ValueError`` says how to opt in);
``trusted=True`` (``--trusted`` on the command line) loads old-style files. Zip bombs, damaged
files and an env of another world are one-line ``ValueError``s."""

from __future__ import annotations

import base64
import json
import pathlib
import zipfile
from pathlib import Path
from typing import Any

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3.common.save_util as save_util
import torch as th

import crowdnav_env  # noqa: F401
from seqgail_algo import SeqGAIL
from seqgail_algo.bc import BC
from seqgail_algo.common.demonstrations import load_episodes
from seqgail_algo.common.saving import SPEC
from seqgail_algo.fcn import FCN
from seqgail_algo.gail import GAIL
from seqgail_algo.ppo import PPO, MaskablePPO

ROOM = "crowdnav/room/rrtstar-v0"
SEQGAIL_TINY = dict(
    pretrain_epochs=2,
    d_pretrain_epochs=1,
    d_epochs=1,
    batch_size=4,
    n_rollouts=2,
    max_demos=12,
    seed=0,
    policy_kwargs=dict(lstm_hidden_size=8, n_lstm_layers=1),
    d_hidden_size=8,
    d_layers=1,
)
GAIL_TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
PPO_TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "seed": 0}


class Payload:
    """Unpickling it creates ``marker`` (what a crafted file could do instead)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return pathlib.Path.touch, (self.marker,)


@pytest.fixture(scope="module")
def demos():
    return load_episodes(ROOM, gym.make("CrowdNav-v0"), max_episodes=8)


@pytest.fixture(scope="module")
def models(demos) -> dict[str, Any]:
    """One tiny trained model per SB3-style algorithm."""
    seqgail = SeqGAIL("MlpLstmPolicy", gym.make("CrowdNav-v0"), ROOM, **SEQGAIL_TINY)
    bc = BC("MlpPolicy", gym.make("CrowdNav-v0"), demos, n_epochs=1, seed=0)
    gail = GAIL("MlpPolicy", gym.make("CrowdNav-v0"), demos, generator_kwargs=GAIL_TINY, seed=0)
    return {
        "SeqGAIL": seqgail.learn(0),
        "BC": bc.learn(),
        "GAIL": gail.learn(64),
        "PPO": PPO("MlpPolicy", gym.make("CrowdNav-v0"), **PPO_TINY).learn(64),
        "MaskablePPO": MaskablePPO("MlpPolicy", gym.make("CrowdNav-v0"), **PPO_TINY).learn(64),
    }


@pytest.fixture
def no_unpickling(monkeypatch):
    """Fail the test if SB3 unpickles anything from a zip's ``data`` entry."""

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("cloudpickle.loads was called")

    monkeypatch.setattr(save_util.cloudpickle, "loads", refuse)


CLASSES = {"SeqGAIL": SeqGAIL, "BC": BC, "GAIL": GAIL, "PPO": PPO, "MaskablePPO": MaskablePPO}


def _observations(n: int = 6) -> np.ndarray:
    env = gym.make("CrowdNav-v0")
    return np.stack([env.reset(seed=0, options={"scenario_seed": s})[0] for s in range(n)])


def _rewrite(src: Path, dst: Path, data: dict[str, Any] | None = None, spec: bool = True) -> Path:
    """A copy of the zip ``src`` with another ``data`` entry and/or without the spec."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            if name == f"{SPEC}.pth" and not spec:
                continue
            content = zin.read(name)
            if name == "data" and data is not None:
                content = json.dumps(data).encode()
            zout.writestr(name, content)
    return dst


def _data(path: Path) -> dict[str, Any]:
    with zipfile.ZipFile(path) as z:
        return json.loads(z.read("data"))


def _crafted(saved: Path, tmp_path: Path, key: str, marker: Path, spec: bool) -> Path:
    data = _data(saved)
    data[key] = {
        ":type:": "<class 'gymnasium.spaces.box.Box'>",
        ":serialized:": base64.b64encode(cloudpickle.dumps(Payload(marker))).decode(),
    }
    return _rewrite(saved, tmp_path / f"crafted_{key}_{spec}.zip", data, spec=spec)


@pytest.fixture
def saved(models, tmp_path, request) -> tuple[str, Any, Path]:
    name = request.param
    path = tmp_path / f"{name}.zip"
    models[name].save(path)
    return name, models[name], path


ALGOS = pytest.mark.parametrize("saved", sorted(CLASSES), indirect=True)


# ----------------------------------------------------------------------- round trips
@ALGOS
def test_default_load_round_trip_unpickles_nothing(saved, no_unpickling):
    name, model, path = saved
    obs = _observations()
    for env in (None, gym.make("CrowdNav-v0")):
        loaded = CLASSES[name].load(path, env=env)
        np.testing.assert_array_equal(
            loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
        )
        assert loaded.observation_space == model.observation_space
        assert loaded.action_space == model.action_space
        assert type(loaded.policy) is type(model.policy)
        assert loaded.lr_schedule(1.0) == model.lr_schedule(1.0)
    loaded.save(path.with_name("again.zip"))  # a loaded model saves a safe file too
    CLASSES[name].load(path.with_name("again.zip"))


def test_seqgail_round_trip_keeps_the_crowdnav_world_and_buffers(models, tmp_path, no_unpickling):
    model = models["SeqGAIL"]
    model.save(tmp_path / "m.zip")
    loaded = SeqGAIL.load(tmp_path / "m.zip")
    assert loaded._crowdnav == model._crowdnav
    assert loaded.policy.mask_slice == model.policy.mask_slice
    assert list(loaded.ep_info_buffer) == list(model.ep_info_buffer)
    np.testing.assert_array_equal(loaded._last_obs, model._last_obs)
    with pytest.raises(ValueError, match="another world"):
        SeqGAIL.load(tmp_path / "m.zip", env=gym.make("CrowdNav-v0", n_humans=3))


def test_a_slim_save_keeps_the_generator_only(models, tmp_path, no_unpickling):
    """``save(path, slim=True)``: the generator's weights, loaded by the same safe load; the
    rollout copy is the generator, the discriminator starts afresh and is pre-trained again
    when training goes on."""
    model = models["SeqGAIL"]
    model.save(tmp_path / "full.zip")
    model.save(tmp_path / "slim.zip", slim=True)
    with zipfile.ZipFile(tmp_path / "full.zip") as z:
        full = set(z.namelist())
    with zipfile.ZipFile(tmp_path / "slim.zip") as z:
        slim = set(z.namelist())
    gone = {f"{n}.pth" for n in ("policy.optimizer", "rollout_policy", "discriminator")}
    assert slim == full - gone - {"d_optimizer.pth"} and "policy.pth" in slim
    assert (tmp_path / "slim.zip").stat().st_size < (tmp_path / "full.zip").stat().st_size / 3
    assert "_saved_slim" not in vars(model)  # saving leaves the model as it was
    env = gym.make("CrowdNav-v0")
    loaded = SeqGAIL.load(tmp_path / "slim.zip", env=env, demonstrations=ROOM)
    obs = _observations()
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    for a, b in zip(loaded.rollout_policy.parameters(), model.policy.parameters(), strict=True):
        assert th.equal(a, b)
    assert loaded._pretrained and not loaded._d_pretrained and "_saved_slim" not in vars(loaded)
    loaded.learn(8)  # goes on: D pre-trained again, then adversarial rounds
    assert loaded._d_pretrained and loaded.num_timesteps >= 8
    loaded.save(tmp_path / "again.zip")  # a full save again, discriminator included
    with zipfile.ZipFile(tmp_path / "again.zip") as z:
        assert set(z.namelist()) == full


def test_load_without_the_zip_suffix_and_from_a_file_object(models, tmp_path, no_unpickling):
    models["BC"].save(tmp_path / "bc.zip")
    BC.load(tmp_path / "bc")
    with open(tmp_path / "bc.zip", "rb") as f:
        BC.load(f)


# --------------------------------------------------------------------- crafted files
@ALGOS
def test_payload_in_an_unknown_key_is_refused(saved, tmp_path):
    name, _, path = saved
    marker = tmp_path / "marker"
    crafted = _crafted(path, tmp_path, "evil", marker, spec=True)
    with pytest.raises(ValueError, match=r"would unpickle \['evil'\].*trusted=True"):
        CLASSES[name].load(crafted)
    assert not marker.exists()
    CLASSES[name].load(crafted, trusted=True)  # the payload is real: unpickling runs it
    assert marker.exists()


@ALGOS
def test_payload_in_a_known_key_is_never_unpickled(saved, tmp_path):
    name, model, path = saved
    marker = tmp_path / "marker"
    # An old-style zip (no plain data) with the payload: refused.
    crafted = _crafted(path, tmp_path, "observation_space", marker, spec=False)
    with pytest.raises(ValueError, match=r"observation_space.*no plain description.*trusted"):
        CLASSES[name].load(crafted)
    assert not marker.exists()
    # With the plain data, the pickled copy is ignored: the space is rebuilt from it.
    crafted = _crafted(path, tmp_path, "observation_space", marker, spec=True)
    loaded = CLASSES[name].load(crafted)
    assert not marker.exists()
    assert loaded.observation_space == model.observation_space
    with pytest.raises(Exception):  # noqa: B017  (the payload replaced the space)
        CLASSES[name].load(
            _crafted(path, tmp_path, "observation_space", marker, spec=False), trusted=True
        )
    assert marker.exists()


@ALGOS
def test_trusted_loads_an_old_style_zip(saved, tmp_path):
    name, model, path = saved
    old = _rewrite(path, tmp_path / "old.zip", spec=False)
    with pytest.raises(ValueError, match="trusted=True"):
        CLASSES[name].load(old)
    loaded = CLASSES[name].load(old, trusted=True)
    obs = _observations()
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    loaded.save(tmp_path / "resaved.zip")  # saving it again makes it safe to load
    CLASSES[name].load(tmp_path / "resaved.zip")


def test_a_class_outside_the_registry_is_refused(models, tmp_path):
    models["BC"].save(tmp_path / "bc.zip")
    with zipfile.ZipFile(tmp_path / "bc.zip") as z:
        spec = json.loads(th.load(z.open(f"{SPEC}.pth"), weights_only=True)["json"])
    spec["objects"]["policy_class"] = {"tag": "class", "name": "posix.system"}
    tampered = tmp_path / "tampered.zip"
    with zipfile.ZipFile(tmp_path / "bc.zip") as zin, zipfile.ZipFile(tampered, "w") as zout:
        for name in zin.namelist():
            if name == f"{SPEC}.pth":
                with zout.open(name, "w") as f:
                    th.save({"json": json.dumps(spec)}, f)
            else:
                zout.writestr(name, zin.read(name))
    with pytest.raises(ValueError, match=r"'posix\.system' is not one a safe load rebuilds"):
        BC.load(tampered)


# ------------------------------------------------------------------------------- FCN
@pytest.fixture(scope="module")
def fcn() -> FCN:
    env = gym.make("CrowdNav-v0", observation="dict", n_humans=5)
    return FCN(env, demonstrations=ROOM, max_episodes=2, batch_size=16, seed=0).learn(32)


def test_fcn_round_trip_and_crafted_file(fcn, tmp_path):
    path = tmp_path / "fcn.pt"
    fcn.save(path)
    env = gym.make("CrowdNav-v0", observation="dict", n_humans=5)
    obs, _ = env.reset(seed=0)
    loaded = FCN.load(path)
    np.testing.assert_array_equal(loaded.path_probabilities(obs), fcn.path_probabilities(obs))
    again = FCN.load(path, trusted=True)
    assert [h["train_loss"] for h in again.history] == [h["train_loss"] for h in fcn.history]

    saved = th.load(path, weights_only=True)
    marker = tmp_path / "marker"
    th.save({**saved, "history": [Payload(marker)]}, tmp_path / "crafted.pt")
    with pytest.raises(ValueError, match=r"other than tensors.*FCN.load\(path, trusted=True\)"):
        FCN.load(tmp_path / "crafted.pt")
    assert not marker.exists()
    FCN.load(tmp_path / "crafted.pt", trusted=True)  # the payload is real
    assert marker.exists()


def test_a_pickle_in_a_torch_entry_is_refused(models, tmp_path):
    models["BC"].save(tmp_path / "bc.zip")
    marker, crafted = tmp_path / "marker", tmp_path / "crafted.zip"
    with zipfile.ZipFile(tmp_path / "bc.zip") as zin, zipfile.ZipFile(crafted, "w") as zout:
        for name in zin.namelist():
            if name == "policy.pth":
                with zout.open(name, "w") as f:
                    th.save({"w": Payload(marker)}, f)
            else:
                zout.writestr(name, zin.read(name))
    for trusted in (False, True):  # SB3 reads .pth entries with weights_only=True either way
        with pytest.raises(ValueError, match="objects other than tensors and plain data"):
            BC.load(crafted, trusted=trusted)
    assert not marker.exists()


# ------------------------------------------------------------------- the wrong file
def test_a_model_of_another_kind_a_truncated_zip_and_a_missing_file_are_clear(models, tmp_path):
    models["BC"].save(tmp_path / "bc.zip")
    with pytest.raises(ValueError, match="holds a model of another kind"):
        SeqGAIL.load(tmp_path / "bc.zip", env=gym.make("CrowdNav-v0"))
    data = (tmp_path / "bc.zip").read_bytes()
    (tmp_path / "cut.zip").write_bytes(data[: int(len(data) * 0.999)])
    with pytest.raises(ValueError, match="truncated"):
        BC.load(tmp_path / "cut.zip")
    with pytest.raises(FileNotFoundError, match=r"no model file .*nothing\.zip$"):
        BC.load(tmp_path / "nothing.zip")


# --------------------------------------------------------- the command line (issue 29)
def _model_dir(models, tmp_path: Path, name: str, kind: str, path: Path | None = None) -> Path:
    """A folder as ``crowdnav train`` writes it: ``model.zip`` (the model's save, or ``path``)
    and ``model.json``, trained in CrowdNav-v0 (room, 5 people)."""
    from seqgail_algo.benchmark.methods import ModelInfo, info_path

    folder = tmp_path / f"models_{kind}"
    folder.mkdir(exist_ok=True)
    zip_path = folder / "model.zip"
    if path is None:
        models[name].save(zip_path)
    else:
        zip_path.write_bytes(path.read_bytes())
    info = ModelInfo(kind, "CrowdNav-v0", {}, None, 0, {}, 0.0, 0)
    info_path(zip_path).write_text(json.dumps(info.__dict__))
    return folder


def _cli(argv: list[str], capsys) -> tuple[int, str]:
    from seqgail_algo.cli.main import main

    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("name,kind", [("PPO", "ppo"), ("MaskablePPO", "maskable-ppo")])
def test_cli_refuses_a_payload_in_a_ppo_zip(models, tmp_path, capsys, name, kind):
    models[name].save(tmp_path / "m.zip")
    marker = tmp_path / "marker"
    for key in ("observation_space", "evil"):  # a known key of an old-style zip, a new key
        crafted = _crafted(tmp_path / "m.zip", tmp_path, key, marker, spec=key == "evil")
        folder = _model_dir(models, tmp_path, name, kind, crafted)
        for argv in (
            ["evaluate", str(folder), "--set", "room", "--episodes", "1", "--no-progress"],
            ["render", str(folder), "--out", str(tmp_path / "e.gif")],
        ):
            code, err = _cli(argv, capsys)
            assert code == 2 and err.count("\n") == 1, err
            assert err.startswith("crowdnav: error: loading ") and "--trusted" not in argv
            assert "would unpickle [" in err and f"'{key}'" in err and "--trusted" in err
    assert not marker.exists()


def test_cli_trusted_loads_an_old_style_zip(models, tmp_path, capsys):
    models["PPO"].save(tmp_path / "m.zip")
    old = _rewrite(tmp_path / "m.zip", tmp_path / "old.zip", spec=False)  # as SB3's PPO saves
    folder = _model_dir(models, tmp_path, "PPO", "ppo", old)
    argv = ["render", str(folder), "--out", str(tmp_path / "e.gif")]
    code, err = _cli(argv, capsys)
    assert code == 2 and "no plain description" in err and err.count("\n") == 1
    code, err = _cli([*argv, "--trusted"], capsys)
    assert code == 0, err
    assert (tmp_path / "e.gif").exists()


def test_cli_help_says_what_trusted_allows(capsys):
    from seqgail_algo.cli.main import main

    for command in ("evaluate", "render"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "runs code stored in the file" in " ".join(capsys.readouterr().out.split())


# ----------------------------------------------------------------- zip bombs (issue 29)
def _zeros_entry(archive: zipfile.ZipFile, name: str, size: int) -> None:
    info = zipfile.ZipInfo(name)
    info.compress_type = zipfile.ZIP_DEFLATED
    with archive.open(info, "w", force_zip64=True) as f:
        block = bytes(2**20)
        for _ in range(size // 2**20):
            f.write(block)


def _bomb(
    src: Path, dst: Path, entry: str, size: int, nested: bool = False, declare: int | None = None
) -> Path:
    """``src`` with ``entry`` replaced by ``size`` bytes of zeros (deflated: a small file), or
    with ``nested``, by a zip holding them (as a torch entry holds its records); ``declare``:
    the size its header says instead."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for name in zin.namelist():
            if name != entry:
                zout.writestr(name, zin.read(name))
        if nested:
            import io

            inner = io.BytesIO()
            with zipfile.ZipFile(inner, "w", zipfile.ZIP_DEFLATED) as z:
                _zeros_entry(z, "archive/data/0", size)
            zout.writestr(entry, inner.getvalue())
        else:
            _zeros_entry(zout, entry, size)
        if declare is not None:
            zout.getinfo(entry).file_size = declare
    return dst


def _refused_quickly(load: Any, match: str) -> None:
    import time
    import tracemalloc

    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(ValueError, match=match) as e:
            load()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert "\n" not in str(e.value)
    assert time.perf_counter() - t0 < 10
    assert peak < 64 * 2**20, f"allocated {peak / 2**20:.0f} MiB"


def test_a_zip_bomb_is_refused_without_expanding_it(models, tmp_path):
    from seqgail_algo.common import saving

    models["BC"].save(tmp_path / "bc.zip")
    big = saving.MAX_ENTRY_BYTES + 2**20
    for entry, nested in (("data", False), ("policy.pth", False), ("policy.pth", True)):
        bomb = _bomb(tmp_path / "bc.zip", tmp_path / "bomb.zip", entry, big, nested)
        assert bomb.stat().st_size < 2 * 2**20  # a small file ...
        _refused_quickly(lambda bomb=bomb: BC.load(bomb), r"more than a load reads \(128 MiB")
    # Many entries, each within the limit, more than the total in all.
    with (
        zipfile.ZipFile(tmp_path / "bc.zip") as zin,
        zipfile.ZipFile(tmp_path / "many.zip", "w", zipfile.ZIP_DEFLATED) as zout,
    ):
        for name in zin.namelist():
            zout.writestr(name, zin.read(name))
        for i in range(saving.MAX_TOTAL_BYTES // saving.MAX_ENTRY_BYTES + 1):
            _zeros_entry(zout, f"x{i}.txt", saving.MAX_ENTRY_BYTES - 2**20)
    _refused_quickly(lambda: BC.load(tmp_path / "many.zip"), r"expands to .* \(512 MiB")


def test_an_entry_larger_than_its_header_says_is_refused(models, tmp_path):
    models["BC"].save(tmp_path / "bc.zip")
    liar = _bomb(tmp_path / "bc.zip", tmp_path / "liar.zip", "data", 64 * 2**20, declare=1000)
    _refused_quickly(lambda: BC.load(liar), "not a readable zip file")


def test_an_fcn_bomb_is_refused(fcn, tmp_path):
    from seqgail_algo.common import saving

    fcn.save(tmp_path / "fcn.pt")
    with zipfile.ZipFile(tmp_path / "fcn.pt") as z:
        record = next(n for n in z.namelist() if "/data/" in n)
    bomb = _bomb(tmp_path / "fcn.pt", tmp_path / "bomb.pt", record, saving.MAX_ENTRY_BYTES + 2**20)
    _refused_quickly(lambda: FCN.load(bomb), "more than a load reads")


# ------------------------------------------------------------ damaged files (issue 29)
def _with_spec(src: Path, dst: Path, edit: Any) -> Path:
    with zipfile.ZipFile(src) as z:
        spec = json.loads(th.load(z.open(f"{SPEC}.pth"), weights_only=True)["json"])
    text = edit(spec)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            if name == f"{SPEC}.pth":
                with zout.open(name, "w") as f:
                    th.save({"json": text}, f)
            else:
                zout.writestr(name, zin.read(name))
    return dst


def test_damaged_files_are_one_line_value_errors(models, fcn, tmp_path):
    import io

    models["BC"].save(tmp_path / "bc.zip")
    bc = tmp_path / "bc.zip"
    # KeyError: an extra torch entry.
    extra, buffer = tmp_path / "extra.zip", io.BytesIO()
    th.save({"w": th.zeros(2)}, buffer)
    with zipfile.ZipFile(bc) as zin, zipfile.ZipFile(extra, "w") as zout:
        for name in zin.namelist():
            zout.writestr(name, zin.read(name))
        zout.writestr("extra.pth", buffer.getvalue())
    # RuntimeError: weights of another shape.
    other = BC("MlpPolicy", gym.make("CrowdNav-v0"), policy_kwargs={"net_arch": [8]})
    other.save(tmp_path / "other.zip")
    resized = tmp_path / "resized.zip"
    with (
        zipfile.ZipFile(bc) as zin,
        zipfile.ZipFile(tmp_path / "other.zip") as zo,
        zipfile.ZipFile(resized, "w") as zout,
    ):
        for name in zin.namelist():
            zout.writestr(name, (zo if name == "policy.pth" else zin).read(name))
    cases = {
        "an extra torch entry": (lambda: BC.load(extra), r"does not fit BC \(KeyError"),
        "weights of another shape": (lambda: BC.load(resized), r"does not fit BC \(RuntimeError"),
        "a BC zip loaded as GAIL": (lambda: GAIL.load(bc), "does not fit GAIL"),
        "a BC zip loaded as an FCN": (lambda: FCN.load(bc), "is not an FCN save file"),
    }
    deep = _with_spec(bc, tmp_path / "deep.zip", lambda s: '{"a":' * 100_000 + "1" + "}" * 100_000)

    def nested(spec: dict[str, Any]) -> str:  # JSON parses it; rebuilding it recurses deeper
        entry = '{"tag": "tuple", "items": [' * 400 + '{"tag": "Discrete", "n": 3}' + "]}" * 400
        text = json.dumps({**spec, "objects": {**spec["objects"], "action_space": "X"}})
        return text.replace('"X"', entry)

    with_deep_entry = _with_spec(bc, tmp_path / "deep_entry.zip", nested)
    cases["a deeply nested spec"] = (lambda: BC.load(deep), "nested too deeply")
    cases["a deeply nested entry"] = (lambda: BC.load(with_deep_entry), "nested too deeply")
    for what, (load, match) in cases.items():
        with pytest.raises(ValueError, match=match) as e:
            load()
        assert "\n" not in str(e.value), what


def test_a_bad_model_json_is_a_one_line_cli_error(models, tmp_path, capsys):
    folder = _model_dir(models, tmp_path, "BC", "bc")
    info = json.loads((folder / "model.json").read_text())
    for damage, match in (
        ({"env_kwargs": "n_humans=20"}, "env_kwargs must be dict, got str"),
        ({"kind": "nothing"}, "unknown"),
    ):
        (folder / "model.json").write_text(json.dumps({**info, **damage}))
        code, err = _cli(["evaluate", str(folder), "--set", "room", "--episodes", "1"], capsys)
        assert code == 2 and err.count("\n") == 1 and match in err, err
    (folder / "model.json").write_text(json.dumps({**info, "kind": "fcn"}))  # a BC zip as FCN
    code, err = _cli(["render", str(folder), "--out", str(tmp_path / "e.gif")], capsys)
    assert code == 2 and err.count("\n") == 1 and "not an FCN save file" in err, err


# ------------------------------------------------------------- another world (issue 29)
@pytest.mark.parametrize("name", ["BC", "GAIL", "PPO", "MaskablePPO", "SeqGAIL"])
def test_every_learner_refuses_another_world(models, tmp_path, name):
    models[name].save(tmp_path / "m.zip")
    dense = gym.make("CrowdNav-v0", n_humans=20)
    with pytest.raises(
        ValueError, match=r"another world than the env \(n_humans: model 5 vs env 20\)"
    ):
        CLASSES[name].load(tmp_path / "m.zip", env=dense)
    CLASSES[name].load(tmp_path / "m.zip", env=dense, allow_other_world=True)
    CLASSES[name].load(tmp_path / "m.zip", env=gym.make("CrowdNav-v0"))
    # A model loaded without an env keeps its world when saved again.
    CLASSES[name].load(tmp_path / "m.zip").save(tmp_path / "again.zip")
    with pytest.raises(ValueError, match="another world"):
        CLASSES[name].load(tmp_path / "again.zip", env=dense)


def test_fcn_refuses_another_world(fcn, tmp_path):
    fcn.save(tmp_path / "fcn.pt")
    dense = gym.make("CrowdNav-v0", observation="dict", n_humans=20)
    with pytest.raises(
        ValueError, match=r"another world than the env \(n_humans: model 5 vs env 20\)"
    ):
        FCN.load(tmp_path / "fcn.pt", env=dense)
    FCN.load(tmp_path / "fcn.pt", env=dense, allow_other_world=True)
    FCN.load(tmp_path / "fcn.pt").save(tmp_path / "again.pt")
    with pytest.raises(ValueError, match="another world"):
        FCN.load(tmp_path / "again.pt", env=dense)


def test_cli_refuses_a_model_of_another_world(models, tmp_path, capsys):
    folder = _model_dir(models, tmp_path, "BC", "bc")
    code, err = _cli(["evaluate", str(folder), "--set", "dense", "--episodes", "1"], capsys)
    assert code == 2 and err.count("\n") == 1, err
    assert "another world than the env (scenario: model 'room' vs env 'circle_crossing'" in err
