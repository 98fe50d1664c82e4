"""Hypothesis profile ``ci``: ``make test`` runs it (derandomized: the same examples on every
run, so CI's verdict does not depend on the draw). A plain ``pytest`` explores new examples
on every run, hypothesis's default: run it to look for counterexamples.

stable-baselines3 makes an empty ``SB3-<date>`` folder in the system's temp folder for every
model it trains unless ``SB3_LOGDIR`` names one: the tests point it into pytest's own temp
folder (pruned by pytest), not to litter ``/tmp`` with one folder per training test."""

import os
from collections.abc import Iterator

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)


@pytest.fixture(autouse=True, scope="session")
def _sb3_logdir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    if "SB3_LOGDIR" in os.environ:
        yield
        return
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3"))
    try:
        yield
    finally:
        os.environ.pop("SB3_LOGDIR", None)
