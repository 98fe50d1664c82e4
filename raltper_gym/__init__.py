"""raltper-gym: Gymnasium environments for risk-aware local trajectory planning (RALTPER).

Importing the package registers the environment ids; nothing else happens at import.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import load_env_creator, register, registry

__version__ = "0.1.0"

#: environment id -> (entry point, TimeLimit steps at registration)
ENV_IDS: dict[str, tuple[str, int]] = {
    "RaltperOpenArea-v0": ("raltper_gym.envs.open_area:OpenAreaEnv", 300),
    "RaltperLane-v0": ("raltper_gym.envs.lane:LaneEnv", 300),
    "RaltperHighway-v0": ("raltper_gym.envs.highway:HighwayEnv", 300),
    "RaltperParking-v0": ("raltper_gym.envs.parking:ParkingEnv", 400),
    # the stress suite
    "RaltperLaneCrowd-v0": ("raltper_gym.envs.lane_crowd:LaneCrowdEnv", 300),
    "RaltperCrossing-v0": ("raltper_gym.envs.crossing:CrossingEnv", 300),
    "RaltperLaneErratic-v0": ("raltper_gym.envs.lane_erratic:LaneErraticEnv", 300),
    "RaltperOpenAreaDynamic-v0": ("raltper_gym.envs.open_area_dynamic:OpenAreaDynamicEnv", 300),
}

for _env_id, (_entry, _steps) in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry, max_episode_steps=_steps)

__all__ = ["ENV_IDS", "__version__", "env_class"]


def env_class(env_id: str) -> Any:
    """What ``env_id`` is registered to build (its env class, for the ids of this package),
    imported but not built: for reading its ``default_config`` or docstring without making an
    env. ``KeyError`` for an unregistered id; an ``ImportError`` where its module's extra is
    missing."""
    entry = registry[env_id].entry_point
    return load_env_creator(entry) if isinstance(entry, str) else entry
