"""The RALTPER nonlinear MPC: settings, obstacle slots, the NLP and its results.

from planners.nmpc import NMPCConfig, NMPCProblem, EllipseSlot, PolygonSlot, PlanResult

``NMPCConfig.backend`` picks the solver (:mod:`planners.nmpc.backends`: IPOPT, fatrop,
SQP-RTI, whose QP solvers are in :mod:`planners.nmpc.qp`); ``NMPCConfig.codegen`` compiles
its functions once (:mod:`planners.nmpc.codegen`).
"""

from __future__ import annotations

from planners.nmpc.config import (
    BACKENDS,
    QP_SOLVERS,
    SUCCESS_STATUSES,
    EllipseSlot,
    NMPCConfig,
    PlanResult,
    PolygonSlot,
)
from planners.nmpc.problem import DistanceBlock, NMPCProblem, StageStructure

__all__ = [
    "BACKENDS",
    "QP_SOLVERS",
    "SUCCESS_STATUSES",
    "DistanceBlock",
    "EllipseSlot",
    "NMPCConfig",
    "NMPCProblem",
    "PlanResult",
    "PolygonSlot",
    "StageStructure",
]
