"""Checked configuration merges: unknown keys are errors, values must have their default's
type, nested dicts merge recursively.

The type rules of :func:`merge_config`, keyed by the type of the default value:

* ``float`` default: ``int``, ``float``, numpy integers and floats, stored as ``float``;
  ``bool``, ``str``, ``None`` … refused;
* ``int`` default: ``int`` and numpy integers, stored as ``int``; ``bool`` and every float
  refused (``2.5``, and ``3.0`` too: write ``3``);
* ``bool`` default: ``bool`` and ``numpy.bool_``; ``0``, ``1``, ``"yes"`` … refused;
* ``str`` default: ``str`` only;
* ``dict`` default: a mapping, merged key by key with the same rules; ``"reward": 5`` refused;
* ``list`` / ``tuple`` default: a list, tuple or 1-D array whose items follow the rule of the
  default's items, stored as a ``list``; a string or a scalar refused;
* ``None`` default: what ``optional[key]`` names (``None`` or a value of that type: ``float``
  for a number, ``dict`` for a mapping), anything when the key is not in ``optional``.

A ``nan`` where a number is expected raises ``ValueError``. Values that have the right type but
an impossible value (``dt = -1``) are the env's to refuse (its ``_validate``).
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["merge_config"]

_KINDS = {
    float: "a number (int or float)",
    int: "an integer (int; floats such as 2.5 or 3.0 are refused)",
    bool: "a bool (True or False)",
    str: "a string",
}
_LISTS = {
    float: "a list of numbers",
    int: "a list of integers",
    bool: "a list of bools",
    str: "a list of strings",
}


def merge_config(
    defaults: Mapping[str, Any],
    overrides: Mapping[str, Any] | None,
    *,
    where: str = "config",
    optional: Mapping[str, type] | None = None,
) -> dict[str, Any]:
    """Return ``defaults`` updated by ``overrides``, rejecting keys ``defaults`` lacks and
    values whose type does not match their default's (the rules in the module docstring).

    Nested mappings are merged key by key (never replaced wholesale), so that overriding one
    weight keeps the others. ``optional`` names, for keys whose default is ``None``, the type
    a value must otherwise have (``{"detection_range": float, "highway_config": dict}``).
    Raises ``ValueError`` naming the valid keys on an unknown key, ``TypeError`` naming
    ``config['key']`` and the expected type on a wrongly typed value (or when ``overrides``
    is not a mapping), ``ValueError`` on a ``nan``.
    """
    merged = copy.deepcopy(dict(defaults))
    if overrides is None:
        return merged
    if not isinstance(overrides, Mapping):
        raise TypeError(f"{where} must be a dict, got {type(overrides).__name__}")
    optional = optional or {}
    for key, value in overrides.items():
        if key not in merged:
            valid = ", ".join(sorted(merged))
            raise ValueError(f"unknown {where} key {key!r}; valid keys are: {valid}")
        name = f"{where}[{key!r}]"
        default = merged[key]
        if isinstance(default, Mapping):
            if not isinstance(value, Mapping):
                raise TypeError(
                    f"{name} must be a mapping (dict) with keys {', '.join(sorted(default))}, "
                    f"got {value!r} ({type(value).__name__})"
                )
            merged[key] = merge_config(default, value, where=name)
        elif default is None:
            kind = optional.get(key)
            if value is None or kind is None:
                merged[key] = copy.deepcopy(value)
            elif kind is dict:
                if not isinstance(value, Mapping):
                    raise TypeError(
                        f"{name} must be None or a mapping (dict), got {value!r} "
                        f"({type(value).__name__})"
                    )
                merged[key] = copy.deepcopy(dict(value))
            else:
                merged[key] = _checked(value, kind, name, prefix="None or ")
        elif isinstance(default, (list, tuple)):
            merged[key] = _checked_sequence(value, default, name)
        else:
            merged[key] = _checked(value, type(default), name)
    return merged


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


def _checked(value: Any, kind: type, name: str, prefix: str = "") -> Any:
    """``value`` converted to ``kind`` (float, int, bool, str), or a TypeError naming ``name``."""
    expected = prefix + _KINDS.get(kind, f"of type {kind.__name__}")
    got = f"got {value!r} ({type(value).__name__})"
    if kind is bool:
        if not _is_bool(value):
            raise TypeError(f"{name} must be {expected}, {got}")
        return bool(value)
    if kind is int:
        if _is_bool(value) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be {expected}, {got}")
        return int(value)
    if kind is float:
        if _is_bool(value) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be {expected}, {got}")
        out = float(value)
        if math.isnan(out):
            raise ValueError(f"{name} must be {expected} other than NaN, got nan")
        return out
    if not isinstance(value, kind):
        raise TypeError(f"{name} must be {expected}, {got}")
    return copy.deepcopy(value)


def _checked_sequence(value: Any, default: Sequence[Any], name: str) -> list[Any]:
    ok = isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1)
    kinds = {type(v) for v in default}
    item = kinds.pop() if len(kinds) == 1 else None
    what = _LISTS.get(item, "a list") if item is not None else "a list"
    if not ok:
        raise TypeError(f"{name} must be {what}, got {value!r} ({type(value).__name__})")
    if item is None:
        return list(copy.deepcopy(list(value)))
    return [_checked(v, item, f"{name}[{i}]") for i, v in enumerate(value)]
