"""The RL policy names ``raltper evaluate --policy NAME`` takes, parsed once.

ppo | sac | ppo-lag                   the model shipped for the env (``planners/models``)
ppo:PATH | sac:PATH | ppo-lag:PATH    a saved SB3 model (``.zip``; the suffix may be left off)
shielded:ALGO | shielded:ALGO:PATH    that agent with RALTPER as a safety filter
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RL_ALGOS", "SHIELD_PREFIX", "AgentName", "parse_agent_name"]

#: the algorithms of the agent names (``ppo-lag``: :mod:`planners.rl.lagrangian`)
RL_ALGOS = ("ppo", "sac", "ppo-lag")
#: the prefix of a shielded agent's name
SHIELD_PREFIX = "shielded:"


@dataclass(frozen=True)
class AgentName:
    """A parsed agent name: the algorithm, the model file (None: the shipped one) and
    whether RALTPER filters its actions."""

    algo: str
    path: str | None = None
    shielded: bool = False

    @property
    def agent(self) -> str:
        """The unshielded name (``ppo:PATH``, ``sac``, ...)."""
        return self.algo if self.path is None else f"{self.algo}:{self.path}"


def parse_agent_name(name: str) -> AgentName | None:
    """The :class:`AgentName` of ``name``, or None when ``name`` is no agent name
    (``raltper``, ``astar``, ...). ``ppo:`` (an empty path) is no agent name either."""
    shielded = name.startswith(SHIELD_PREFIX)
    rest = name[len(SHIELD_PREFIX) :] if shielded else name
    algo, sep, path = rest.partition(":")
    if algo not in RL_ALGOS or (sep and not path):
        return None
    return AgentName(algo, path or None, shielded)
