"""The FCN authors' networks rebuilt in torch (seqgail_algo.fcn.keras_import, .upo): the
published test metrics, the importer's conventions and errors, the heat-map path."""

from __future__ import annotations

import doctest
import json

import h5py
import numpy as np
import pytest
import torch as th

from seqgail_algo.fcn import keras_import, upo
from seqgail_algo.fcn.keras_import import KerasImportError, load_keras_h5
from seqgail_algo.fcn.upo import (
    TRAINED_ENCODING,
    authors_metrics,
    encode_label,
    encode_scan,
    evaluate,
    heatmap_path,
    load_scan_set,
    load_upo_fcn,
)

#: Relative tolerance on the authors' metrics: 5 significant digits (measured: < 1e-7; the
#: slack is for float32 sums on other CPUs).
RTOL = 1e-5


def test_human_set1_network_reproduces_its_test_metrics():
    scans = load_scan_set("human_set1", TRAINED_ENCODING["human_set1"])
    assert scans.inputs.shape == (50, 1, 200, 200)
    got = evaluate(load_upo_fcn("human_set1"), scans.inputs, scans.targets)
    ref = authors_metrics("human_set1")
    assert got.loss == pytest.approx(ref.loss, rel=RTOL)
    assert got.mae == pytest.approx(ref.mae, rel=RTOL)
    assert got.mse == pytest.approx(ref.mse, rel=RTOL)


def test_encodings_give_each_class_its_value():
    levels = np.array([[0, 63, 102, 153, 204, 255, 10, 70]], np.uint8)
    assert encode_scan(levels, "four").tolist() == [[[0, 0.75, 0.5, 0.5, 0.25, 1, 0, 0.75]]]
    six = encode_scan(levels, "six")[0, 0].tolist()
    assert six == pytest.approx([0, 0.6, 0.2, 0.4, 0.8, 1, 0, 0.6])
    assert encode_scan(levels, "raw")[0, 0, 5] == 1.0
    assert encode_label(levels).tolist() == [[[0, 0, 0, 0, 0, 1, 0, 0]]]
    with pytest.raises(ValueError, match="unknown encoding"):
        encode_scan(levels, "eight")


# --- the importer, on small files written here --------------------------------------------


def _write(path, layers, weights, backend="theano", model="Model", io=("in", "out")):
    """A Keras-2-like HDF5 model file: ``layers`` [(class, name, config, inbound names)],
    ``weights`` {layer: [arrays]}."""
    entries = [
        {
            "class_name": cls,
            "name": name,
            "config": {"name": name, **cfg},
            "inbound_nodes": [[[src, 0, 0, {}] for src in srcs]] if srcs else [],
        }
        for cls, name, cfg, srcs in layers
    ]
    body = {"layers": entries, "input_layers": [[io[0], 0, 0]], "output_layers": [[io[1], 0, 0]]}
    with h5py.File(path, "w") as f:
        f.attrs["backend"], f.attrs["keras_version"] = backend, "2.0.5"
        f.attrs["model_config"] = json.dumps({"class_name": model, "config": body})
        g = f.create_group("model_weights")
        for name, arrays in weights.items():
            sub = g.create_group(name)
            names = [f"{name}/w{i}" for i in range(len(arrays))]
            sub.attrs["weight_names"] = [n.encode() for n in names]
            for n, a in zip(names, arrays, strict=True):
                sub[n] = a
    return path


def _conv_file(path, backend, kernel):
    conv = {"filters": 1, "kernel_size": [3, 3], "padding": "same", "activation": "linear",
            "data_format": "channels_first"}  # fmt: skip
    layers = [("InputLayer", "in", {}, []), ("Conv2D", "out", conv, ["in"])]
    weights = {"out": [kernel[:, :, None, None].astype(np.float32), np.zeros(1, np.float32)]}
    return _write(path, layers, weights, backend)


@pytest.mark.parametrize("backend", ["theano", "tensorflow"])
def test_theano_kernels_convolve_and_tensorflow_ones_correlate(tmp_path, backend):
    kernel = np.arange(9.0).reshape(3, 3)
    net = load_keras_h5(_conv_file(tmp_path / "m.h5", backend, kernel))
    impulse = th.zeros(1, 1, 5, 5)
    impulse[0, 0, 2, 2] = 1.0
    response = net(impulse)[0, 0, 1:4, 1:4].detach().numpy()
    # A convolution's impulse response is its kernel; a cross-correlation's, the kernel flipped.
    expected = kernel if backend == "theano" else kernel[::-1, ::-1]
    np.testing.assert_allclose(response, expected)


def test_theano_same_pooling_reads_windows_shifted_by_one(tmp_path):
    pool = {"pool_size": [2, 2], "strides": [2, 2], "padding": "same",
            "data_format": "channels_first"}  # fmt: skip
    layers = [("InputLayer", "in", {}, []), ("MaxPooling2D", "out", pool, ["in"])]
    x = th.arange(16.0).reshape(1, 1, 4, 4)
    theano = load_keras_h5(_write(tmp_path / "t.h5", layers, {}, "theano"))(x)
    tf = load_keras_h5(_write(tmp_path / "f.h5", layers, {}, "tensorflow"))(x)
    assert tf[0, 0].tolist() == [[5, 7], [13, 15]]  # windows [0, 1], [2, 3]
    assert theano[0, 0].tolist() == [[0, 2], [8, 10]]  # windows [-1, 0], [1, 2]


def test_batch_norm_activation_concatenate_and_upsampling(tmp_path):
    bn = {"axis": 1, "epsilon": 0.5, "center": True, "scale": True}
    layers = [
        ("InputLayer", "in", {}, []),
        ("BatchNormalization", "bn", bn, ["in"]),
        ("Activation", "act", {"activation": "relu"}, ["bn"]),
        ("UpSampling2D", "up", {"size": [2, 2], "data_format": "channels_first"}, ["act"]),
        ("MaxPooling2D", "down", {"pool_size": [2, 2], "padding": "valid"}, ["up"]),
        ("Concatenate", "out", {"axis": 1}, ["down", "in"]),
    ]
    gamma, beta, mean, var = (np.array([v], np.float32) for v in (2.0, 1.0, 3.0, 0.5))
    net = load_keras_h5(_write(tmp_path / "m.h5", layers, {"bn": [gamma, beta, mean, var]}))
    x = th.tensor([[[[1.0, 5.0], [3.0, 4.0]]]])
    out = net(x)
    assert out.shape == (1, 2, 2, 2)
    np.testing.assert_allclose(out[0, 0].numpy(), [[0.0, 5.0], [1.0, 3.0]], atol=1e-6)
    np.testing.assert_allclose(out[0, 1].numpy(), x[0, 0].numpy())


def test_malformed_files_raise_clear_errors(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not an hdf5 file")
    with pytest.raises(KerasImportError, match="not a readable HDF5"):
        load_keras_h5(junk)
    bare = tmp_path / "bare.h5"
    with h5py.File(bare, "w") as f:
        f.attrs["backend"] = "theano"
    with pytest.raises(KerasImportError, match="no 'model_config'"):
        load_keras_h5(bare)
    with h5py.File(bare, "a") as f:
        f.attrs["model_config"] = "{not json"
    with pytest.raises(KerasImportError, match="not JSON"):
        load_keras_h5(bare)
    dense = [("InputLayer", "in", {}, []), ("Dense", "out", {"units": 3}, ["in"])]
    with pytest.raises(KerasImportError, match="unsupported layer 'Dense'"):
        load_keras_h5(_write(tmp_path / "dense.h5", dense, {}))
    conv = _conv_file(tmp_path / "conv.h5", "theano", np.ones((3, 3)))
    with h5py.File(conv, "a") as f:
        del f["model_weights/out"]
    with pytest.raises(KerasImportError, match="0 weight arrays"):
        load_keras_h5(conv)
    cyclic = [("InputLayer", "in", {}, []), ("Activation", "out", {}, ["later"])]
    with pytest.raises(KerasImportError, match="not defined before it"):
        load_keras_h5(_write(tmp_path / "cyclic.h5", cyclic, {}))
    with pytest.raises(FileNotFoundError, match="neither one of"):
        load_upo_fcn("human_set9")


# --- the path -----------------------------------------------------------------------------


def _assert_connected(path, start, goal):
    assert path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    steps = np.abs(np.diff(path, axis=0))
    assert (steps.max(axis=1) == 1).all()  # 8-neighbours, no repeated pixel


def test_heatmap_path_follows_the_hot_corridor():
    heat = np.zeros((60, 60))
    heat[30, 10:51] = 1.0  # along the row, then up the column: an L
    heat[5:31, 50] = 1.0
    path = heatmap_path(heat, (30, 10), (5, 50))
    _assert_connected(path, (30, 10), (5, 50))
    assert (heat[path[:, 0], path[:, 1]] == 1.0).all()
    assert len(path) == 41 + 25 - 1  # the corner cut diagonally: one hot pixel, not two


def test_heatmap_path_on_a_flat_map_is_the_shortest_and_takes_tensors():
    path = heatmap_path(th.full((1, 40, 40), 0.3), (0, 0), (10, 30))
    _assert_connected(path, (0, 0), (10, 30))
    assert len(path) == 31  # 10 diagonal and 20 straight moves
    assert heatmap_path(np.zeros((5, 5)), (2, 2), (2, 2)).tolist() == [[2, 2]]
    with pytest.raises(ValueError, match="outside"):
        heatmap_path(np.zeros((5, 5)), (2, 2), (2, 5))


def test_fcn_path_shares_the_label_pixel_convention():
    """The FCN's path ends at the parser's goal (the pixel centre of its goal disc) and each
    of its points is a pixel centre, as the labels' polylines are (scenarios.upo)."""
    from crowdnav_env.scenarios import upo as scenes

    scan = np.zeros((200, 200), np.uint8)
    rows, cols = np.ogrid[:200, :200]
    scan[(rows - 40) ** 2 + (cols - 150) ** 2 <= 16] = 63
    assert scenes.goal_pixel(scan) == (40, 150)
    path = upo.fcn_path(load_upo_fcn("human_set1"), scan, "four")
    np.testing.assert_allclose(path[0], [0.025, -0.025])  # the robot's pixel (100, 100)
    np.testing.assert_allclose(path[-1], [2.525, 2.975])  # (40, 150)'s centre
    np.testing.assert_allclose(path[-1], scenes.parse_image(scan).goal)
    # every point is the centre of the pixel that holds it
    rr, cc = scenes.world_to_pixel(path)
    np.testing.assert_allclose(scenes.pixel_centres(rr, cc), path, atol=1e-12)
    with pytest.raises(ValueError, match="no goal"):
        scenes.goal_pixel(np.zeros((200, 200), np.uint8))


def test_the_modules_doctests_pass():
    for module in (keras_import, upo):
        result = doctest.testmod(module, verbose=False)
        assert result.failed == 0 and result.attempted > 0, module.__name__


def test_upo_fcn_rrtstar_draws_its_map_samples_in_the_scans_pixels():
    """With every sample from the map, a map hot in one pixel puts every sample inside that
    pixel (the scans' convention: the parser's world_to_pixel gives it back)."""
    from crowdnav_env.scenarios import upo as scenes

    heat = np.zeros((200, 200), np.float32)
    heat[40, 150] = 1.0
    planner = upo.UpoFCNRRTStar(heat, fcn_bias=1.0)
    bounds = np.array([-5.0, -5.0, 5.0, 5.0])
    hook = planner._resample(None, type("S", (), {"bounds": bounds})(), np.array([1.0, 1.0]))
    samples = np.zeros((500, 2))
    hook(np.random.default_rng(0), samples)
    rows, cols = scenes.world_to_pixel(samples)
    assert set(rows.tolist()) == {40} and set(cols.tolist()) == {150}
    np.testing.assert_allclose(samples.mean(0), scenes.pixel_centres(40, 150), atol=0.003)
    with pytest.raises(ValueError, match="heat map"):
        upo.UpoFCNRRTStar(np.zeros((10, 10)))
    with pytest.raises(ValueError, match="fcn_bias"):
        upo.UpoFCNRRTStar(heat, fcn_bias=1.5)
