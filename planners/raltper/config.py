"""Settings of the RALTPER planner (:class:`RaltperConfig`), one docstring per field.

A :class:`RaltperConfig` is a layered setting (:class:`planners.layered.LayeredConfig`): it
remembers which fields its caller set, so that :meth:`RaltperPolicy.from_env` can put them on
top of the env's planner preset — ``RaltperPolicy.from_env(parking_env,
RaltperConfig(alpha=0.05))`` is the parking preset with α = 0.05 (:mod:`planners.presets`).
Every field is type-checked at construction; a wrong value raises naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from planners.hybrid_astar import HybridAStarConfig
from planners.layered import LayeredConfig
from planners.nmpc import NMPCConfig
from planners.prediction import TrackerKind
from planners.risk import BudgetSplit, RiskAllocation, RiskBound, check_alpha

__all__ = ["MAX_HORIZON", "RaltperConfig"]

#: the longest horizon accepted (steps): the NLP grows linearly with N, and at N = 200 one
#: solve already takes longer than the 0.1 s control period on a laptop core
MAX_HORIZON = 200


@dataclass
class RaltperConfig(LayeredConfig):
    """Settings of the RALTPER planner (units in the comments)."""

    #: N, prediction/control steps (at most :data:`MAX_HORIZON`). 30 (3 s at dt = 0.1 s) by
    #: default: with 20, an ego approaching at 2 m/s starts its lateral manoeuvre too late to
    #: overtake the lane's pedestrian in 4 of 10 seeds (it follows behind instead)
    horizon: int = 30
    #: acceptable collision probability per step and obstacle (docs/math.md 1); None = the
    #: env's ``config["alpha"]``
    alpha: float | None = None
    #: probability of *any* collision over the horizon, β (docs/math.md 5): when set, each
    #: step and each observed dynamic obstacle gets ``β / (N · n_obstacles)`` (Boole), and
    #: ``alpha`` / ``risk_allocation`` are not used; None = the paper's per-step α
    risk_budget: float | None = None
    #: how β is split (``risk_budget`` only): "reachable" gives the (step, obstacle) pairs the
    #: ego cannot reach by then at its top speed a thousandth of the uniform share and the
    #: reachable pairs the rest (docs/math.md 5); "uniform": ``β / (N · n_obstacles)`` each
    budget_split: BudgetSplit = "reachable"
    #: "ellipse" (paper: κ = sqrt(−2 ln α)) or "halfspace" (extension: κ = Φ⁻¹(1 − α), the
    #: same guarantee, less conservative; docs/math.md 2); None: "halfspace" with a
    #: ``risk_budget``, else "ellipse" (the paper's per-step α)
    risk_bound: RiskBound | None = None
    #: how α is spread: "per_step" (paper: α per step and obstacle) or "horizon" (α over
    #: the whole plan, split over steps and obstacle slots)
    risk_allocation: RiskAllocation = "per_step"
    risk_aware: bool = True  #: False: mean positions only (the non-risk-aware MPC)
    footprint: Literal["polygon", "disk"] = "polygon"  #: "disk": minimal enclosing disk (RAFTER)
    margin: float = 0.05  #: added to a pedestrian's radius: d_min = r + margin (m), risk-aware
    #: with ``risk_aware=False``: a fixed inflation added to d_min instead of the risk margin,
    #: d_min = r + nominal_margin (m); 0 is the plain nominal MPC
    nominal_margin: float = 0.0
    static_margin: float = 0.05  #: d_min to static obstacles (m)
    obstacle_radius: float = 0.3  #: radius of a dynamic obstacle the scenario does not describe (m)
    #: position random walk per step (m) of a dynamic obstacle the scenario does not describe;
    #: None = 0.1 m for cars ("box" obstacles), 0.05 m otherwise
    obstacle_process_std: float | None = None
    #: paper Algorithm 1 "get local target": the goal the NMPC is attracted to is moved back
    #: along the goal's heading line to at most this far (m) ahead of the ego (a far goal, e.g.
    #: 500 m down a highway, would otherwise dominate the squared goal cost); None = the goal
    local_target_distance: float | None = None
    #: with ``local_target_distance``: keep the target that far ahead even past the goal (a
    #: finish line, e.g. the highway's goal distance) instead of settling on the goal
    local_target_past_goal: bool = False
    #: entering intent (docs/math.md 4): a pedestrian (a disk obstacle) standing outside the
    #: drivable area within ``intent_range`` (m) of its boundary is predicted as if it
    #: stepped in now, walking across along the boundary's inward normal at this speed (m/s);
    #: "standing": its predicted speed is below a quarter of it. None: no intent, the
    #: tracker's prediction alone (a waiting pedestrian is then predicted to keep waiting)
    intent_speed: float | None = 1.4
    intent_range: float = 1.0  #: how far outside the drivable area intent applies (m)
    tracker: TrackerKind = "kf"  #: "kf" (CV), "ekf"/"ukf" (CTRV) or "imm"
    tracker_options: dict[str, Any] = field(default_factory=dict)  #: extra tracker keywords
    #: P_k after the first cycle: "previous" (paper Algorithm 1: the previous solution, shifted),
    #: "path" (the Hybrid A* path ahead), "auto" ("path" when the map has static obstacles)
    reference: Literal["auto", "previous", "path"] = "auto"
    reference_speed: float | None = None  #: speed along the Hybrid A* path (m/s); None = 0.8 v_max
    stall_time_s: float = 3.0  #: no progress for this long ⇒ stall (s)
    stall_progress_m: float = 0.3  #: progress needed within stall_time_s (m)
    #: after a stall, the path searches (a map with static obstacles) keep clear of the
    #: pedestrians then standing — those predicted to stay within their risk radius
    #: d_min + κ σ over the horizon (σ at mid-horizon) — as disks of that radius (plus their
    #: predicted creep to mid-horizon), so that a walker who stopped in a gap is driven
    #: around, not waited for; a search that finds no path around them searches the static
    #: map alone (docs/math.md 6). False: the static map only
    stall_avoidance: bool = True
    #: end the Hybrid A* path with a straight approach this long (m) into a goal pose
    #: ``(x, y, θ)`` along θ (0: search to the goal itself). A car-like body whose reference
    #: point slips in a turn (highway-env's centre) is ``β`` off the path's tangent on an arc,
    #: so an arc that ends at the goal leaves it ``β`` off the goal heading
    goal_approach_m: float = 0.0
    #: keep a verified contingency (docs/math.md 8): a plan is executed only if braking from
    #: its next state keeps the risk constraints against the current predictions; a failed
    #: or unverified solve runs the last verified contingency instead of a blind brake
    contingency: bool = True
    #: with ``contingency``: a solve without a feasible plan is solved once more, cold, from
    #: the verified contingency from the current state (a trajectory that meets the risk
    #: constraints; docs/math.md 8), and that plan runs as the cycle's own when it is
    #: feasible; the re-solves that found one are counted as ``reseeds`` (and those whose
    #: plan was then declined as a wait also as ``reseed_waits``)
    reseed: bool = True
    #: steps the contingency is checked over (beyond the horizon the predictions are
    #: extrapolated); None = 2 N, long enough to cover a whole pass beside a walker
    contingency_steps: int | None = None
    #: the stop hypothesis (docs/math.md 8): the contingency must also keep clear of every
    #: pedestrian (disk obstacle) as if it stopped now — held at its current estimate with its
    #: current covariance — besides the tracker's prediction; so a plan that follows a walker
    #: keeps a gap the walker's stopping cannot close. False: the prediction alone
    stop_hypothesis: bool = True
    nmpc: NMPCConfig = field(default_factory=NMPCConfig)  #: weights and IPOPT settings
    astar: HybridAStarConfig = field(default_factory=HybridAStarConfig)  #: initial path search

    def __post_init__(self) -> None:
        self._check_types()
        if not 1 <= self.horizon <= MAX_HORIZON:
            raise ValueError(
                f"RaltperConfig.horizon must be an int in [1, {MAX_HORIZON}] steps, got "
                f"{self.horizon}"
            )
        if self.alpha is not None:
            check_alpha(self.alpha, "RaltperConfig.alpha")
        if self.risk_budget is not None:
            check_alpha(self.risk_budget, "RaltperConfig.risk_budget")
        for name in (
            "margin",
            "nominal_margin",
            "static_margin",
            "goal_approach_m",
            "intent_range",
            "stall_progress_m",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"RaltperConfig.{name} must be >= 0 m, got {getattr(self, name)}")
        for name in ("obstacle_radius", "stall_time_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RaltperConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "obstacle_process_std",
            "local_target_distance",
            "reference_speed",
            "intent_speed",
        ):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"RaltperConfig.{name} must be > 0 or None, got {value!r}")
        if self.contingency_steps is not None and self.contingency_steps < 1:
            raise ValueError(
                "RaltperConfig.contingency_steps must be >= 1 or None, got "
                f"{self.contingency_steps}"
            )
        self._check_planner_set_nmpc_fields()

    def _check_planner_set_nmpc_fields(self) -> None:
        """The planner sets the NLP's horizon (``horizon``) and its obstacle slots (from the
        scenario and the observation): an ``nmpc`` that asks for another value would be
        ignored, so it is refused naming the setting to use (a field set to its default, as
        ``to_dict`` writes it, is fine)."""
        defaults = NMPCConfig()
        for name, use in (
            ("horizon", f"set RaltperConfig.horizon (now {self.horizon}) instead"),
            ("n_ellipse_slots", "the planner gives one slot per obstacle; leave it out"),
            ("n_polygon_slots", "the planner gives one slot per obstacle; leave it out"),
        ):
            value = getattr(self.nmpc, name)
            if name not in self.nmpc.explicit_fields or value == getattr(defaults, name):
                continue
            if name == "horizon" and value == self.horizon:
                continue
            raise ValueError(
                f"RaltperConfig.nmpc.{name}={value!r} is set by the planner, not by the NMPC "
                f"settings: {use}"
            )

    @property
    def bound(self) -> RiskBound:
        """The risk bound in use: ``risk_bound``, or by default "halfspace" with a
        ``risk_budget`` and "ellipse" (the paper) without."""
        if self.risk_bound is not None:
            return self.risk_bound
        return "halfspace" if self.risk_budget is not None else "ellipse"

    @property
    def contingency_horizon(self) -> int:
        """Steps the contingency is checked over (``contingency_steps`` or 2 N)."""
        return self.contingency_steps or 2 * self.horizon
