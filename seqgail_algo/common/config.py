"""Frozen, validated learner configs made of parts, with the env's discipline
(:class:`crowdnav_env.config.CrowdNavConfig`): one object serves a learner's constructor, its
``configure()``, its save format, the benchmark's budgets and tuning's search space.

A part is a frozen dataclass of :func:`setting` fields; a config is a frozen dataclass of
parts (:class:`LearnerConfig`), whose field names are unique across its parts, so a flat
keyword (``n_rollouts=4``) names exactly one field. Every error is reported at once, with
the valid names.

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Steps(ConfigPart):
...     epochs: int = setting(10, Int(0), "passes over the data")
>>> @dataclass(frozen=True)
... class Demo(LearnerConfig):
...     steps: Steps = Steps()
>>> Demo.from_kwargs(epochs=3).steps.epochs
3
>>> Demo.from_kwargs(epoch=3)
Traceback (most recent call last):
...
ValueError: invalid Demo: unknown setting 'epoch'; valid: ['epochs']
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Hashable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np

SelfConfig = TypeVar("SelfConfig", bound="LearnerConfig")
SelfConfigured = TypeVar("SelfConfigured", bound="Configured")
#: Each config class's ``{setting: part}`` (:meth:`LearnerConfig.owners`), made once.
_OWNERS: dict[type, Mapping[str, str]] = {}


def _is_int(v: Any) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_)


def _is_real(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(
        v, bool | np.bool_
    )


@dataclass(frozen=True)
class Int:
    """An int >= ``low`` (``optional``: or None)."""

    low: int
    optional: bool = False

    def error(self, v: Any) -> str | None:
        if (v is None and self.optional) or (_is_int(v) and v >= self.low):
            return None
        return f"an int >= {self.low}" + (" or None" if self.optional else "")


@dataclass(frozen=True)
class Real:
    """A finite number in an interval (``None`` bound: unbounded; ``*_open``: excluded);
    ``none``: also None, meaning that text."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    none: str | None = None

    def error(self, v: Any) -> str | None:
        if v is None and self.none is not None:
            return None
        ok = _is_real(v) and math.isfinite(v)
        if ok and self.low is not None:
            ok = v > self.low if self.low_open else v >= self.low
        if ok and self.high is not None:
            ok = v < self.high if self.high_open else v <= self.high
        return None if ok else self.text()

    def text(self) -> str:
        if self.low is not None and self.high is not None:
            lo, hi = "(" if self.low_open else "[", ")" if self.high_open else "]"
            out = f"in {lo}{self.low:g}, {self.high:g}{hi}"
        elif self.low is not None:
            out = f"> {self.low:g}" if self.low_open else f"a finite number >= {self.low:g}"
        else:
            out = "a finite number"
        return out + ("" if self.none is None else f" or None ({self.none})")


@dataclass(frozen=True)
class Flag:
    """True or False."""

    def error(self, v: Any) -> str | None:
        return None if isinstance(v, bool | np.bool_) else "True or False"


@dataclass(frozen=True)
class Choice:
    """One of ``options``."""

    options: tuple[Any, ...]

    def error(self, v: Any) -> str | None:
        ok = isinstance(v, Hashable) and v in self.options
        return None if ok else f"one of {list(self.options)}"


@dataclass(frozen=True)
class Ints:
    """A non-empty sequence of ints >= ``low`` (a list or tuple)."""

    low: int

    def error(self, v: Any) -> str | None:
        ok = isinstance(v, list | tuple) and len(v) > 0
        ok = ok and all(_is_int(x) and x >= self.low for x in v)
        return None if ok else f"a non-empty list of ints >= {self.low}"


Check = Int | Real | Flag | Choice | Ints


def setting(default: Any, check: Check, doc: str, configurable: bool = True) -> Any:
    """A config field: its default, its rule, its one-line meaning (for the docs' settings table),
    and whether ``configure()`` may change it on a built model."""
    return dataclasses.field(
        default=default, metadata={"check": check, "doc": doc, "configurable": configurable}
    )


@dataclass(frozen=True)
class ConfigPart:
    """A group of settings (subclass as a frozen dataclass of :func:`setting` fields)."""

    def errors(self) -> Iterator[str]:
        """``"name must be ..., got value"`` for every setting that breaks its rule."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            why = f.metadata["check"].error(v)
            if why is not None:
                yield f"{f.name} must be {why}, got {v!r}"


@dataclass(frozen=True)
class LearnerConfig:
    """A learner's settings as parts (subclass as a frozen dataclass of :class:`ConfigPart`
    fields with default instances). Built by :meth:`from_kwargs` (flat names) or
    :meth:`from_dict` (its :meth:`to_dict`), both validated; read a setting with
    :meth:`get` or through its part."""

    #: Which learner, for messages.
    learner: ClassVar[str] = ""

    def __post_init__(self) -> None:
        errors = list(self.errors())
        if errors:
            raise ValueError(f"invalid {self._name()}: " + "; ".join(errors))

    def errors(self) -> Iterator[str]:
        """Every broken rule: each setting's, then :meth:`joint_errors`."""
        for part in self._parts():
            yield from part.errors()
        yield from self.joint_errors()

    def joint_errors(self) -> Iterator[str]:
        """Rules on several settings together (override; none by default)."""
        return iter(())

    @classmethod
    def _name(cls) -> str:
        return cls.learner or cls.__name__

    def _parts(self) -> Iterator[ConfigPart]:
        for f in dataclasses.fields(self):
            yield getattr(self, f.name)

    @classmethod
    def part_types(cls) -> dict[str, type[ConfigPart]]:
        """``{part name: part class}`` in declaration order."""
        return {f.name: type(f.default) for f in dataclasses.fields(cls)}  # type: ignore[misc]

    @classmethod
    def owners(cls) -> Mapping[str, str]:
        """``{setting: the part it belongs to}`` for every setting (computed once per class:
        a model reads its settings through it)."""
        found = _OWNERS.get(cls)
        if found is None:
            parts = cls.part_types().items()
            owned = {f.name: part for part, typ in parts for f in dataclasses.fields(typ)}
            found = _OWNERS[cls] = types.MappingProxyType(owned)
        return found

    @classmethod
    def names(cls) -> list[str]:
        """Every setting's name, in declaration order."""
        return list(cls.owners())

    @classmethod
    def configurable(cls) -> frozenset[str]:
        """The settings ``configure()`` may change on a built model."""
        return frozenset(
            f.name
            for typ in cls.part_types().values()
            for f in dataclasses.fields(typ)
            if f.metadata["configurable"]
        )

    @classmethod
    def from_kwargs(cls: type[SelfConfig], **settings: Any) -> SelfConfig:
        """The defaults with ``settings`` (flat names); every error at once."""
        return cls().replace(**settings)

    def replace(self: SelfConfig, **settings: Any) -> SelfConfig:
        """A copy with ``settings`` (flat names) changed, validated; ``ValueError`` listing
        every unknown name (with the valid ones) and every bad value at once."""
        owners = self.owners()
        unknown = sorted(set(settings) - set(owners))
        errors = []
        if unknown:
            names = ", ".join(repr(k) for k in unknown)
            errors.append(
                f"unknown setting{'s' * (len(unknown) > 1)} {names}; valid: {sorted(owners)}"
            )
        parts: dict[str, dict[str, Any]] = {}
        for k, v in settings.items():
            if k in owners:
                parts.setdefault(owners[k], {})[k] = v
        new = object.__new__(type(self))  # built unchecked, then checked once, whole
        for f in dataclasses.fields(self):
            part = getattr(self, f.name)
            if f.name in parts:
                part = dataclasses.replace(part, **parts[f.name])
            object.__setattr__(new, f.name, part)
        errors += new.errors()
        if errors:
            raise ValueError(f"invalid {self._name()}: " + "; ".join(errors))
        return new

    def get(self, name: str) -> Any:
        """The value of the setting ``name`` (``KeyError`` for another name)."""
        return getattr(getattr(self, self.owners()[name]), name)

    def flat(self) -> dict[str, Any]:
        """``{setting: value}`` of every setting."""
        return {k: self.get(k) for k in self.owners()}

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """``{part: {setting: value}}``: plain data (what a save file holds)."""
        return {f.name: dataclasses.asdict(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls: type[SelfConfig], data: Mapping[str, Any]) -> SelfConfig:
        """The config :meth:`to_dict` wrote (parts or settings it lacks keep their defaults;
        unknown ones raise)."""
        if not isinstance(data, Mapping):
            raise ValueError(f"a {cls._name()} config is a dict of parts, got {data!r}")
        unknown = sorted(set(data) - set(cls.part_types()))
        if unknown:
            raise ValueError(
                f"invalid {cls._name()}: unknown part(s) {unknown}; valid: {list(cls.part_types())}"
            )
        flat: dict[str, Any] = {}
        for part, values in data.items():
            if not isinstance(values, Mapping):
                raise ValueError(f"invalid {cls._name()}: part {part!r} is not a dict")
            flat.update(values)
        return cls.from_kwargs(**flat)

    def differences(self, other: LearnerConfig) -> dict[str, tuple[Any, Any]]:
        """``{setting: (ours, theirs)}`` where ``other`` differs."""
        ours, theirs = self.flat(), other.flat()
        return {k: (v, theirs[k]) for k, v in ours.items() if theirs.get(k) != v}

    @classmethod
    def markdown(cls) -> str:
        """The docs' table of this learner's settings: part, name, default, meaning."""
        rows = ["| part | setting | default | meaning |", "|---|---|---|---|"]
        for part, typ in cls.part_types().items():
            for f in dataclasses.fields(typ):
                doc = " ".join(f.metadata["doc"].split()).replace("``", "`").replace("|", "\\|")
                rows.append(f"| {part} | `{f.name}` | `{f.default!r}` | {doc} |")
        return "\n".join(rows)


class Configured:
    """Mixin of a learner whose settings are one :class:`LearnerConfig` in ``self.config``
    (put it before the SB3 base class). A setting reads as an attribute (``model.n_epochs``);
    assigning one raises (:meth:`configure` replaces the configurable ones, validated); after
    SB3's ``load`` filled the instance, :meth:`_adopt_config` rebuilds the config from the
    saved one, settings saved as attributes of their own (zips from before the configs) and
    ``load``'s keywords."""

    #: The learner's config class (set by each learner).
    config_class: ClassVar[type[LearnerConfig]]
    config: Any  # the learner's config_class instance
    _setting_names: ClassVar[frozenset[str]] = frozenset()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "config_class" in cls.__dict__:
            cls._setting_names = frozenset(cls.config_class.names())

    def __getattr__(self, name: str) -> Any:
        config = self.__dict__.get("config")
        if name in self._setting_names and isinstance(config, LearnerConfig):
            return config.get(name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __setattr__(self, name: str, value: Any) -> None:
        if name in self._setting_names:
            raise AttributeError(
                f"{name} is a setting of the model's config: model.configure({name}=...)"
            )
        super().__setattr__(name, value)

    def configure(self: SelfConfigured, **settings: Any) -> SelfConfigured:
        """Change configurable settings of this model, validated (``ValueError`` naming the
        unknown or unchangeable ones, or a bad value; the model is then left unchanged)."""
        allowed = self.config_class.configurable()
        refused = sorted(set(settings) - allowed)
        if refused:
            raise ValueError(f"cannot configure {refused}; configurable: {sorted(allowed)}")
        self.config = self.config.replace(**settings)
        return self

    def _adopt_config(self) -> None:
        state = self.__dict__
        config = state.get("config")
        if isinstance(config, Mapping):
            config = self.config_class.from_dict(config)
        elif not isinstance(config, self.config_class):
            config = self.config_class()
        flat = {k: state.pop(k) for k in list(state) if k in self._setting_names}
        state["config"] = config.replace(**flat)
