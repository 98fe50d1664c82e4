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
