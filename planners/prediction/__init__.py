"""Obstacle tracking and prediction: measured centres -> :class:`ObstaclePrediction`.

This is the "tracker (Kalman) -> prediction" box of the pipeline (``docs/math.md`` section 4,
paper III-A and Illustrative Example 2). Each tracker filters noisy measurements of one
obstacle centre ``(x, y)`` (world frame, metres) taken every ``dt`` seconds, and predicts the
centre ``N`` steps ahead as Gaussians ``N(means[k], covs[k])``, ``k = 1..N``, by propagating
``P_{k+1|k} = F P F^T + Q`` (linearised for the EKF, sigma points for the UKF, a moment-matched
mode mixture for the IMM) and keeping the 2 x 2 position block.

Trackers (all satisfy the :class:`Tracker` protocol and derive from
:class:`~planners.prediction.base.FilterTracker`):

* :class:`ConstantVelocityKF` (``kf.py``) -- linear KF, state ``(x, y, vx, vy)``, optionally
  with a lane-keeping lateral reversion ``y_{k+1} = y_k + vy dt + beta (y_ref - y_k) + w``.
* :class:`CTRVEKF` (``ekf.py``) / :class:`CTRVUKF` (``ukf.py``) -- state
  ``s = (x, y, theta, v, omega)`` with the CTRV model of ``docs/math.md`` section 4 (``ctrv.py``):
  ``s_k = s_{k-1} + [v cos(theta) T, v sin(theta) T, omega T, 0, 0]``.
* :class:`IMMTracker` (``imm.py``) -- an IMM over a CV mode and the CTRV mode on the common
  5-D state.

Noise conventions (all trackers): standard deviations are *per filter step* ``dt``; the
process noise is additive and diagonal, ``Q = diag(std**2)``, added after the motion step
(e.g. ``process_std`` is the paper's 0.05 m position random walk per step). Predicting with
another step ``dt'`` scales ``Q`` by ``dt' / dt`` (variances of a random walk grow linearly in
time). Measurement noise is ``R = measurement_std**2 I`` (m^2).

:class:`MultiObstacleTracker` (``multi.py``) keeps one tracker per obstacle (association by
id, by slot index, or gated nearest neighbour; births, deaths, sensor dropouts);
:func:`make_tracker` and :class:`TrackerConfig` (``factory.py``) build a tracker by kind.
"""

from planners.prediction.base import ObstaclePrediction, Tracker
from planners.prediction.ekf import CTRVEKF
from planners.prediction.factory import TrackerConfig, TrackerKind, make_tracker
from planners.prediction.imm import IMMTracker
from planners.prediction.kf import ConstantVelocityKF
from planners.prediction.multi import MultiObstacleTracker, Track
from planners.prediction.ukf import CTRVUKF

__all__ = [
    "CTRVEKF",
    "CTRVUKF",
    "ConstantVelocityKF",
    "IMMTracker",
    "MultiObstacleTracker",
    "ObstaclePrediction",
    "Track",
    "Tracker",
    "TrackerConfig",
    "TrackerKind",
    "make_tracker",
]
