"""The features extractor of the shipped ``MultiInputPolicy`` agents: each key scaled.

SB3's ``CombinedExtractor`` feeds the raw Dict observation to the network: poses in metres
(up to 40 m on the lane) next to a 0/1 mask, which saturates the ``tanh`` layers at the
start of training. :class:`ScaledCombinedExtractor` flattens each key like it and multiplies
component ``i`` by a fixed scale, :func:`observation_scales`: ``1 / min(SCALE_CAP,
max(|low_i|, |high_i|))`` of the key's ``Box`` bounds (ranges: ``1 / max_range``; positions:
``1 / 10 m``; angles: ``1 / π``), 1 for the other spaces. The scales are part of the
model's ``policy_kwargs`` (saved in the zip), so a loaded model scales as it was trained.

Imports torch: import this module only where SB3 is needed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

__all__ = ["SCALE_CAP", "ScaledCombinedExtractor", "observation_scales", "scaled_policy_kwargs"]

#: the largest magnitude (m, m/s, rad) a scale divides by: positions in metres become ``x / 10``
SCALE_CAP = 10.0


def observation_scales(space: gym.spaces.Dict) -> dict[str, list[float]]:
    """Per key of ``space``, the flat list of scales (see the module docstring)."""
    out: dict[str, list[float]] = {}
    for key, sub in space.spaces.items():
        n = get_flattened_obs_dim(sub)
        if isinstance(sub, gym.spaces.Box):
            mag = np.maximum(np.abs(sub.low), np.abs(sub.high)).astype(float).ravel()
            mag = np.where(np.isfinite(mag) & (mag > 0), np.minimum(mag, SCALE_CAP), 1.0)
            out[key] = [round(float(1.0 / m), 6) for m in mag]
        else:
            out[key] = [1.0] * n
    return out


def scaled_policy_kwargs(space: gym.spaces.Dict) -> dict[str, Any]:
    """``policy_kwargs`` entries that make a ``MultiInputPolicy`` scale ``space``'s keys."""
    return {
        "features_extractor_class": ScaledCombinedExtractor,
        "features_extractor_kwargs": {"scales": observation_scales(space)},
    }


class ScaledCombinedExtractor(BaseFeaturesExtractor):
    """``CombinedExtractor`` without CNNs: every key flattened, scaled and concatenated
    (in the order of the space's keys)."""

    def __init__(
        self, observation_space: gym.spaces.Dict, scales: Mapping[str, Sequence[float]]
    ) -> None:
        dims = {k: get_flattened_obs_dim(s) for k, s in observation_space.spaces.items()}
        super().__init__(observation_space, features_dim=int(sum(dims.values())))
        missing = [k for k in observation_space.spaces if k not in scales]
        if missing:
            raise ValueError(f"no scales for observation key(s) {missing}")
        self._keys = list(observation_space.spaces)
        for k in self._keys:
            if len(scales[k]) != dims[k]:
                raise ValueError(f"key {k!r}: {len(scales[k])} scales for {dims[k]} values")
            self.register_buffer(f"scale_{k}", th.as_tensor(list(scales[k]), dtype=th.float32))

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:  # type: ignore[override]
        parts = []
        for k in self._keys:
            x = observations[k]
            parts.append(th.flatten(x, start_dim=1) * getattr(self, f"scale_{k}"))
        return th.cat(parts, dim=1)
