"""Tiny agents for the RL tests, trained once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.planners.rl.tiny import train_tiny_models


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """See :func:`tests.planners.rl.tiny.train_tiny_models`."""
    pytest.importorskip("stable_baselines3")
    return train_tiny_models(tmp_path_factory.mktemp("tiny"))
