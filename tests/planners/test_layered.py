"""LayeredConfig: the record of explicitly set fields, layering, checked dicts, pickling."""

from __future__ import annotations

import copy
import pickle
from dataclasses import dataclass, field

import pytest

from planners.layered import LayeredConfig


@dataclass
class Inner(LayeredConfig):
    a: int = 1
    b: float = 2.0
    opts: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_types()


@dataclass
class Outer(LayeredConfig):
    x: float | None = None
    name: str = "n"
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        self._check_types()


def test_explicit_fields_by_keyword_and_position() -> None:
    assert Inner().explicit_fields == set()
    assert Inner(5).explicit_fields == {"a"}
    assert Inner(b=3.0).explicit_fields == {"b"}
    assert Inner(b=3.0).replace(a=2).explicit_fields == {"a", "b"}


def test_layering_keeps_the_base_where_nothing_was_set() -> None:
    base = Outer(x=1.5, name="preset", inner=Inner(a=7, opts={"p": 1.0, "q": 2.0}))
    user = Outer(inner=Inner(b=9.0, opts={"q": 3.0}))
    out = user.layered_on(base)
    assert out.x == 1.5 and out.name == "preset"
    assert out.inner == Inner(a=7, b=9.0, opts={"p": 1.0, "q": 3.0})  # dicts merge key-wise
    assert out.explicit_fields == {"x", "name", "inner"}
    assert Outer().layered_on(base) == base
    with pytest.raises(TypeError, match="same type"):
        Inner().layered_on(base)  # type: ignore[arg-type]


def test_from_dict_and_overrides_round_trip() -> None:
    cfg = Outer.from_dict({"x": 0.5, "inner": {"a": 3}})
    assert cfg.overrides() == {"x": 0.5, "inner": {"a": 3}}
    assert Outer.from_dict(cfg.overrides()) == cfg
    assert Outer.from_dict(cfg) is cfg
    with pytest.raises(
        ValueError, match=r"unknown Outer.inner setting\(s\) 'c'; valid Inner fields: a, b"
    ):
        Outer.from_dict({"inner": {"c": 1}})


def test_types_are_checked_with_the_field_named() -> None:
    with pytest.raises(TypeError, match=r"Inner.a must be an int, got 1.5 \(float\)"):
        Inner(a=1.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"Outer\.x must be a number"):
        Outer(x="1")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"Outer\.name must be a string"):
        Outer(name=3)  # type: ignore[arg-type]
    Outer(x=None)
    Outer(x=2)  # an int is a number


def test_the_record_survives_pickle_and_deepcopy() -> None:
    cfg = Outer(x=1.0)
    for other in (pickle.loads(pickle.dumps(cfg)), copy.deepcopy(cfg)):
        assert other == cfg and other.explicit_fields == {"x"}
