"""Dynamic obstacles for the planner: measurements → tracks → predictions → NLP slots.

:class:`ObstacleTracks` keeps one tracker per observation slot (the tracker box of the
pipeline), reads the priors of each slot from the scenario (a walker's radius, noise, speed
and heading) or from the planner's settings, and turns each cycle's observation into a
:class:`CycleObstacles`: the per-step risk slots the NLP constrains (horizon ``N``), the
longer predictions the contingency is checked against (``M`` steps), and the diagnostics.

A measurement that is not finite where the mask is 1 (a sensor dropout) is "not observed
this step": the track is predicted through it and the obstacle stays constrained; the count
is reported (``dropouts``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from planners.nmpc import EllipseSlot, PolygonSlot
from planners.prediction import MultiObstacleTracker, ObstaclePrediction, make_tracker
from planners.raltper.config import RaltperConfig
from planners.risk import kappa, split_budget
from raltper_gym.envs.observation import (
    EGO,
    OBSTACLES,
    OBSTACLES_HEADING,
    OBSTACLES_ID,
    OBSTACLES_MASK,
    OBSTACLES_SIZE,
    OBSTACLES_SPEED,
)
from raltper_gym.geometry import Ellipse, Polygon
from raltper_gym.scenarios import Scenario

__all__ = ["CycleObstacles", "ObstacleTracks", "estimate_now", "stop_hypothesis"]

#: the share of the uniform budget ``β / (N · n)`` an unreachable (step, obstacle) pair gets
#: with ``budget_split="reachable"`` (docs/math.md 5)
_FAR_SHARE = 1e-3


@dataclass(frozen=True)
class CycleObstacles:
    """The dynamic obstacles of one control cycle.

    ``slots[j]`` is slot ``j``'s NLP input over the horizon (None: nothing observed there);
    ``long`` the predictions over the contingency horizon for the same obstacles, with their
    shapes; ``means``/``covs`` the horizon predictions of the observed obstacles (world frame,
    aligned with plan steps 1..N), ``d_min`` their distance bounds (m).
    """

    slots: list[EllipseSlot | PolygonSlot | None]
    long: list[tuple[EllipseSlot | PolygonSlot, ObstaclePrediction]]
    means: np.ndarray  #: (n_obs, N, 2)
    covs: np.ndarray  #: (n_obs, N, 2, 2)
    d_min: np.ndarray  #: (n_obs,)
    slot_ids: np.ndarray  #: (n_obs,) the observation slot of each observed obstacle
    kappa: float
    step_alpha: float  #: the α of each chance constraint this cycle (nan when not risk-aware)
    dropouts: int  #: masked-in measurements that were not finite this cycle
    #: the stop hypothesis of each observed pedestrian over the contingency horizon
    #: (``RaltperConfig.stop_hypothesis``): the contingency is checked against these too
    stopped: list[EllipseSlot] = field(default_factory=list)

    def risk_ellipses(self) -> list[Ellipse]:
        """The κ-ellipses of every observed obstacle and step (for drawing)."""
        k = max(self.kappa, 1e-3)
        return [
            Ellipse(m, k**2 * (c + 1e-9 * np.eye(2)))
            for means, covs in zip(self.means, self.covs, strict=True)
            for m, c in zip(means, covs, strict=True)
        ]


class ObstacleTracks:
    """One tracker per dynamic-obstacle slot of the observation, for one episode."""

    def __init__(
        self,
        config: RaltperConfig,
        scenario: Scenario,
        dt: float,
        n_slots: int,
        shape: Literal["disk", "box"],
        measurement_noise_std: float | None,
        step_alpha: Any,
        *,
        ego_speed: float | None = None,
        ego_reach: float = 0.0,
    ) -> None:
        self.config = config
        self.scenario = scenario
        self.dt = float(dt)
        self.n_slots = int(n_slots)
        self.shape = shape
        self._measurement_std = measurement_noise_std
        self._step_alpha = step_alpha  # callable: n_observed -> α per chance constraint
        #: the ego's top speed (m/s; None: every pair counts as reachable) and how far its
        #: footprint reaches from its reference point (m), for the budget split
        self.ego_speed = ego_speed
        self.ego_reach = float(ego_reach)
        self.tracks = MultiObstacleTracker(self._make_tracker, by_index=True, factory_takes_id=True)
        self._birth_options: dict[int, dict[str, Any]] = {}
        #: the obstacle id each slot's track belongs to (observation key "obstacles_id")
        self._slot_ids: dict[int, int] = {}

    # ------------------------------------------------------------------ priors
    def prior(self, slot: int) -> tuple[float, float, float, dict[str, Any]]:
        """(radius [m], process σ [m/step], measurement σ [m], tracker options) of a slot."""
        peds = self.scenario.pedestrians
        cfg = self.config
        opts = dict(cfg.tracker_options)
        if slot < len(peds):
            p = peds[slot]
            if cfg.tracker == "kf":
                # the KF's lane-keeping reversion acts on y: only for walkers along ±x
                along_x = abs(math.sin(float(p.heading))) < 1e-9
                opts.setdefault("lateral_reversion", p.lateral_reversion if along_x else 0.0)
                opts.setdefault("lateral_reference", p.lateral_reference)
                opts.setdefault("initial_velocity", tuple(float(v) for v in p.velocity))
            return p.radius, p.process_noise_std, p.measurement_noise_std, opts
        r = 0.1 if self._measurement_std is None else self._measurement_std
        q = cfg.obstacle_process_std
        if self.shape == "box":  # cars: speed changes dominate the motion noise
            if cfg.tracker == "kf":
                opts.setdefault("velocity_std", 0.2)
            return 0.0, 0.1 if q is None else q, max(r, 1e-3), opts
        return cfg.obstacle_radius, 0.05 if q is None else q, max(r, 1e-3), opts

    def _make_tracker(self, measurement: np.ndarray, slot: int) -> Any:
        _, q, r, opts = self.prior(slot)
        opts = {**opts, **self._birth_options.get(slot, {})}
        return make_tracker(self.config.tracker, measurement, self.dt, r, q, **opts)

    # ------------------------------------------------------------------ one cycle
    def update(self, obs: dict[str, np.ndarray], horizon: int, long: int) -> CycleObstacles:
        """Track this cycle's measurements; predict ``horizon`` and ``long`` steps."""
        k = self.n_slots
        meas = np.asarray(obs.get(OBSTACLES, np.zeros((0, 2))), dtype=float).reshape(-1, 2)[:k]
        mask = np.asarray(obs.get(OBSTACLES_MASK, np.ones(len(meas))), dtype=bool).reshape(-1)
        mask = mask[: len(meas)]
        if OBSTACLES_ID in obs:
            # a slot whose obstacle changed (sticky slots, highway) restarts its track: the new
            # obstacle must not inherit the old one's position and velocity estimates
            ids = np.asarray(obs[OBSTACLES_ID]).reshape(-1)[:k]
            for i in range(len(meas)):
                new_id = int(ids[i]) if mask[i] else -1
                if self._slot_ids.get(i, new_id) != new_id:
                    self.tracks.drop(i)
                self._slot_ids[i] = new_id
        boxes = self.shape == "box"
        if boxes:
            heading = np.asarray(obs[OBSTACLES_HEADING], dtype=float).reshape(-1)
            size = np.asarray(obs[OBSTACLES_SIZE], dtype=float).reshape(-1, 2)
            speed = np.asarray(obs.get(OBSTACLES_SPEED, np.zeros(len(meas))), dtype=float)
            self._note_births(meas, mask, heading, speed.reshape(-1))
        self.tracks.update(meas, mask)
        n_observed = int(np.count_nonzero(mask))
        cfg = self.config
        margin = cfg.margin if cfg.risk_aware else cfg.nominal_margin
        preds: list[tuple[int, ObstaclePrediction, float]] = []
        for tid, pred in self.tracks.predict(max(horizon, long), self.dt):
            if tid >= k or not mask[tid]:
                continue
            r = self.prior(tid)[0]
            preds.append((tid, pred if boxes else self.with_intent(pred), r + margin))
        alpha = self._step_alpha(n_observed) if cfg.risk_aware else math.nan
        # (κ_row / κ)² of each obstacle's rows: 1, or larger where the budget split gives an
        # unreachable pair less than the reachable ones (docs/math.md 5)
        scales = [np.ones(pred.horizon) for _, pred, _ in preds]
        split = cfg.risk_aware and cfg.risk_budget is not None and cfg.budget_split == "reachable"
        if split and self.ego_speed is not None and preds:
            alpha, scales = self._split(obs, preds, size if boxes else None, horizon)
        kap = self._kappa(alpha)
        slots: list[EllipseSlot | PolygonSlot | None] = [None] * k
        long_preds: list[tuple[EllipseSlot | PolygonSlot, ObstaclePrediction]] = []
        means, covs, radii, observed = [], [], [], []
        stopped: list[EllipseSlot] = []
        for (tid, pred, d_min), scale in zip(preds, scales, strict=True):
            # risk-aware: the tracker's covariances; else mean predictions with a fixed
            # buffer in d_min (0 for the plain nominal MPC)
            cov = pred.covs if cfg.risk_aware else np.zeros_like(pred.covs)
            region = cov * scale[:, None, None]
            slot: EllipseSlot | PolygonSlot
            if boxes:
                body = Polygon.rectangle(
                    float(size[tid, 0]), float(size[tid, 1]), heading=float(heading[tid])
                )
                slot = PolygonSlot(body.A, body.b, pred.means, region, kap, d_min)
                slots[tid] = PolygonSlot(
                    body.A, body.b, pred.means[:horizon], region[:horizon], kap, d_min
                )
            else:
                slot = EllipseSlot(pred.means, region, kap, d_min)
                slots[tid] = EllipseSlot(pred.means[:horizon], region[:horizon], kap, d_min)
                if cfg.stop_hypothesis:
                    stopped.append(stop_hypothesis(pred.means, cov, kap, d_min))
            long_preds.append((slot, pred))
            means.append(pred.means[:horizon])
            covs.append(pred.covs[:horizon])
            radii.append(d_min)
            observed.append(tid)
        return CycleObstacles(
            slots=slots,
            long=long_preds,
            means=np.array(means).reshape(-1, horizon, 2),
            covs=np.array(covs).reshape(-1, horizon, 2, 2),
            d_min=np.array(radii, dtype=float),
            slot_ids=np.array(observed, dtype=int),
            kappa=kap,
            step_alpha=alpha,
            dropouts=int(self.tracks.last_dropouts),
            stopped=stopped,
        )

    def _split(
        self,
        obs: dict[str, np.ndarray],
        preds: list[tuple[int, ObstaclePrediction, float]],
        size: np.ndarray | None,
        horizon: int,
    ) -> tuple[float, list[np.ndarray]]:
        """The reachable split of the risk budget (docs/math.md 5): ``(α of a reachable
        pair, per obstacle the (κ_row / κ)² of its prediction rows)``.

        Row ``k`` (plan step ``k + 1``) of an obstacle is unreachable when its mean is farther
        from the ego's position now than the ego can drive in ``k + 1`` steps at its top speed,
        plus the footprint's reach, ``d_min`` and the obstacle's κ-region at the unreachable
        pairs' κ (its largest standard deviation times κ; a car's rectangle reaches its
        circumradius further, its corners √2 κσ). The ``N · n`` pairs of the horizon are split
        by :func:`~planners.risk.split_budget`; rows beyond the horizon (the contingency's)
        get the same α as a horizon row of their kind. Needs ``ego_speed`` and predictions.
        """
        cfg = self.config
        beta = float(cfg.risk_budget)  # type: ignore[arg-type]
        pairs = horizon * len(preds)
        kap_far = kappa(_FAR_SHARE * (beta / pairs), cfg.bound)  # split_budget's α_far
        speed = float(self.ego_speed)  # type: ignore[arg-type]
        ego = np.asarray(obs[EGO], dtype=float).reshape(-1)[:2]
        reachable = []
        for tid, pred, d_min in preds:
            rows = np.arange(1, pred.horizon + 1, dtype=float)
            sigma = np.sqrt(np.max(np.linalg.eigvalsh(pred.covs), axis=1))
            extent = self.ego_reach + d_min + kap_far * sigma
            if size is not None:  # a car: its rectangle's circumradius, corners √2 κσ
                extent += 0.5 * float(np.hypot(*size[tid])) + (math.sqrt(2) - 1) * kap_far * sigma
            gap = np.hypot(*(pred.means - ego).T)
            reachable.append(gap <= speed * rows * self.dt + extent)
        n_near = int(sum(np.count_nonzero(r[:horizon]) for r in reachable))
        near, far = split_budget(beta, pairs, n_near, _FAR_SHARE)
        ratio = (kap_far / kappa(near, cfg.bound)) ** 2 if far < near else 1.0
        return near, [np.where(r, 1.0, ratio) for r in reachable]

    def with_intent(self, pred: ObstaclePrediction) -> ObstaclePrediction:
        """``pred`` with the entering-intent hypothesis (``RaltperConfig.intent_speed``): a
        pedestrian standing outside the drivable area, at most ``intent_range`` beyond its
        boundary, is predicted to walk in now, along the inward normal of the nearest face at
        ``intent_speed``, and on across (the covariances stay the tracker's). Others pass
        unchanged."""
        cfg = self.config
        v = cfg.intent_speed
        if v is None or pred.horizon < 2:
            return pred
        speed = float(np.hypot(*(pred.means[1] - pred.means[0]))) / self.dt
        if speed >= 0.25 * v:
            return pred
        area = self.scenario.drivable
        norms = np.hypot(area.A[:, 0], area.A[:, 1])
        # where the walk starts: the predicted position before step 1
        start = estimate_now(pred.means)
        out = (area.A @ start - area.b) / norms  # signed distance beyond each face
        face = int(np.argmax(out))
        if not 0.0 < out[face] <= cfg.intent_range:
            return pred
        inward = -area.A[face] / norms[face]
        steps = np.arange(1, pred.horizon + 1, dtype=float)[:, None]
        return ObstaclePrediction(start + steps * (v * self.dt) * inward, pred.covs)

    def _kappa(self, alpha: float) -> float:
        if not self.config.risk_aware:
            return 0.0
        return kappa(alpha, self.config.bound)

    def _note_births(
        self, meas: np.ndarray, mask: np.ndarray, heading: np.ndarray, speed: np.ndarray
    ) -> None:
        """Cars are born at their observed heading and speed (exact in the observation)."""
        live = self.tracks.tracks
        for i in range(len(meas)):
            if not mask[i] or i in live:
                continue
            v, h = float(speed[i]), float(heading[i])
            if self.config.tracker == "kf":
                self._birth_options[i] = {"initial_velocity": (v * math.cos(h), v * math.sin(h))}
            else:  # CTRV trackers: start at the observed heading and speed
                self._birth_options[i] = {"initial_heading": h, "initial_speed": v}


def estimate_now(means: np.ndarray) -> np.ndarray:
    """The obstacle's current position as its prediction implies it: step 1 less one step of
    its predicted motion (step 1 itself for a one-step prediction)."""
    means = np.asarray(means, dtype=float)
    return means[0] - (means[1] - means[0]) if len(means) > 1 else means[0]


def stop_hypothesis(means: np.ndarray, covs: np.ndarray, kappa: float, d_min: float) -> EllipseSlot:
    """The stop hypothesis of a walker (docs/math.md 8) from its prediction ``means`` /
    ``covs`` (the ones its risk slot uses): it stops walking now — each predicted mean loses
    its progress, from the current estimate, along the walker's direction of travel (the
    direction of the prediction's last step, where a lane walker's drift back to its line has
    died out) and keeps its motion across it (that drift) — with the covariance of step 1 on
    every row."""
    means = np.asarray(means, dtype=float)
    rows = len(means)
    here = estimate_now(means)
    travel = means[-1] - means[-2] if rows > 1 else np.zeros(2)
    norm = float(np.hypot(*travel))
    if norm > 1e-9:
        u = travel / norm
        means = means - np.outer((means - here) @ u, u)
    cov = np.asarray(covs, dtype=float)[0]
    return EllipseSlot(means, np.repeat(cov[None], rows, axis=0), kappa, d_min)
