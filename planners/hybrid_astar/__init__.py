"""Hybrid A*: the initial path search of RALTPER (paper Algorithm 1, line 4), with a work budget.

The search (Dolgov et al., 2010) expands continuous poses ``(x, y, θ)`` with arcs of constant
curvature, forward and (optionally) in reverse, and keeps one pose per cell of an
``(x, y, θ)`` grid. Its cost-to-go estimate is the larger of the Euclidean distance and a
holonomic distance with obstacles (a 2-D Dijkstra from the goal over the cells where a disk of
the footprint's inradius fits). Every few expansions, and always near the goal, it tries an
analytic shot to the goal: the shortest Reeds–Shepp path (Dubins when reverse is not allowed),
accepted when it is collision-free.

Collision checks are exact: the footprint placed at a pose must keep a distance greater than
``collision_margin`` from every obstacle, and its corners must lie in the (convex) drivable
polygon. They are made fast by a precomputed clearance grid that settles most poses without
geometry (the pose is surely free when the clearance of the reference point exceeds the
footprint's circumradius, surely in collision when it is below the inradius), and by pure-Python
exact tests (separating axes, point–polygon distances, an affine map that turns an ellipse
into the unit disk) for the rest.

With ``swept_check`` (the default) a motion is checked at the midpoints of sub-steps no longer
than ``collision_step``, with the margin raised by how far any footprint point can move within
half a sub-step: then every pose along the continuous path, not only the samples, keeps
``collision_margin`` from the obstacles and stays in the drivable area.

The search's budget is a number of node expansions (``HybridAStarConfig.max_expansions``), so
that a result never depends on how busy the machine is; a wall-clock budget
(``time_budget_s``) is off unless set, for real-time use.

One concept per module, each importing only the ones before it:

* :mod:`~planners.hybrid_astar.config`: :class:`HybridAStarConfig`, :class:`HybridAStarResult`;
* :mod:`~planners.hybrid_astar.curves`: :class:`PathPiece`, driving and sampling pieces,
  Reeds–Shepp and Dubins paths;
* :mod:`~planners.hybrid_astar.footprint`: :class:`FootprintChecker`, the exact obstacle tests
  and the clearance (distance) field;
* :mod:`~planners.hybrid_astar.heuristic`: the holonomic-with-obstacles cost-to-go estimate;
* :mod:`~planners.hybrid_astar.search`: :class:`HybridAStar` and :func:`hybrid_astar`.

Example::

    from raltper_gym.scenarios import open_area_paper
    from planners.hybrid_astar import hybrid_astar

    result = hybrid_astar(open_area_paper())
    result.success, result.path.shape, result.length
"""

from planners.hybrid_astar.config import HybridAStarConfig, HybridAStarResult
from planners.hybrid_astar.curves import (
    PathPiece,
    PoseLike,
    dubins_path,
    dubins_paths,
    integrate_pieces,
    pieces_length,
    reeds_shepp_path,
    reeds_shepp_paths,
    sample_pieces,
)
from planners.hybrid_astar.footprint import FootprintChecker
from planners.hybrid_astar.search import HybridAStar, hybrid_astar

__all__ = [
    "FootprintChecker",
    "HybridAStar",
    "HybridAStarConfig",
    "HybridAStarResult",
    "PathPiece",
    "PoseLike",
    "dubins_path",
    "dubins_paths",
    "hybrid_astar",
    "integrate_pieces",
    "pieces_length",
    "reeds_shepp_path",
    "reeds_shepp_paths",
    "sample_pieces",
]
