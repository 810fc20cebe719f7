"""Drawing a world to a PNG (``ace-bt world show``): areas, curbs, ramps, obstacles,
intersections, streets, pedestrians, start, goal, course, and optionally a trajectory.

What it is: :func:`world_figure` (the matplotlib figure: world frame, metres, a legend of
what is drawn, the world's name and goal in the title) and :func:`draw_world` (that figure
saved to a PNG), with the Agg backend, imported only here. What it is not: part of the
simulation (the core never imports a drawing library).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ace_bt.sim.ground import ground_of
from ace_bt.sim.spec import WorldSpec
from ace_bt.sim.wall import inside

AREA_COLOURS = {
    "street": "#9e9e9e",
    "sidewalk": "#e0d6c2",
    "ramp": "#f2b84b",
    "crosswalk": "#ffffff",
}
OBSTACLE_COLOURS = {
    "building": "#8d6e63",
    "car": "#1e88e5",
    "bench": "#43a047",
    "pole": "#212121",
    "fence": "#e53935",
    "tree": "#2e7d32",
    "bin": "#546e7a",
    "bike_stand": "#8e24aa",
    "kiosk": "#00897b",
}


@inside
def world_figure(spec: WorldSpec, *, trajectory: Any = None) -> Any:
    """The figure of ``spec`` (the caller closes it): areas, curbs, obstacles, the street
    graph, pedestrians, places, start, course and ``trajectory`` ((N, 2) world-frame points),
    with a legend beside the map naming each kind drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Polygon

    x0, y0, x1, y1 = spec.bounds
    w = 12.0
    fig, ax = plt.subplots(figsize=(w + 3.2, w * (y1 - y0) / (x1 - x0) + 0.6))
    legend: dict[str, Any] = {}
    for a in spec.areas:
        col = AREA_COLOURS.get(a.kind, "#cccccc")
        ax.add_patch(Polygon(a.polygon, closed=True, fc=col, ec="none", zorder=1))
        legend.setdefault(a.kind, Patch(fc=col, ec="#888888", lw=0.3, label=a.kind))
    curbs = ground_of(spec).curbs()
    for c in curbs:
        ax.plot([c.a[0], c.b[0]], [c.a[1], c.b[1]], color="#b71c1c", lw=0.8, zorder=2)
    if curbs:
        legend["curb"] = Line2D([], [], color="#b71c1c", lw=0.8, label="curb")
    for ob in spec.obstacles:
        col = OBSTACLE_COLOURS.get(ob.kind, "#6d4c41")
        if ob.circle is not None:
            ax.add_patch(
                Circle(ob.circle[:2], max(ob.circle[2], 0.15), fc=col, ec="none", zorder=3)
            )
        else:
            ax.add_patch(
                Polygon(ob.polygon, closed=True, fc=col, ec="k", lw=0.3, alpha=0.9, zorder=3)
            )
        legend.setdefault(f"ob:{ob.kind}", Patch(fc=col, ec="k", lw=0.3, label=ob.kind))
    inters = spec.intersections
    for a, b in spec.streets:
        pa, pb = inters[a], inters[b]
        ax.plot([pa[0], pb[0]], [pa[1], pb[1]], color="#3949ab", lw=0.6, ls=":", zorder=4)
    for k, (x, y) in inters.items():
        ax.plot(x, y, "s", color="#3949ab", ms=4, zorder=5)
        ax.annotate(
            k,
            (x, y),
            textcoords="offset points",
            xytext=(3, 3),
            fontsize=6,
            color="#1a237e",
            zorder=6,
        )
    if inters:
        legend["graph"] = Line2D(
            [],
            [],
            color="#3949ab",
            lw=0.6,
            ls=":",
            marker="s",
            ms=4,
            label="intersection, street",
        )
    if spec.course:
        c = np.array(spec.course)
        ax.plot(c[:, 0], c[:, 1], color="#00897b", lw=1.0, ls="--", zorder=6)
        legend["course"] = Line2D([], [], color="#00897b", lw=1.0, ls="--", label="course")
    for p in spec.pedestrians:
        col = "#8e24aa" if p.knows else "#ef6c00"
        ax.add_patch(Circle(p.at, 0.6, fc=col, ec="k", lw=0.3, zorder=7))
        ax.annotate(p.id, p.at, textcoords="offset points", xytext=(3, -8), fontsize=6, zorder=7)
        if p.walk is not None:
            wp = np.array(p.walk.path)
            ax.plot(wp[:, 0], wp[:, 1], color=col, lw=0.5, zorder=7)
        label = "pedestrian who knows the way" if p.knows else "pedestrian who does not"
        legend.setdefault(label, _dot(Line2D, col, label, ms=8))
    for name, (x, y) in spec.places.items():
        ax.plot(x, y, "*", color="#fdd835", mec="k", ms=14, zorder=8)
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(6, 4), fontsize=8, zorder=8)
    if spec.places:
        legend["place"] = Line2D(
            [],
            [],
            ls="",
            marker="*",
            color="#fdd835",
            mec="k",
            ms=12,
            label=f"place (goal: {spec.goal_name})",
        )
    sx, sy, syaw = spec.robot_start
    ax.add_patch(Circle((sx, sy), 0.4, fc="#d50000", ec="k", zorder=9))
    ax.arrow(
        sx, sy, 2.0 * math.cos(syaw), 2.0 * math.sin(syaw), width=0.2, color="#d50000", zorder=9
    )
    legend["start"] = _dot(Line2D, "#d50000", "robot start and heading", ms=7)
    if trajectory is not None and len(trajectory):
        t = np.asarray(trajectory, dtype=float)
        ax.plot(t[:, 0], t[:, 1], color="#d50000", lw=1.0, zorder=9)
        legend["path"] = Line2D([], [], color="#d50000", lw=1.0, label="driven path (true)")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(f"{spec.name}  (goal: {spec.goal_name})")
    ax.set_xlabel("x (m), world frame")
    ax.set_ylabel("y (m), world frame")
    ax.legend(
        handles=list(legend.values()),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
        frameon=False,
    )
    fig.tight_layout()
    return fig


def _dot(line2d: Any, colour: str, label: str, ms: float) -> Any:
    return line2d([], [], ls="", marker="o", color=colour, mec="k", mew=0.3, ms=ms, label=label)


def draw_world(
    spec: WorldSpec, path_png: str | Path, *, trajectory: Any = None, dpi: int = 110
) -> None:
    """Draw ``spec`` to ``path_png`` (:func:`world_figure`).

    Args:
        spec: the world.
        path_png: output file.
        trajectory: optional (N, 2) world-frame points drawn as a line.
        dpi: resolution of the PNG.
    """
    import matplotlib.pyplot as plt

    fig = world_figure(spec, trajectory=trajectory)
    try:
        fig.savefig(path_png, dpi=dpi)
    finally:
        plt.close(fig)
