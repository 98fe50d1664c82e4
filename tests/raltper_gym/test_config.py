"""The checked config merge."""

from __future__ import annotations

import pytest

from raltper_gym.config import merge_config


def test_unknown_key_names_valid_keys() -> None:
    with pytest.raises(ValueError, match=r"unknown config key 'speed'.*valid keys are: a, b"):
        merge_config({"a": 1, "b": 2}, {"speed": 3})


def test_nested_merge_keeps_other_keys() -> None:
    out = merge_config(
        {"reward": {"goal": 10.0, "time": 0.01}, "dt": 0.1}, {"reward": {"goal": 5.0}}
    )
    assert out == {"reward": {"goal": 5.0, "time": 0.01}, "dt": 0.1}


def test_nested_unknown_key() -> None:
    with pytest.raises(ValueError, match=r"config\['reward'\].*'golf'"):
        merge_config({"reward": {"goal": 1.0}}, {"reward": {"golf": 2.0}})


def test_defaults_not_mutated_and_type_checked() -> None:
    defaults = {"reward": {"goal": 1.0}}
    merge_config(defaults, {"reward": {"goal": 2.0}})
    assert defaults == {"reward": {"goal": 1.0}}
    with pytest.raises(TypeError, match="must be a dict"):
        merge_config(defaults, [("reward", 1)])  # type: ignore[arg-type]


# ------------------------------------------------------------------------------- value types
DEFAULTS = {
    "dt": 0.1,
    "max_steps": 300,
    "flag": True,
    "layout": "paper",
    "reward": {"goal": 1.0, "time": 0.01},
    "span": [-5.0, 5.0],
    "counts": [2, 3],
    "extra": None,
    "reach": None,
}
OPTIONAL = {"extra": dict, "reach": float}


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"dt": "fast"}, r"config\['dt'\] must be a number \(int or float\), got 'fast' \(str\)"),
        ({"dt": True}, r"config\['dt'\] must be a number"),
        ({"dt": None}, r"config\['dt'\] must be a number"),
        ({"max_steps": 2.5}, r"config\['max_steps'\] must be an integer"),
        ({"max_steps": 3.0}, r"config\['max_steps'\] must be an integer"),
        ({"max_steps": False}, r"config\['max_steps'\] must be an integer"),
        ({"flag": 1}, r"config\['flag'\] must be a bool"),
        ({"layout": 3}, r"config\['layout'\] must be a string"),
        ({"reward": 5}, r"config\['reward'\] must be a mapping \(dict\) with keys goal, time"),
        ({"reward": {"goal": "x"}}, r"config\['reward'\]\['goal'\] must be a number"),
        ({"span": "ab"}, r"config\['span'\] must be a list of numbers"),
        ({"span": [0.0, None]}, r"config\['span'\]\[1\] must be a number"),
        ({"counts": [2, 3.5]}, r"config\['counts'\]\[1\] must be an integer"),
        ({"extra": 3}, r"config\['extra'\] must be None or a mapping"),
        ({"reach": "far"}, r"config\['reach'\] must be None or a number"),
    ],
)
def test_values_must_have_their_defaults_type(override: dict, message: str) -> None:
    with pytest.raises(TypeError, match=message):
        merge_config(DEFAULTS, override, optional=OPTIONAL)


def test_nan_is_refused_as_a_value() -> None:
    with pytest.raises(
        ValueError, match=r"config\['dt'\] must be a number \(int or float\) other than NaN"
    ):
        merge_config(DEFAULTS, {"dt": float("nan")})


def test_accepted_values_are_normalised() -> None:
    import numpy as np

    out = merge_config(
        DEFAULTS,
        {
            "dt": 1,
            "max_steps": np.int64(5),
            "flag": np.bool_(False),
            "span": (0, np.float32(2.5)),
            "counts": np.array([1, 4]),
            "extra": {"anything": [1]},
            "reach": 4,
        },
        optional=OPTIONAL,
    )
    assert out["dt"] == 1.0 and type(out["dt"]) is float
    assert out["max_steps"] == 5 and type(out["max_steps"]) is int
    assert out["flag"] is False
    assert out["span"] == [0.0, 2.5] and all(type(v) is float for v in out["span"])
    assert out["counts"] == [1, 4] and all(type(v) is int for v in out["counts"])
    assert out["extra"] == {"anything": [1]} and out["reach"] == 4.0
    # None stays None for the None defaults; keys not in `optional` take anything
    assert merge_config(DEFAULTS, {"reach": None}, optional=OPTIONAL)["reach"] is None
    assert merge_config(DEFAULTS, {"reach": "x"})["reach"] == "x"
