"""Rebuild a Keras 2 model file (``model.save(...)``, HDF5) as a torch module, with h5py only.

The file's ``model_config`` (JSON) gives the layer graph and ``model_weights`` the arrays.
:func:`load_keras_h5` returns a :class:`KerasModel`: an inference-only ``nn.Module`` that runs
the graph on channels-first ``(N, C, H, W)`` float tensors.

Supported layers: ``InputLayer``, ``Conv2D``, ``MaxPooling2D``, ``AveragePooling2D``,
``UpSampling2D``, ``BatchNormalization`` (channel axis), ``Activation``, ``Dropout`` (identity:
inference only), ``Concatenate`` and ``Add``; ``Model`` (functional) and ``Sequential``
configurations; ``channels_first`` data only. Anything else raises :class:`KerasImportError`.

Backend conventions, from the file's ``backend`` attribute:

- **Kernels.** Keras 2 stores a ``Conv2D`` kernel as ``(rows, cols, in, out)`` whatever the
  backend, but Theano's ``conv2d`` is a true convolution (it flips the kernel) while
  TensorFlow's and torch's are cross-correlations. A Theano file's kernels are therefore
  flipped in both spatial axes (``flip_kernels`` overrides the choice).
- **'same' padding.** For odd kernels both pad ``k // 2`` on each side. For even kernels (and
  strides) TensorFlow pads ``total // 2`` before and the rest after; Theano pads ``k // 2`` on
  both sides and crops the output to ``ceil(n / stride)``.
- **'same' pooling.** TensorFlow pads after. Theano pads ``pool - 1`` (even pool) or
  ``pool - 2`` (odd pool > 2) cells on *both* sides, pools and keeps the first
  ``ceil(n / stride)`` outputs: a 2 x 2 'same' pool of an even-sized map then reads windows
  ``[-1, 0], [1, 2], ...`` rather than ``[0, 1], [2, 3], ...``. A maximum skips padded
  cells in both; Theano's average counts them as zeros, TensorFlow's leaves them out.

>>> from seqgail_algo.fcn.upo import UPO_DIR
>>> net = load_keras_h5(UPO_DIR / "models" / "human_set1" / "my_model.h5")
>>> import torch
>>> net(torch.zeros(1, 1, 200, 200)).shape
torch.Size([1, 1, 200, 200])
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import torch as th
from torch import nn
from torch.nn import functional as F

__all__ = ["KerasFile", "KerasImportError", "KerasModel", "build_model", "load_keras_h5"]


class KerasImportError(ValueError):
    """The file is not a Keras model this importer understands (the message says why)."""


@dataclass
class KerasFile:
    """What an HDF5 Keras model file holds: its config, weights and provenance attributes."""

    config: dict[str, Any]
    weights: dict[str, list[np.ndarray]]
    backend: str
    keras_version: str
    path: str = ""


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _read_weights(group: h5py.Group, path: str) -> dict[str, list[np.ndarray]]:
    weights: dict[str, list[np.ndarray]] = {}
    for layer in group:
        sub = group[layer]
        if not isinstance(sub, h5py.Group):
            continue
        names = [_text(n) for n in sub.attrs.get("weight_names", [])]
        try:
            weights[layer] = [np.asarray(sub[n], dtype=np.float32) for n in names]
        except KeyError as e:
            raise KerasImportError(f"{path}: layer {layer!r} lists a missing weight: {e}") from e
    return weights


def read_keras_h5(path: str | Path) -> KerasFile:
    """Read a Keras 2 HDF5 model file (config, weights, backend) without building it."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise KerasImportError(f"{path}: not a readable HDF5 file ({e})") from e
    with f:
        if "model_config" not in f.attrs:
            raise KerasImportError(f"{path}: no 'model_config' attribute (a weights-only file?)")
        try:
            config = json.loads(_text(f.attrs["model_config"]))
        except json.JSONDecodeError as e:
            raise KerasImportError(f"{path}: 'model_config' is not JSON ({e})") from e
        if not isinstance(config, dict) or "class_name" not in config:
            raise KerasImportError(f"{path}: 'model_config' has no class_name")
        group = f.get("model_weights", f)
        if not isinstance(group, h5py.Group):
            raise KerasImportError(f"{path}: 'model_weights' is not a group")
        return KerasFile(
            config=config,
            weights=_read_weights(group, str(path)),
            backend=_text(f.attrs.get("backend", "tensorflow")),
            keras_version=_text(f.attrs.get("keras_version", "unknown")),
            path=str(path),
        )


# --- layers -------------------------------------------------------------------------------

_ACTIVATIONS: dict[str, Callable[[th.Tensor], th.Tensor]] = {
    "linear": lambda x: x,
    "relu": F.relu,
    "sigmoid": th.sigmoid,
    "tanh": th.tanh,
    "softplus": F.softplus,
    "elu": F.elu,
    "hard_sigmoid": lambda x: th.clamp(0.2 * x + 0.5, 0.0, 1.0),
}


def _activation(name: str, layer: str) -> Callable[[th.Tensor], th.Tensor]:
    if name not in _ACTIVATIONS:
        raise KerasImportError(f"layer {layer!r}: unsupported activation {name!r}")
    return _ACTIVATIONS[name]


def _same_pads(n: int, k: int, s: int, theano: bool) -> tuple[int, int, int]:
    """(pad before, pad after, output length) of a 'same' window op on an axis of n cells."""
    out = math.ceil(n / s)
    if theano:
        return k // 2, k // 2, out
    total = max((out - 1) * s + k - n, 0)
    return total // 2, total - total // 2, out


class _Conv2d(nn.Module):
    def __init__(self, cfg: dict[str, Any], weights: list[np.ndarray], theano: bool, flip: bool):
        super().__init__()
        kernel = weights[0]  # (rows, cols, in, out)
        if kernel.ndim != 4:
            raise KerasImportError(f"layer {cfg['name']!r}: kernel of shape {kernel.shape}")
        if flip:
            kernel = kernel[::-1, ::-1]
        self.weight = nn.Parameter(th.from_numpy(kernel.transpose(3, 2, 0, 1).copy()))
        use_bias = cfg.get("use_bias", True)
        if len(weights) != 1 + int(use_bias):
            raise KerasImportError(f"layer {cfg['name']!r}: {len(weights)} weight arrays")
        self.bias = nn.Parameter(th.from_numpy(weights[1].copy())) if use_bias else None
        self.stride = tuple(cfg.get("strides", (1, 1)))
        self.dilation = tuple(cfg.get("dilation_rate", (1, 1)))
        self.padding = cfg.get("padding", "valid")
        if self.padding not in ("same", "valid"):
            raise KerasImportError(f"layer {cfg['name']!r}: unsupported padding {self.padding!r}")
        self.theano = theano
        self.act = _activation(cfg.get("activation", "linear"), cfg["name"])

    def forward(self, x: th.Tensor) -> th.Tensor:
        if self.padding == "same":
            pads = [
                _same_pads(x.shape[2 + i], (self.weight.shape[2 + i] - 1) * d + 1, s, self.theano)
                for i, (s, d) in enumerate(zip(self.stride, self.dilation, strict=True))
            ]
            x = F.pad(x, (pads[1][0], pads[1][1], pads[0][0], pads[0][1]))
        y = F.conv2d(x, self.weight, self.bias, stride=self.stride, dilation=self.dilation)
        if self.padding == "same":
            y = y[:, :, : pads[0][2], : pads[1][2]]
        return self.act(y)


class _Pool2d(nn.Module):
    def __init__(self, cfg: dict[str, Any], mode: str, theano: bool):
        super().__init__()
        self.pool = tuple(cfg.get("pool_size", (2, 2)))
        self.stride = tuple(cfg.get("strides") or self.pool)
        self.padding = cfg.get("padding", "valid")
        if self.padding not in ("same", "valid"):
            raise KerasImportError(f"layer {cfg['name']!r}: unsupported padding {self.padding!r}")
        self.mode, self.theano = mode, theano

    def _pads(self, n: int, i: int) -> tuple[int, int, int]:
        k, s = self.pool[i], self.stride[i]
        if not self.theano:
            return _same_pads(n, k, s, theano=False)
        p = k - 2 if k > 2 and k % 2 == 1 else k - 1
        return p, p, math.ceil(n / s)

    def forward(self, x: th.Tensor) -> th.Tensor:
        if self.padding == "valid":
            if self.mode == "max":
                return F.max_pool2d(x, self.pool, self.stride)
            return F.avg_pool2d(x, self.pool, self.stride)
        (t, b, h), (left, right, w) = self._pads(x.shape[2], 0), self._pads(x.shape[3], 1)
        if self.mode == "max":  # both backends skip padded cells: -inf for a maximum
            y = F.max_pool2d(F.pad(x, (left, right, t, b), value=-math.inf), self.pool, self.stride)
        elif self.theano:  # 'average_inc_pad': padded zeros count
            y = F.avg_pool2d(F.pad(x, (left, right, t, b)), self.pool, self.stride)
        else:  # TensorFlow averages over the real cells only
            ones = th.ones_like(x[:1, :1])
            total = F.avg_pool2d(F.pad(x, (left, right, t, b)), self.pool, self.stride)
            count = F.avg_pool2d(F.pad(ones, (left, right, t, b)), self.pool, self.stride)
            y = total / count
        return y[:, :, :h, :w]


class _UpSampling2d(nn.Module):
    def __init__(self, cfg: dict[str, Any]):
        super().__init__()
        self.size = tuple(cfg.get("size", (2, 2)))

    def forward(self, x: th.Tensor) -> th.Tensor:
        return x.repeat_interleave(self.size[0], dim=2).repeat_interleave(self.size[1], dim=3)


class _BatchNorm(nn.Module):
    scale: th.Tensor
    shift: th.Tensor

    def __init__(self, cfg: dict[str, Any], weights: list[np.ndarray]):
        super().__init__()
        if cfg.get("axis", -1) not in (1, -3):
            raise KerasImportError(f"layer {cfg['name']!r}: BatchNormalization off the channels")
        it = iter(weights)
        c = weights[-1].shape[0]
        gamma = next(it) if cfg.get("scale", True) else np.ones(c, np.float32)
        beta = next(it) if cfg.get("center", True) else np.zeros(c, np.float32)
        mean, var = next(it), next(it)
        eps = float(cfg.get("epsilon", 1e-3))
        scale = gamma / np.sqrt(var + eps)
        self.register_buffer("scale", th.from_numpy(scale.reshape(1, c, 1, 1).copy()))
        self.register_buffer("shift", th.from_numpy((beta - mean * scale).reshape(1, c, 1, 1)))

    def forward(self, x: th.Tensor) -> th.Tensor:
        return x * self.scale + self.shift


class _Lambda(nn.Module):
    def __init__(self, fn: Callable[..., th.Tensor]):
        super().__init__()
        self.fn = fn

    def forward(self, *xs: th.Tensor) -> th.Tensor:
        return self.fn(*xs)


class _Concat(nn.Module):
    def __init__(self, cfg: dict[str, Any]):
        super().__init__()
        if int(cfg.get("axis", -1)) not in (1, -3):
            raise KerasImportError(f"layer {cfg['name']!r}: Concatenate off the channel axis")

    def forward(self, *xs: th.Tensor) -> th.Tensor:
        return th.cat(xs, dim=1)


@dataclass
class _Ctx:
    """What a layer builder may need besides the layer's config."""

    weights: list[np.ndarray] = field(default_factory=list)
    theano: bool = True
    flip: bool = True


def _add(*xs: th.Tensor) -> th.Tensor:
    out = xs[0]
    for x in xs[1:]:
        out = out + x
    return out


_BUILDERS: dict[str, Callable[[dict[str, Any], _Ctx], nn.Module]] = {
    "Conv2D": lambda c, k: _Conv2d(c, k.weights, k.theano, k.flip),
    "MaxPooling2D": lambda c, k: _Pool2d(c, "max", k.theano),
    "AveragePooling2D": lambda c, k: _Pool2d(c, "avg", k.theano),
    "UpSampling2D": lambda c, k: _UpSampling2d(c),
    "BatchNormalization": lambda c, k: _BatchNorm(c, k.weights),
    "Activation": lambda c, k: _Lambda(_activation(c.get("activation", "linear"), c["name"])),
    "Dropout": lambda c, k: nn.Identity(),
    "Concatenate": lambda c, k: _Concat(c),
    "Add": lambda c, k: _Lambda(_add),
}

#: Layers whose file entry must hold this many weight arrays (BatchNormalization: 2 to 4).
_N_WEIGHTS = {"Conv2D": (1, 2), "BatchNormalization": (2, 3, 4)}


# --- the graph ------------------------------------------------------------------------------


class KerasModel(nn.Module):
    """A Keras layer graph run in torch (inference only: ``Dropout`` is the identity).

    ``forward`` takes one channels-first tensor per model input and returns the output (a
    tuple when the model has several).
    """

    def __init__(
        self,
        layers: dict[str, nn.Module],
        nodes: Sequence[tuple[str, tuple[str, ...]]],
        inputs: Sequence[str],
        outputs: Sequence[str],
    ):
        super().__init__()
        self.layers = nn.ModuleDict(layers)
        self.nodes = list(nodes)
        self.inputs, self.outputs = list(inputs), list(outputs)
        self.backend = ""
        self.keras_version = ""

    def forward(self, *xs: th.Tensor) -> th.Tensor | tuple[th.Tensor, ...]:
        if len(xs) != len(self.inputs):
            raise ValueError(f"expected {len(self.inputs)} input(s), got {len(xs)}")
        values: dict[str, th.Tensor] = dict(zip(self.inputs, xs, strict=True))
        for name, sources in self.nodes:
            values[name] = self.layers[name](*(values[s] for s in sources))
        out = tuple(values[o] for o in self.outputs)
        return out[0] if len(out) == 1 else out


def _inbound(layer: dict[str, Any]) -> tuple[str, ...]:
    nodes = layer.get("inbound_nodes") or []
    if len(nodes) > 1:
        raise KerasImportError(f"layer {layer.get('name')!r}: shared layers are not supported")
    if not nodes:
        return ()
    for entry in nodes[0]:
        if entry[1] != 0 or entry[2] != 0:
            raise KerasImportError(f"layer {layer.get('name')!r}: multi-output inbound node")
    return tuple(str(entry[0]) for entry in nodes[0])


def _graph(config: dict[str, Any]) -> tuple[list[dict[str, Any]], list[str], list[str]]:
    """(layers with resolved ``sources``, input names, output names) of a model config."""
    kind: str = config["class_name"]
    body: Any = config.get("config")
    if kind == "Sequential":
        layers = body if isinstance(body, list) else (body or {}).get("layers", [])
        if not layers:
            raise KerasImportError("Sequential model without layers")
        out, previous = [], "input"
        for layer in layers:
            if layer.get("class_name") == "InputLayer":
                continue
            name = layer.get("config", {}).get("name") or layer.get("name")
            out.append({**layer, "name": name, "sources": (previous,)})
            previous = name
        return out, ["input"], [previous]
    if kind not in ("Model", "Functional"):
        raise KerasImportError(f"unsupported model class {kind!r}")
    inputs = [str(i[0]) for i in body["input_layers"]]
    outputs = [str(o[0]) for o in body["output_layers"]]
    layers = [
        {**layer, "sources": _inbound(layer)}
        for layer in body["layers"]
        if layer.get("class_name") != "InputLayer"
    ]
    return layers, inputs, outputs


def build_model(kfile: KerasFile, flip_kernels: bool | None = None) -> KerasModel:
    """Build the torch module of a :func:`read_keras_h5` result.

    :param flip_kernels: flip convolution kernels spatially; default: iff the file's backend
        is Theano.
    """
    theano = kfile.backend == "theano"
    flip = theano if flip_kernels is None else flip_kernels
    try:
        layers, inputs, outputs = _graph(kfile.config)
    except (KeyError, TypeError, IndexError) as e:
        raise KerasImportError(f"{kfile.path}: malformed model_config ({e!r})") from e
    modules: dict[str, nn.Module] = {}
    nodes: list[tuple[str, tuple[str, ...]]] = []
    known = set(inputs)
    for layer in layers:
        kind, name, cfg = layer.get("class_name"), layer.get("name"), dict(layer.get("config", {}))
        cfg["name"] = name
        if kind not in _BUILDERS:
            raise KerasImportError(f"{kfile.path}: layer {name!r}: unsupported layer {kind!r}")
        if cfg.get("data_format", "channels_first") != "channels_first":
            raise KerasImportError(f"layer {name!r}: only channels_first data is supported")
        weights = kfile.weights.get(str(name), [])
        if kind in _N_WEIGHTS and len(weights) not in _N_WEIGHTS[kind]:
            raise KerasImportError(f"layer {name!r}: {len(weights)} weight arrays in the file")
        missing = [s for s in layer["sources"] if s not in known]
        if missing:
            raise KerasImportError(f"layer {name!r}: inputs {missing} not defined before it")
        modules[str(name)] = _BUILDERS[kind](cfg, _Ctx(weights, theano, flip))
        nodes.append((str(name), layer["sources"]))
        known.add(str(name))
    if not set(outputs) <= known:
        raise KerasImportError(f"{kfile.path}: outputs {outputs} are not all built")
    model = KerasModel(modules, nodes, inputs, outputs)
    model.backend, model.keras_version = kfile.backend, kfile.keras_version
    return model.eval()


def load_keras_h5(path: str | Path, flip_kernels: bool | None = None) -> KerasModel:
    """Read a Keras 2 HDF5 model file and return it as a torch module in eval mode."""
    return build_model(read_keras_h5(path), flip_kernels)
