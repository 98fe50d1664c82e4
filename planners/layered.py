"""Layered settings: a dataclass that remembers which fields its caller set.

A planner preset is a *default* the user's settings layer on (STYLE: config in layers, as
highway-env's ``default_config()`` + ``configure()``). For that, a settings object must know
which of its fields were given explicitly and which are defaults::

    RaltperConfig(alpha=0.05).explicit_fields          # frozenset({'alpha'})
    RaltperConfig(alpha=0.05).layered_on(preset)        # the preset, with α = 0.05

Derive a config with :meth:`LayeredConfig.replace` (it keeps the record and adds the changed
fields). ``dataclasses.replace`` passes every field to the constructor, so its result counts
every field as set.

:class:`LayeredConfig` also gives every settings dataclass a checked :meth:`~LayeredConfig.
from_dict` (unknown keys name the valid ones; nested settings from nested dicts) and a
type check of every field against its annotation (:meth:`~LayeredConfig._check_types`), so a
wrong type is refused at construction with a message that names the field.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin

import numpy as np

__all__ = ["LayeredConfig"]

C = TypeVar("C", bound="LayeredConfig")


class LayeredConfig:
    """Mixin for ``@dataclass`` settings: explicit-field record, layering, checked dicts."""

    _explicit: frozenset[str]

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        self = super().__new__(cls)
        names = [f.name for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
        object.__setattr__(self, "_explicit", frozenset(names[: len(args)]) | frozenset(kwargs))
        return self

    # ------------------------------------------------------------------ the record
    @property
    def explicit_fields(self) -> frozenset[str]:
        """Names of the fields the caller set (constructor, :meth:`replace`, :meth:`from_dict`)."""
        return self._explicit

    def overrides(self) -> dict[str, Any]:
        """The explicitly set fields and their values (nested settings as their overrides)."""
        out: dict[str, Any] = {}
        for name in sorted(self._explicit):
            value = getattr(self, name)
            out[name] = value.overrides() if isinstance(value, LayeredConfig) else value
        return out

    def replace(self: C, **changes: Any) -> C:
        """A copy with ``changes``; the changed fields join the explicit ones."""
        new = dataclasses.replace(self, **changes)  # type: ignore[type-var]
        object.__setattr__(new, "_explicit", self._explicit | frozenset(changes))
        return new

    def layered_on(self: C, base: C) -> C:
        """``base`` with this object's explicit fields on top.

        Nested settings layer recursively and dict-valued fields merge key by key (the
        user's keys win), so overriding one IPOPT option or one tracker keyword keeps the
        preset's others. The result's explicit fields are both objects' explicit fields.
        """
        if type(base) is not type(self):
            raise TypeError(
                f"cannot layer {type(self).__name__} on {type(base).__name__}: same type needed"
            )
        changes: dict[str, Any] = {}
        for name in self._explicit:
            mine, theirs = getattr(self, name), getattr(base, name)
            if isinstance(mine, LayeredConfig) and type(mine) is type(theirs):
                changes[name] = mine.layered_on(theirs)
            elif isinstance(mine, dict) and isinstance(theirs, dict):
                changes[name] = {**theirs, **mine}
            else:
                changes[name] = mine
        return base.replace(**changes)

    # ------------------------------------------------------------------ plain data
    @classmethod
    def from_dict(cls: type[C], data: Mapping[str, Any] | C, *, where: str | None = None) -> C:
        """Build from a plain mapping (e.g. parsed JSON), checked.

        Unknown keys raise ``ValueError`` naming the valid ones; a nested settings field
        takes a nested mapping. Only the keys given count as set (:attr:`explicit_fields`).
        An instance of ``cls`` is returned unchanged.
        """
        if isinstance(data, cls):
            return data
        where = where or cls.__name__
        if not isinstance(data, Mapping):
            raise TypeError(f"{where} must be a mapping of settings, got {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
        unknown = sorted(str(k) for k in data if k not in fields)
        if unknown:
            raise ValueError(
                f"unknown {where} setting(s) {', '.join(map(repr, unknown))}; valid "
                f"{cls.__name__} fields: {', '.join(sorted(fields))}"
            )
        kwargs: dict[str, Any] = {}
        hints = _hints(cls)
        for key, value in data.items():
            nested = _nested_type(hints.get(key))
            if nested is not None and isinstance(value, Mapping):
                value = _nested_from_dict(nested, value, f"{where}.{key}")
            kwargs[key] = value
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain data (nested settings as dicts)."""
        return dataclasses.asdict(self)  # type: ignore[call-overload, no-any-return]

    # ------------------------------------------------------------------ type checks
    def _check_types(self, infinite: frozenset[str] = frozenset()) -> None:
        """Raise ``TypeError``/``ValueError`` naming the field whose value does not match its
        annotation (int, float, bool, str literals, optional values, nested settings).
        A float must be finite, except that the fields named in ``infinite`` may be +inf."""
        hints = _hints(type(self))
        owner = type(self).__name__
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.name in infinite and _is_number(value) and float(value) == math.inf:
                continue
            _check_value(f"{owner}.{f.name}", value, hints.get(f.name, Any))


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        import sys

        module = sys.modules.get(cls.__module__)
        ns = dict(vars(module)) if module is not None else {}
        _HINTS[cls] = typing.get_type_hints(cls, globalns=ns)
    return _HINTS[cls]


def _nested_type(hint: Any) -> type | None:
    """The settings dataclass a field holds (its annotation, or an option of a union)."""
    for t in (hint, *get_args(hint)):
        if isinstance(t, type) and dataclasses.is_dataclass(t):
            return t
    return None


def _nested_from_dict(cls: type, data: Mapping[str, Any], where: str) -> Any:
    if issubclass(cls, LayeredConfig):
        return cls.from_dict(data, where=where)
    names = {f.name for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in data if k not in names)
    if unknown:
        raise ValueError(
            f"unknown {where} setting(s) {', '.join(map(repr, unknown))}; valid "
            f"{cls.__name__} fields: {', '.join(sorted(names))}"
        )
    return cls(**data)


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool | np.bool_) and isinstance(value, int | float | np.number)


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _check_value(name: str, value: Any, hint: Any) -> None:
    if hint is Any:
        return
    origin = get_origin(hint)
    if origin is Union or origin is types.UnionType:
        options = get_args(hint)
        if value is None and type(None) in options:
            return
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                _check_value(name, value, option)
                return
            except (TypeError, ValueError) as err:
                errors.append(err)
        if len(errors) == 1:
            raise errors[0]
        raise TypeError(f"{name} must be {_hint_text(hint)}, got {_describe(value)}")
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed or isinstance(value, bool) != isinstance(allowed[0], bool):
            raise ValueError(
                f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}"
            )
        return
    if hint is bool:
        if not isinstance(value, bool | np.bool_):
            raise TypeError(f"{name} must be True or False, got {_describe(value)}")
        return
    if hint is int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise TypeError(f"{name} must be an int, got {_describe(value)}")
        return
    if hint is float:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
            raise TypeError(f"{name} must be a number, got {_describe(value)}")
        if not math.isfinite(float(value)):
            raise ValueError(f"{name} must be finite, got {value!r}")
        return
    if hint is str:
        if not isinstance(value, str):
            raise TypeError(f"{name} must be a string, got {_describe(value)}")
        return
    base = origin or hint
    if isinstance(base, type):
        if base in (tuple, list) and isinstance(value, tuple | list):
            return
        if not isinstance(value, base):
            raise TypeError(f"{name} must be a {_hint_text(hint)}, got {_describe(value)}")


def _hint_text(hint: Any) -> str:
    if get_origin(hint) in (Union, types.UnionType):
        return " or ".join(_hint_text(a) for a in get_args(hint))
    if hint is type(None):
        return "None"
    if get_origin(hint) is Literal:
        return "one of " + ", ".join(map(repr, get_args(hint)))
    return getattr(hint, "__name__", str(hint))
