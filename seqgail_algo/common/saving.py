"""Loading model zips without running code from the file (issue 11).

An SB3 zip's ``data`` entry is JSON, except that each attribute JSON cannot hold (the spaces,
the policy class, schedules, SeqGAIL's CrowdNav config, ...) is stored as a base64
``cloudpickle`` (a ``{":serialized:": ...}`` entry), and unpickling one can run any code.

So :class:`~seqgail_algo.SeqGAIL`, :class:`~seqgail_algo.bc.BC`,
:class:`~seqgail_algo.gail.GAIL` and :class:`~seqgail_algo.ppo.PPO` /
:class:`~seqgail_algo.ppo.MaskablePPO` also save every such attribute as plain data, "the
spec": JSON text in the state-dict entry ``_saved_spec.pth`` of the zip (SB3 reads every
``.pth`` entry with ``torch.load(weights_only=True)``, which unpickles only tensors and plain
containers). Their ``load`` (:class:`SafeLoadingAlgorithm`, their shared base) reads ``data``
and the spec without unpickling, checks that the spec describes every pickled entry, rebuilds
those from a fixed set of types (:data:`DECODERS`; classes only from :func:`safe_classes`)
and hands them to SB3 as ``custom_objects``, so SB3 unpickles nothing. A
zip with a pickled entry the spec does not describe (saved by an earlier version of this
package, by other code, or crafted) raises ``ValueError``; ``load(path, trusted=True)`` opts in
to SB3's unpickling, for files you trust.

Whatever ``trusted``, a file is read only within :data:`MAX_ENTRY_BYTES` per zip entry and
:data:`MAX_TOTAL_BYTES` in all (:func:`check_sizes`, which also looks inside the torch entries),
a damaged file is a one-line ``ValueError``, and the model remembers the CrowdNav world it was
trained in (:data:`WORLD`): ``load`` refuses an env of another world unless
``allow_other_world=True``. A ``path`` that is no file but a shipped model's name
(``"crowdnav/room/seqgail"``) loads that model (:mod:`seqgail_algo.models`).

>>> from gymnasium import spaces
>>> entry = encode(spaces.Discrete(3))
>>> entry
{'tag': 'Discrete', 'n': 3, 'start': 0}
>>> decode(entry)
Discrete(3)
>>> decode({"tag": "class", "name": "posix.system"})  # doctest: +ELLIPSIS
Traceback (most recent call last):
ValueError: class 'posix.system' is not one a safe load rebuilds; known: ...
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import io
import json
import os
import pathlib
import pickle
import warnings
import zipfile
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import is_json_serializable, open_path
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.utils import ConstantSchedule, FloatSchedule, LinearSchedule

from crowdnav_env.config import CrowdNavConfig
from seqgail_algo.common.config import LearnerConfig
from seqgail_algo.common.world import check_world, world_of
from seqgail_algo.models import shipped_file

#: The attribute (and, with ``.pth``, the zip entry) that holds the spec.
SPEC = "_saved_spec"
#: The attribute holding the CrowdNav config a model was trained in (None: another env).
WORLD = "_trained_world"
#: Largest uncompressed zip entry a load reads (also each record inside a torch entry). The
#: largest entry of this package's models is 0.65 MB (the Adam moments of SeqGAIL's
#: discriminator; with the default sizes a whole saved model is at most 2.2 MB, 0.32 MB slim):
#: a wide margin for larger networks, far below a zip bomb's gigabytes.
MAX_ENTRY_BYTES = 128 * 2**20
#: Largest total a load decompresses from one file (every entry, torch records included), and
#: the largest file it reads.
MAX_TOTAL_BYTES = 512 * 2**20
#: Version of the spec's layout.
SPEC_FORMAT = 1
_NUMERIC_KINDS = "biuf"  # numpy dtype kinds an array may have (no objects)


class SavedSpec:
    """The spec as SB3 saves extra state: an object with ``state_dict`` / ``load_state_dict``
    (named in ``_get_torch_save_params``) whose state is ``{"json": <the spec's JSON text>}``."""

    def __init__(self, text: str) -> None:
        self.text = text

    def state_dict(self) -> dict[str, str]:
        return {"json": self.text}

    def load_state_dict(self, state: dict[str, Any], strict: bool = True) -> None:
        self.text = _spec_text(state)


class _Unencodable(TypeError):
    """A value the spec cannot describe (SB3 then only pickles it)."""


# ----------------------------------------------------------------------------- classes
@functools.cache
def _builtin_safe_classes() -> dict[str, type]:
    from sb3_contrib.common.maskable.buffers import (
        MaskableDictRolloutBuffer,
        MaskableRolloutBuffer,
    )
    from sb3_contrib.common.maskable.policies import (
        MaskableActorCriticPolicy,
        MaskableMultiInputActorCriticPolicy,
    )
    from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
    from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from seqgail_algo.common.extractors import CostmapExtractor

    classes: list[type] = [
        MaskableActorCriticPolicy,
        MaskableMultiInputActorCriticPolicy,
        ActorCriticPolicy,
        MultiInputActorCriticPolicy,
        FlattenExtractor,
        CostmapExtractor,
        RolloutBuffer,  # PPO's rollout_buffer_class
        DictRolloutBuffer,
        MaskableRolloutBuffer,
        MaskableDictRolloutBuffer,
        *(getattr(th.nn, n) for n in ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU")),
        *(getattr(th.nn, n) for n in ("Sigmoid", "Identity")),
        *(getattr(th.optim, n) for n in ("Adam", "AdamW", "SGD", "RMSprop")),
    ]
    return {_class_name(c): c for c in classes}


_REGISTERED: dict[str, type] = {}


def _class_name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def register_safe_class(cls: type) -> type:
    """Let a safe load rebuild ``cls`` (e.g. your own policy class) from its name; returns
    ``cls`` (usable as a class decorator). Register it before saving and before loading."""
    if not isinstance(cls, type):
        raise TypeError(f"register_safe_class takes a class, got {cls!r}")
    _REGISTERED[_class_name(cls)] = cls
    return cls


def safe_classes() -> dict[str, type]:
    """The classes a safe load rebuilds from their ``module.qualname``: SB3's policies, this
    package's extractors, torch activations and optimisers, and :func:`register_safe_class`'s
    (the learners register their own policies, e.g. SeqGAIL's, where they define them)."""
    return {**_builtin_safe_classes(), **_REGISTERED}


# ---------------------------------------------------------------------- encode / decode
def _array(a: np.ndarray) -> dict[str, Any]:
    if a.dtype.kind not in _NUMERIC_KINDS:
        raise _Unencodable(f"an array of dtype {a.dtype}")
    return {"tag": "ndarray", "dtype": a.dtype.str, "shape": list(a.shape), "data": a.tolist()}


def encode(value: Any) -> Any:
    """``value`` as JSON-able data that :func:`decode` rebuilds; raises ``TypeError`` for a
    type the spec does not know."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, tuple):
        return {"tag": "tuple", "items": [encode(v) for v in value]}
    if isinstance(value, collections.deque):
        return {"tag": "deque", "maxlen": value.maxlen, "items": [encode(v) for v in value]}
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise _Unencodable("a dict with non-str keys")
        return {"tag": "dict", "items": {k: encode(v) for k, v in value.items()}}
    if isinstance(value, slice):
        parts = (value.start, value.stop, value.step)
        if not all(p is None or isinstance(p, int) for p in parts):
            raise _Unencodable(f"a slice of non-ints {value}")
        return {"tag": "slice", "start": parts[0], "stop": parts[1], "step": parts[2]}
    if isinstance(value, np.ndarray):
        return _array(value)
    if isinstance(value, np.generic):
        return {"tag": "scalar", "array": _array(np.asarray(value))}
    if isinstance(value, spaces.Box):
        return {"tag": "Box", "low": _array(value.low), "high": _array(value.high)}
    if isinstance(value, spaces.Discrete):
        return {"tag": "Discrete", "n": int(value.n), "start": int(value.start)}
    if isinstance(value, spaces.MultiDiscrete):
        return {"tag": "MultiDiscrete", "nvec": _array(value.nvec)}
    if isinstance(value, spaces.MultiBinary):
        return {"tag": "MultiBinary", "n": encode(value.n)}
    if isinstance(value, spaces.Dict):
        return {"tag": "DictSpace", "spaces": {k: encode(s) for k, s in value.spaces.items()}}
    if isinstance(value, CrowdNavConfig):
        return {"tag": "CrowdNavConfig", "fields": encode(dataclasses.asdict(value))}
    if isinstance(value, LearnerConfig):
        return {
            "tag": "LearnerConfig",
            "class": _class_name(type(value)),
            "parts": encode(value.to_dict()),
        }
    if isinstance(value, FloatSchedule):
        return {"tag": "FloatSchedule", "schedule": encode(value.value_schedule)}
    if isinstance(value, ConstantSchedule):
        return {"tag": "ConstantSchedule", "val": encode(value.val)}
    if isinstance(value, LinearSchedule):
        return {
            "tag": "LinearSchedule",
            "start": encode(value.start),
            "end": encode(value.end),
            "end_fraction": encode(value.end_fraction),
        }
    if isinstance(value, type):
        name = _class_name(value)
        if safe_classes().get(name) is not value:
            raise _Unencodable(f"class {name} (see register_safe_class)")
        return {"tag": "class", "name": name}
    raise _Unencodable(f"a {type(value).__module__}.{type(value).__qualname__}")


def _need(ok: bool, what: str) -> None:
    if not ok:
        raise ValueError(f"bad spec entry: {what}")


def _int(v: Any, what: str) -> int:
    _need(isinstance(v, int) and not isinstance(v, bool), f"{what} must be an int, got {v!r}")
    return int(v)


def _number(v: Any, what: str) -> float:
    _need(isinstance(v, int | float) and not isinstance(v, bool), f"{what} must be a number")
    return float(v)


def _decode_array(e: Any) -> np.ndarray:
    _need(isinstance(e, dict) and e.get("tag") == "ndarray", "expected an ndarray")
    dtype = np.dtype(str(e["dtype"]))
    _need(dtype.kind in _NUMERIC_KINDS, f"array dtype {dtype} is not numeric")
    shape = e["shape"]
    _need(isinstance(shape, list), "array shape must be a list")
    return np.array(e["data"], dtype=dtype).reshape([_int(s, "a dimension") for s in shape])


def _decode_slice(e: dict[str, Any]) -> slice:
    start, stop, step = (None if e[k] is None else _int(e[k], k) for k in ("start", "stop", "step"))
    return slice(start, stop, step)


def _decode_box(e: dict[str, Any]) -> spaces.Box:
    low, high = _decode_array(e["low"]), _decode_array(e["high"])
    _need(low.shape == high.shape and low.dtype == high.dtype, "Box bounds differ in shape")
    return spaces.Box(low=low, high=high, dtype=low.dtype)


def _decode_class(e: dict[str, Any]) -> type:
    known = safe_classes()
    name = e["name"]
    if name not in known:
        raise ValueError(
            f"class {name!r} is not one a safe load rebuilds; known: {sorted(known)} "
            "(see seqgail_algo.common.saving.register_safe_class)"
        )
    return known[name]


def _decode_dict(e: dict[str, Any]) -> dict[str, Any]:
    items = e["items"]
    _need(isinstance(items, dict), "dict items")
    return {str(k): decode(v) for k, v in items.items()}


def _decode_deque(e: dict[str, Any]) -> collections.deque:
    maxlen = e["maxlen"]
    return collections.deque(
        [decode(v) for v in e["items"]], None if maxlen is None else _int(maxlen, "maxlen")
    )


def _decode_learner_config(e: dict[str, Any]) -> LearnerConfig:
    cls = safe_classes().get(e["class"])
    _need(
        isinstance(cls, type) and issubclass(cls, LearnerConfig),
        f"{e['class']!r} is not a registered learner config",
    )
    return cls.from_dict(_decode_dict(e["parts"]))  # type: ignore[union-attr]


def _decode_schedule(e: dict[str, Any]) -> FloatSchedule:
    inner = decode(e["schedule"])
    _need(isinstance(inner, ConstantSchedule | LinearSchedule), "FloatSchedule's schedule")
    return FloatSchedule(inner)


#: tag -> how a spec entry is rebuilt (nothing else is ever built from a file).
DECODERS: dict[str, Callable[[dict[str, Any]], Any]] = {
    "tuple": lambda e: tuple(decode(v) for v in e["items"]),
    "dict": _decode_dict,
    "deque": _decode_deque,
    "slice": _decode_slice,
    "ndarray": _decode_array,
    "scalar": lambda e: _decode_array(e["array"])[()],
    "Box": _decode_box,
    "Discrete": lambda e: spaces.Discrete(_int(e["n"], "n"), start=_int(e["start"], "start")),
    "MultiDiscrete": lambda e: spaces.MultiDiscrete(_decode_array(e["nvec"])),
    "MultiBinary": lambda e: spaces.MultiBinary(decode(e["n"])),
    "DictSpace": lambda e: spaces.Dict({k: decode(s) for k, s in e["spaces"].items()}),
    "CrowdNavConfig": lambda e: CrowdNavConfig.from_kwargs(_decode_dict(e["fields"])),
    "LearnerConfig": _decode_learner_config,
    "FloatSchedule": _decode_schedule,
    "ConstantSchedule": lambda e: ConstantSchedule(_number(e["val"], "val")),
    "LinearSchedule": lambda e: LinearSchedule(
        _number(e["start"], "start"),
        _number(e["end"], "end"),
        _number(e["end_fraction"], "end_fraction"),
    ),
    "class": _decode_class,
}


def decode(entry: Any) -> Any:
    """The value :func:`encode` described (``ValueError`` for anything else)."""
    if entry is None or isinstance(entry, bool | int | float | str):
        return entry
    if isinstance(entry, list):
        return [decode(v) for v in entry]
    _need(isinstance(entry, dict) and entry.get("tag") in DECODERS, f"unknown entry {entry!r}")
    try:
        return DECODERS[entry["tag"]](entry)
    except (KeyError, TypeError, AttributeError, AssertionError) as e:  # gymnasium asserts
        raise ValueError(f"bad spec entry {entry['tag']}: {e!r}") from e


# ------------------------------------------------------------------------ saving side
def attach_spec(model: Any, excluded: Iterable[str]) -> None:
    """Describe as plain data every attribute of ``model`` that SB3's ``save`` will pickle
    (not in ``excluded`` nor a state dict, not JSON-able) and keep it as ``model._saved_spec``,
    which :func:`spec_names` then names for ``_get_torch_save_params``. Call it from
    ``_excluded_save_params`` (SB3 calls that only in ``save``, before writing anything);
    attributes it cannot describe are still saved (pickled) with a warning, and loading the
    file then needs ``trusted=True``."""
    skip = {*excluded, SPEC}
    skip.update(name.split(".")[0] for name in model._get_torch_save_params()[0])
    objects, left = {}, []
    for key, value in vars(model).items():
        if key in skip or is_json_serializable(value):
            continue
        try:
            objects[key] = encode(value)
        except _Unencodable as e:
            left.append(f"{key} ({e})")
    if left:
        warnings.warn(
            f"{type(model).__name__}.save pickles {', '.join(left)}: loading the file will "
            "need trusted=True",
            stacklevel=3,
        )
    text = json.dumps({"format": SPEC_FORMAT, "objects": objects})
    model.__dict__[SPEC] = SavedSpec(text)


def spec_names(model: Any) -> list[str]:
    """``[SPEC]`` when ``model`` has a spec (to add to ``_get_torch_save_params``'s state
    dicts), else ``[]`` (a model loaded from a zip without one)."""
    return [SPEC] if isinstance(vars(model).get(SPEC), SavedSpec) else []


# ----------------------------------------------------------------------- loading side
def _spec_text(state: Any) -> str:
    if not (isinstance(state, dict) and isinstance(state.get("json"), str)):
        raise ValueError(f"{SPEC}.pth is not a spec (a dict with its JSON text)")
    return str(state["json"])


def _too_big(what: Any, detail: str, limit: int) -> ValueError:
    return ValueError(
        f"{what} {detail}, more than a load reads ({limit / 2**20:g} MiB, "
        "seqgail_algo.common.saving.MAX_ENTRY_BYTES / MAX_TOTAL_BYTES): it is damaged or "
        "crafted (a zip bomb), not a saved model"
    )


def check_sizes(buffer: io.BytesIO, what: Any) -> None:
    """``ValueError`` unless every entry of the zip in ``buffer`` (and every record of a zip
    inside it, as torch's ``.pth`` entries are) expands to at most :data:`MAX_ENTRY_BYTES`,
    and all of them to at most :data:`MAX_TOTAL_BYTES`. The declared sizes are checked first,
    then each entry is decompressed in pieces and counted, never kept whole beyond the limit
    (a header can lie). A buffer that is not a zip is left to its reader."""
    total = 0

    def walk(data: io.BytesIO, depth: int) -> None:
        nonlocal total
        if not zipfile.is_zipfile(data):
            return
        with zipfile.ZipFile(data) as archive:
            infos = archive.infolist()
            for info in infos:
                if info.file_size > MAX_ENTRY_BYTES:
                    raise _too_big(
                        what,
                        f"has an entry {info.filename!r} of {info.file_size:,} B",
                        MAX_ENTRY_BYTES,
                    )
            declared = sum(i.file_size for i in infos)
            if total + declared > MAX_TOTAL_BYTES:
                raise _too_big(what, f"expands to {total + declared:,} B", MAX_TOTAL_BYTES)
            for info in infos:
                nested = depth == 0 and info.filename.endswith((".pth", ".pt"))
                kept, size = io.BytesIO() if nested else None, 0
                with archive.open(info) as f:
                    while piece := f.read(2**20):
                        size += len(piece)
                        total += len(piece)
                        if size > MAX_ENTRY_BYTES or total > MAX_TOTAL_BYTES:
                            raise _too_big(
                                what,
                                f"has an entry {info.filename!r} that expands further than "
                                "it declares",
                                MAX_ENTRY_BYTES if size > MAX_ENTRY_BYTES else MAX_TOTAL_BYTES,
                            )
                        if kept is not None:
                            kept.write(piece)
                if kept is not None:
                    walk(kept, depth + 1)

    try:
        walk(buffer, 0)
    except (zipfile.BadZipFile, EOFError, zlib.error, NotImplementedError) as e:
        raise ValueError(
            f"{what} is not a readable zip file (truncated, or not a saved model: {e})"
        ) from e
    finally:
        buffer.seek(0)


def read_limited(path: str | os.PathLike | io.BufferedIOBase, suffix: str = "zip") -> io.BytesIO:
    """The whole file (at most :data:`MAX_TOTAL_BYTES`), found as SB3 finds it (``.suffix``
    appended when missing), its sizes checked by :func:`check_sizes`."""
    if isinstance(path, str | os.PathLike):
        p = os.fspath(path)
        if not os.path.exists(p) and not os.path.exists(f"{p}.{suffix}"):
            raise FileNotFoundError(f"no model file {p}")
    file = open_path(path, "r", suffix=suffix)  # type: ignore[arg-type]
    what = os.fspath(path) if isinstance(path, str | os.PathLike) else "the file"
    buffer = io.BytesIO()
    try:
        while piece := file.read(2**20):
            buffer.write(piece)
            if buffer.tell() > MAX_TOTAL_BYTES:
                raise _too_big(what, "is larger", MAX_TOTAL_BYTES)
    finally:
        if not isinstance(path, io.BufferedIOBase):
            file.close()
    check_sizes(buffer, what)
    return buffer


def _needs_trust(cls: type, what: str, keys: Iterable[str], why: str) -> ValueError:
    return ValueError(
        f"loading {what} would unpickle {sorted(keys)}, and unpickling can run code from the "
        f"file; {why}. Load it only if you trust where it came from, with "
        f"{cls.__name__}.load(path, trusted=True) or the command line's --trusted (saving it "
        "again then writes a file that loads without it)"
    )


def safe_load_arguments(
    cls: type,
    path: str | os.PathLike | io.BufferedIOBase,
    custom_objects: dict[str, Any] | None,
    trusted: bool,
) -> tuple[io.BytesIO, dict[str, Any] | None, dict[str, Any]]:
    """What a ``load`` passes on to SB3's: the file (read once, into memory), the
    ``custom_objects`` and the extra keyword arguments (the spec, so that SB3's
    ``set_parameters`` finds the object its ``_saved_spec.pth`` is loaded into).

    Unless ``trusted``, ``custom_objects`` then holds every pickled entry of ``data``,
    rebuilt from the spec (the caller's own ``custom_objects`` win), so SB3 unpickles nothing.

    :raises ValueError: not a zip, a bad spec, or (unless ``trusted``) a pickled entry that
        neither the spec nor ``custom_objects`` provides.
    """
    what = str(path) if isinstance(path, str | os.PathLike) else "the file"
    buffer = read_limited(path)
    try:
        with zipfile.ZipFile(buffer) as archive:
            names = archive.namelist()
            if "data" not in names:
                raise ValueError(
                    f"{what} has no 'data' entry: it is truncated or not a saved model"
                )
            data = _json(archive.read("data"), what, "'data' entry")
            text = None
            if f"{SPEC}.pth" in names:
                with archive.open(f"{SPEC}.pth") as f, unpickling_refused(cls, what):
                    text = _spec_text(th.load(f, map_location="cpu", weights_only=True))
    except (zipfile.BadZipFile, EOFError) as e:
        raise ValueError(
            f"{what} is not a readable zip file (truncated, or not a saved model)"
        ) from e
    buffer.seek(0)
    extra = {} if text is None else {SPEC: SavedSpec(text)}
    if not isinstance(data, dict):
        raise ValueError(f"{what}'s 'data' entry is not a JSON object")
    if trusted:
        return buffer, custom_objects, extra
    given = dict(custom_objects or {})
    pickled = {
        k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v and k not in given
    }
    if not pickled:
        return buffer, given, extra
    if text is None:
        raise _needs_trust(
            cls,
            what,
            pickled,
            "it holds no plain description of them (it was saved by an "
            "earlier version of this package or by other code)",
        )
    spec = _json(text, what, "spec")
    if not (isinstance(spec, dict) and spec.get("format") == SPEC_FORMAT):
        raise ValueError(f"{what}'s spec has an unknown format (not {SPEC_FORMAT})")
    objects = spec.get("objects")
    if not isinstance(objects, dict):
        raise ValueError(f"{what}'s spec has no 'objects' mapping")
    unknown = pickled - set(objects)
    if unknown:
        raise _needs_trust(cls, what, unknown, "its plain data does not describe them")
    rebuilt = {}
    for key in sorted(pickled):
        try:
            rebuilt[key] = decode(objects[key])
        except RecursionError:
            raise ValueError(f"{what}: the plain data of {key!r} is nested too deeply") from None
        except ValueError as e:
            raise ValueError(f"{what}: cannot rebuild {key!r} from its plain data: {e}") from e
    _check_kind(cls, what, rebuilt.get("policy_class"))
    return buffer, {**rebuilt, **given}, extra


def _json(raw: str | bytes, what: Any, part: str) -> Any:
    """``raw`` parsed as JSON; ``ValueError`` (one line) when it is not, or nests too deeply."""
    try:
        return json.loads(raw)
    except RecursionError:
        raise ValueError(f"{what}'s {part} is nested too deeply to be a saved model") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{what}'s {part} is not JSON ({e})") from None


def one_line(e: BaseException, limit: int = 300) -> str:
    """``e``'s message on one line (torch's state-dict errors span many), cut at ``limit``."""
    text = " ".join(str(e).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _check_kind(cls: type, what: str, policy_class: Any) -> None:
    """``ValueError`` when a file's policy class is none of ``cls``'s (a model of another
    kind, e.g. a BC zip given to ``SeqGAIL.load``): its ``loadable_policies`` when it has
    them (GAIL's two generators), else its ``policy_aliases``."""
    aliases = getattr(cls, "policy_aliases", None)
    if not aliases or not isinstance(policy_class, type):
        return
    bases = tuple(getattr(cls, "loadable_policies", None) or set(aliases.values()))
    if not issubclass(policy_class, bases):
        names = sorted(b.__name__ for b in bases)
        raise ValueError(
            f"{what} holds a model of another kind (its policy is {policy_class.__name__}); "
            f"{cls.__name__}.load reads models whose policy is one of {names}: load it with "
            "the class that saved it"
        )


@contextlib.contextmanager
def unpickling_refused(cls: type, what: Any) -> Iterator[None]:
    """Turn torch's refusal of a ``.pth`` entry holding more than tensors and plain data
    (``torch.load(weights_only=True)``) into a ``ValueError`` naming the file."""
    try:
        yield
    except pickle.UnpicklingError as e:
        raise ValueError(
            f"{what} holds a torch entry with objects other than tensors and plain data, "
            f"which {cls.__name__}.load never unpickles (torch.load(weights_only=True)): {e}"
        ) from e


SelfSafe = TypeVar("SelfSafe", bound="SafeLoadingAlgorithm")


class SafeLoadingAlgorithm(BaseAlgorithm):
    """An SB3 algorithm whose :meth:`load` runs no code from the file (SeqGAIL, BC, GAIL);
    subclasses write the plain data with :func:`attach_spec` in ``_excluded_save_params`` and
    :func:`spec_names` in ``_get_torch_save_params``."""

    @classmethod
    def load(
        cls: type[SelfSafe],
        path: str | os.PathLike | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        trusted: bool = False,
        allow_other_world: bool = False,
        **kwargs: Any,
    ) -> SelfSafe:
        """SB3's ``load``, without running code from the file: the zip's pickled entries
        (spaces, policy class, schedule, ...) are rebuilt from the plain data ``save`` also
        writes (this module), never unpickled.

        :param trusted: unpickle the zip's pickled entries, as SB3 does: needed for zips saved
            by earlier versions of this package or by other code. Unpickling can run any
            code: only for files you trust.
        :param path: the file, or a shipped model's name (``"crowdnav/room/seqgail"``,
            :mod:`seqgail_algo.models`) when no file has that name.
        :param allow_other_world: accept an ``env`` whose CrowdNav world (the config's
            :data:`~crowdnav_env.config.WORLD_FIELDS`: scenario, crowd, robot, lattice)
            differs from the one the model was trained in (default: ``ValueError``).
        :raises ValueError: (unless ``trusted``) the zip holds a pickled entry that its plain
            data does not describe; the file is larger than the limits (:func:`check_sizes`),
            damaged or of another kind of model; ``env`` is another world; ``path`` has the
            form of a shipped model's name but is neither a file nor shipped, or is a shipped
            model of another class.
        """
        path = shipped_file(path, cls)  # a shipped model's name: its file
        file, objects, spec = safe_load_arguments(cls, path, custom_objects, trusted)
        what = os.fspath(path) if isinstance(path, str | os.PathLike) else "the file"
        with unpickling_refused(cls, what):
            try:
                model = super().load(
                    file, env, device, objects, print_system_info, force_reset, **spec, **kwargs
                )
            except (KeyError, RuntimeError) as e:  # SB3's set_parameters, load_state_dict
                raise ValueError(
                    f"{what} does not fit {cls.__name__} ({type(e).__name__}: {one_line(e)}): it "
                    "is damaged or a model of another kind; load it with the class that saved it"
                ) from e
        if env is not None and not allow_other_world:
            check_world(model._world_trained_in(), model.env)
        return model

    def _world_trained_in(self) -> CrowdNavConfig | Mapping[str, Any] | None:
        """The CrowdNav world this model was trained in (:data:`WORLD`), or None."""
        return vars(self).get(WORLD)

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """SB3's ``save``, recording first (as :data:`WORLD`) the CrowdNav world of the env,
        or, without one, the world the model was loaded with."""
        world = world_of(self.env)
        self.__dict__[WORLD] = world if world is not None else vars(self).get(WORLD)
        super().save(path, exclude, include)
