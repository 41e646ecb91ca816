"""Loading a model runs no code from the file (issue 11): SeqGAIL, BC and GAIL zips and FCN
files round-trip through the default (safe) load; a crafted pickle in a zip's ``data`` entry
or in an FCN file is never unpickled (a ``ValueError`` says how to opt in); ``trusted=True``
loads old-style files."""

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
    }


@pytest.fixture
def no_unpickling(monkeypatch):
    """Fail the test if SB3 unpickles anything from a zip's ``data`` entry."""

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("cloudpickle.loads was called")

    monkeypatch.setattr(save_util.cloudpickle, "loads", refuse)


CLASSES = {"SeqGAIL": SeqGAIL, "BC": BC, "GAIL": GAIL}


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
