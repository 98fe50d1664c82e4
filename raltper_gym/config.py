"""Checked configuration merges: unknown keys are errors, nested dicts merge recursively."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

__all__ = ["merge_config"]


def merge_config(
    defaults: Mapping[str, Any], overrides: Mapping[str, Any] | None, *, where: str = "config"
) -> dict[str, Any]:
    """Return ``defaults`` updated by ``overrides``, rejecting keys ``defaults`` lacks.

    Nested mappings are merged key by key (never replaced wholesale), so that overriding one
    weight keeps the others. Raises ``ValueError`` naming the valid keys on an unknown key and
    ``TypeError`` when ``overrides`` is not a mapping.
    """
    merged = copy.deepcopy(dict(defaults))
    if overrides is None:
        return merged
    if not isinstance(overrides, Mapping):
        raise TypeError(f"{where} must be a dict, got {type(overrides).__name__}")
    for key, value in overrides.items():
        if key not in merged:
            valid = ", ".join(sorted(merged))
            raise ValueError(f"unknown {where} key {key!r}; valid keys are: {valid}")
        if isinstance(merged[key], Mapping) and isinstance(value, Mapping):
            merged[key] = merge_config(merged[key], value, where=f"{where}[{key!r}]")
        else:
            merged[key] = value
    return merged
