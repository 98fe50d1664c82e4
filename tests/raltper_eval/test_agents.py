"""Shipped SB3 agents reproduce the metrics recorded beside them."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3")

from planners.rl import pretrained_path
from raltper_eval.agents import EVAL_SEEDS, evaluate_agent

SHIPPED = [(a, e) for a in ("ppo", "sac") for e in ("RaltperLane-v0", "RaltperOpenArea-v0")]


def _shipped() -> list[tuple[str, str]]:
    out = []
    for algo, env_id in SHIPPED:
        try:
            pretrained_path(algo, env_id)
        except FileNotFoundError:
            continue
        out.append((algo, env_id))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "env_id"), _shipped())
def test_recorded_metrics_reproduce(algo: str, env_id: str) -> None:
    path = pretrained_path(algo, env_id)
    recorded = json.loads(path.with_suffix(".json").read_text())["evaluation"]
    assert tuple(recorded["seeds"]) == EVAL_SEEDS
    seen: list[int] = []
    again = evaluate_agent(
        algo, path, env_id, tuple(recorded["seeds"]), callback=lambda d, t, r: seen.append(d)
    )
    assert seen == list(range(1, len(EVAL_SEEDS) + 1))
    assert again["success_rate"] == recorded["success_rate"]
    assert again["collision_rate"] == recorded["collision_rate"]
    for a, b in zip(again["episodes"], recorded["episodes"], strict=True):
        assert a["success"] == b["success"] and a["collision"] == b["collision"]
        assert a["steps"] == b["steps"]
        assert a["path_length_m"] == pytest.approx(b["path_length_m"], abs=1e-6)
