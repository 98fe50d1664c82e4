"""Drawing only: matplotlib frames of a scenario, the ego, pedestrians and a planner overlay.

matplotlib is imported lazily, when the first frame is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from raltper_gym.geometry import Ellipse, Polygon, Shape, boundary
from raltper_gym.scenarios import Scenario

__all__ = ["Renderer", "draw_scenario"]

_OBSTACLE = "#8c8c8c"
_EGO = "#1f77b4"
_PLAN = "#2ca02c"
_RISK = "#d62728"
_PED = "#ff7f0e"


def _patch(shape: Shape, **kw: Any) -> Any:
    from matplotlib.patches import Polygon as MplPolygon

    return MplPolygon(boundary(shape, 96), closed=True, **kw)


def draw_scenario(ax: Any, scenario: Scenario) -> None:
    """Draw the drivable area, static obstacles and goal of ``scenario`` on ``ax``."""
    ax.add_patch(_patch(scenario.drivable, facecolor="#f7f7f7", edgecolor="k", lw=1.5))
    for shape in scenario.static_obstacles:
        ax.add_patch(_patch(shape, facecolor=_OBSTACLE, edgecolor="k", lw=1.0))
    g = scenario.goal
    ax.plot([g[0]], [g[1]], marker="*", ms=14, color="gold", mec="k", zorder=5)


class Renderer:
    """A persistent matplotlib figure that draws one frame per call of :meth:`draw`."""

    def __init__(self, scenario: Scenario, human: bool = False, dpi: int = 80) -> None:
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self._plt = plt
        self.human = human
        xmin, xmax, ymin, ymax = scenario.bounds
        span_x, span_y = xmax - xmin, ymax - ymin
        width = 8.0
        if span_x > 4 * span_y:  # a long lane is drawn in a 20 m window around the ego
            span_x = 20.0
        height = float(np.clip(width * span_y / span_x, 2.5, 8.0)) + 0.6
        self.fig = plt.figure(figsize=(width, height), dpi=dpi)
        self.ax = self.fig.add_subplot(1, 1, 1)
        self._laid_out = False
        if human:
            plt.ion()
            self.fig.show()

    def draw(
        self,
        *,
        scenario: Scenario,
        ego: Polygon,
        trail: np.ndarray,
        pedestrians_true: np.ndarray,
        pedestrians_measured: np.ndarray,
        radii: Sequence[float],
        overlay: dict[str, Any],
        title: str = "",
    ) -> np.ndarray:
        """Draw one frame; returns it as an ``H × W × 3`` uint8 array."""
        from matplotlib.patches import Circle

        ax = self.ax
        ax.clear()
        draw_scenario(ax, scenario)
        if len(trail) > 1:
            ax.plot(trail[:, 0], trail[:, 1], color=_EGO, lw=1.0, alpha=0.6)
        ax.add_patch(_patch(ego, facecolor=_EGO, edgecolor="k", alpha=0.5, lw=1.2))
        for p, r in zip(pedestrians_true, radii, strict=False):
            ax.add_patch(Circle(tuple(p), r, facecolor=_PED, edgecolor="k", zorder=4))
        if len(pedestrians_measured):
            m = np.asarray(pedestrians_measured)
            ax.plot(m[:, 0], m[:, 1], "x", color="k", ms=7, mew=2, zorder=6, label="measured")
        plan = overlay.get("plan")
        if plan is not None and len(plan):
            ax.plot(plan[:, 0], plan[:, 1], "-o", color=_PLAN, ms=2, lw=1.5, label="plan")
        for ell in overlay.get("ellipses", ()):
            if isinstance(ell, Ellipse):
                ax.add_patch(_patch(ell, facecolor="none", edgecolor=_RISK, lw=0.8, alpha=0.7))
        xmin, xmax, ymin, ymax = scenario.bounds
        if xmax - xmin > 4 * (ymax - ymin):  # a long lane: follow the ego
            cx = float(ego.centroid[0])
            xmin, xmax = max(xmin, cx - 6.0), min(xmax, cx + 14.0)
        pad = 0.5
        ax.set_xlim(xmin - pad, xmax + pad)
        ax.set_ylim(ymin - pad, ymax + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        label = overlay.get("label")
        ax.set_title(f"{scenario.name}  {title}" + (f"  [{label}]" if label else ""))
        if not self._laid_out:
            self.fig.tight_layout()
            self._laid_out = True
        canvas: Any = self.fig.canvas
        canvas.draw()
        frame = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        if self.human:
            self._plt.pause(0.001)
        return frame

    def close(self) -> None:
        """Close the figure."""
        self._plt.close(self.fig)
