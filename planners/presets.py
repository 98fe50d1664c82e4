"""Planner presets: the per-env defaults that a policy's settings layer on.

Each env declares the name of its preset (``env.unwrapped.planner_preset``, a string the world
defines without importing the planners); :data:`PRESETS` maps it to a :class:`PlannerPreset`:
the :class:`~planners.RaltperConfig` fields that differ from the defaults, as plain data, and
optionally an adapter of the env's vehicle model. :func:`planners.raltper.resolve.resolve` is
the one place that turns (preset, policy, user settings) into the configuration a policy
plans with: *preset, then the policy's own defaults, then the user's overrides, then the
fields that define the policy*.

* **paper** (the lane, the open area and the stress suite): the paper's settings, which are
  :class:`~planners.RaltperConfig`'s defaults.
* **highway** (``RaltperHighway-v0``): the goal is 500 m ahead, so the NMPC is attracted to a
  *local target* (paper Algorithm 1, "get local target") ``local_target_distance`` ahead of the
  ego on its lane, kept ahead past the goal (the goal is a finish line). With a target D ahead
  and ``N`` steps of ``dt``, the goal term alone is smallest at the constant speed
  ``3 D / (dt (2N + 1))`` (m/s): D = 30 m, N = 20 gives ≈ 22 m/s, the traffic's speed. Cars are
  tracked with the CTRV EKF started at their observed heading and speed, with small heading
  and yaw-rate noise: the isotropic constant-velocity prior (0.2 m/s per step) grows the
  lateral risk margin past half a lane within the horizon, which boxed the ego in between
  the neighbouring lanes' cars (IPOPT then hit its iteration limit). The planner's steering
  is capped at :data:`HIGHWAY_STEERING_MAX` (highway-env allows π/4, which at 25 m/s is a
  5 rad/s yaw rate: the cheap steering cost let the NMPC swerve) and the road edges get a
  margin for the model mismatch (rear-axle model on the observed centre).
* **parking** (``RaltperParking-v0``): Hybrid A* with the car's turning radius (at the
  centre, where highway-env's slip angle makes the circle larger than ``L / tan δ``) and
  reverse gears, ending in a straight approach into the spot (the centre is off the arc's
  tangent by the slip angle, so an arc into the goal misses its heading), the path as the
  reference at a walking speed with a weak goal pull, and the planner's model at the centre
  (:class:`CentreBicycle`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

from raltper_gym.dynamics import KinematicBicycle, VehicleModel

__all__ = [
    "HIGHWAY_STEERING_MAX",
    "PRESETS",
    "CentreBicycle",
    "PlannerPreset",
    "preset",
]

#: |δ| bound (rad) of the planner's bicycle on the highway: a 0.5 rad/s yaw rate and about
#: 12 m/s² of lateral acceleration at 25 m/s with the 5 m wheelbase — far more than a lane
#: change needs
HIGHWAY_STEERING_MAX = 0.1

ModelAdapter = Callable[[VehicleModel], VehicleModel]


@dataclass(frozen=True)
class PlannerPreset:
    """The planner defaults of one kind of env.

    ``settings`` are :class:`~planners.RaltperConfig` fields as plain data (nested dicts for
    ``nmpc``, ``astar`` and ``tracker_options``), the ones that differ from its defaults;
    ``model``, when given, maps the env's vehicle model to the one the planner plans with (the
    env still clips actions with its own).
    """

    description: str
    settings: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    model: ModelAdapter | None = None


@dataclass(frozen=True)
class CentreBicycle(KinematicBicycle):
    """highway-env's kinematic bicycle at the vehicle centre: state ``(x, y, θ, v)``.

    ``β = atan(tan δ / 2)``, ``ẋ = v cos(θ + β)``, ``ẏ = v sin(θ + β)``,
    ``θ̇ = 2 v sin β / wheelbase``, ``v̇ = a`` (m, rad, m/s, m/s², rad; highway-env's
    ``Vehicle.step`` with the length as wheelbase), so the planner predicts the observed centre
    without the slip-angle error of the rear-axle model (0.085 m per step at 2 m/s, δ = π/4).
    """

    def rhs(self, x: Sequence[Any], u: Sequence[Any], ops: Any) -> list[Any]:
        theta, v = x[2], x[3]
        a, delta = u[0], u[1]
        z = ops.tan(delta) / 2.0  # tan β
        inv = (1.0 + z * z) ** -0.5  # cos β
        cb, sb = inv, z * inv
        c, s = ops.cos(theta), ops.sin(theta)
        return [
            v * (c * cb - s * sb),
            v * (s * cb + c * sb),
            2.0 * v * sb / self.wheelbase,
            a,
        ]


def _centre_model(model: VehicleModel) -> VehicleModel:
    if isinstance(model, KinematicBicycle) and not isinstance(model, CentreBicycle):
        return CentreBicycle(**{f.name: getattr(model, f.name) for f in fields(model)})
    return model


@dataclass(frozen=True)
class _CapSteering:
    """Cap a bicycle's steering at ``limit`` (rad); other models pass through."""

    limit: float

    def __call__(self, model: VehicleModel) -> VehicleModel:
        if isinstance(model, KinematicBicycle):
            return replace(model, delta_max=min(model.delta_max, self.limit))
        return model


def _parking_turn_radius() -> float:
    # highway-env's centre moves on a circle of radius L / (2 sin β), β = atan(tan δ / 2):
    # 5.59 m for L = 5 m at δ = π/4 (the rear-axle model's L / tan δ is 5 m)
    beta = math.atan(math.tan(math.pi / 4) / 2.0)
    return 5.0 / (2.0 * math.sin(beta))


#: presets by the name an env declares in ``planner_preset``
PRESETS: Mapping[str, PlannerPreset] = MappingProxyType(
    {
        "paper": PlannerPreset("the paper's settings (RaltperConfig defaults)"),
        "highway": PlannerPreset(
            "highway-env highway: local target, CTRV EKF for cars, capped steering",
            MappingProxyType(
                {
                    "horizon": 20,  # 2 s; 30 steps cost ~1.5x the solve time, no fewer failures
                    "tracker": "ekf",
                    "obstacle_process_std": 0.02,  # m per step: the cars' noise is in v and θ
                    "tracker_options": {
                        "heading_std": 5e-4,  # rad per step
                        "speed_std": 0.15,  # m/s per step (IDM speed changes)
                        "yaw_rate_std": 5e-4,  # rad/s per step
                        "initial_heading_std": 5e-3,  # rad: the heading is observed exactly
                        "initial_speed_std": 0.2,  # m/s: so is the speed
                        "initial_yaw_rate_std": 2e-3,  # rad/s
                    },
                    "local_target_distance": 30.0,  # m ahead on the lane: about 22 m/s
                    "local_target_past_goal": True,
                    "nmpc": {"w_ref": 0.1, "w_goal": 0.005, "drivable_margin": 0.3},
                }
            ),
            _CapSteering(HIGHWAY_STEERING_MAX),
        ),
        "parking": PlannerPreset(
            "highway-env parking lot: Hybrid A* with reverse, the path as the reference",
            MappingProxyType(
                {
                    "horizon": 20,
                    "reference": "path",
                    "reference_speed": 1.5,  # m/s along the Hybrid A* path
                    # the centre slips β (up to 0.46 rad) off the tangent of an arc: a path whose
                    # arc ends at the spot centre left the ego ~0.4 rad off the goal heading;
                    # 4 m straight (half the 8 m spot) lets it straighten first
                    "goal_approach_m": 4.0,
                    "stall_time_s": 6.0,
                    "astar": {
                        "min_turn_radius": 1.1 * _parking_turn_radius(),
                        "allow_reverse": True,
                        "collision_margin": 0.2,
                    },
                    # highway-env counts a crash when the boxes would overlap after one 1/15 s
                    # step at the current speeds: 0.15 m let seed 8 crash at 3.3 m/s with
                    # 0.17 m to spare
                    "static_margin": 0.3,
                    # a weak goal pull: the path is the reference, and a strong pull towards
                    # the spot cut the path's reverse legs (seed 1 then got stuck by a car)
                    "nmpc": {"w_ref": 1.0, "w_goal": 0.005, "drivable_margin": 0.1},
                }
            ),
            _centre_model,
        ),
    }
)


def preset(name: str) -> PlannerPreset:
    """The preset called ``name``; ``ValueError`` naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown planner preset {name!r} (the env's planner_preset); known: "
            f"{', '.join(sorted(PRESETS))}"
        ) from None
