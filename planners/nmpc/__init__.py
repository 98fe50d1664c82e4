"""The RALTPER nonlinear MPC: settings, obstacle slots, the NLP and its results.

from planners.nmpc import NMPCConfig, NMPCProblem, EllipseSlot, PolygonSlot, PlanResult
"""

from __future__ import annotations

from planners.nmpc.config import (
    SUCCESS_STATUSES,
    EllipseSlot,
    NMPCConfig,
    PlanResult,
    PolygonSlot,
)
from planners.nmpc.problem import NMPCProblem

__all__ = [
    "SUCCESS_STATUSES",
    "EllipseSlot",
    "NMPCConfig",
    "NMPCProblem",
    "PlanResult",
    "PolygonSlot",
]
