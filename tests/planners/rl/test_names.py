"""The agent names, parsed in one place."""

from __future__ import annotations

import pytest

from planners import POLICY_NAMES
from planners.rl import AgentName, parse_agent_name


@pytest.mark.parametrize(
    ("name", "parsed"),
    [
        ("ppo", AgentName("ppo")),
        ("sac", AgentName("sac")),
        ("ppo-lag", AgentName("ppo-lag")),
        ("ppo:/m/a.zip", AgentName("ppo", "/m/a.zip")),
        ("ppo-lag:a", AgentName("ppo-lag", "a")),
        ("shielded:ppo", AgentName("ppo", None, True)),
        ("shielded:sac:x/y.zip", AgentName("sac", "x/y.zip", True)),
    ],
)
def test_agent_names(name: str, parsed: AgentName) -> None:
    assert parse_agent_name(name) == parsed
    assert parsed.agent == name.removeprefix("shielded:")


@pytest.mark.parametrize(
    "name",
    ["raltper", "astar", "ppo:", "shielded:", "shielded:raltper", "td3", "shielded:ppo:", "PPO"],
)
def test_other_names_are_no_agents(name: str) -> None:
    assert parse_agent_name(name) is None


def test_the_registry_lists_the_rl_names() -> None:
    for name in ("ppo", "sac", "ppo-lag", "shielded:ppo", "shielded:sac"):
        assert name in POLICY_NAMES
