"""route_graph.png: the route graph drawn as ACE's Fig. 9 draws it.

What it is: :func:`save_route_graph_png`, two panels: on the left the graph in the map frame —
the part travelled at its metric positions (solid), the topological part ahead laid out one leg
along each action's bearing (dashed), connections coloured and labelled by certainty, the
robot's driven path under it when given; on the right the adjacency matrix as a heat map with
the node labels. Matplotlib with the Agg backend, imported only when drawing. What it is not:
anything the mission decides with (it only reads the graph), or the episode's other pictures
(:mod:`ace_bt.runner.plots`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ace_bt.mission.route_graph import GOAL, START, RouteGraph

CMAP = "viridis"
"""Certainty colours (0 dark, 1 bright), one scale for edges and matrix."""


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_route_graph_png(
    path: str | Path,
    graph: RouteGraph,
    trajectory: Sequence[tuple[float, float]] | None = None,
    title: str = "",
) -> Path:
    """Write route_graph.png (see the module docstring); returns the path."""
    plt = _pyplot()
    fig, (ax_g, ax_m) = plt.subplots(
        1, 2, figsize=(13, 6), dpi=100, gridspec_kw={"width_ratios": [1.45, 1.0]}
    )
    try:
        cmap = plt.get_cmap(CMAP)
        draw_graph(ax_g, graph, cmap, trajectory)
        image = draw_matrix(ax_m, graph, cmap)
        fig.colorbar(image, ax=ax_m, fraction=0.046, pad=0.04, label="certainty")
        fig.suptitle(title or "Route graph: travelled (metric) and ahead (topological)")
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return Path(path)


def draw_graph(
    ax: Any,
    graph: RouteGraph,
    cmap: Any,
    trajectory: Sequence[tuple[float, float]] | None = None,
) -> None:
    """The graph panel: edges, nodes, labels, legend."""
    from matplotlib.lines import Line2D

    pos = graph.layout()
    extra: list[Any] = []
    if trajectory is not None and len(trajectory):
        tr = np.asarray(trajectory, dtype=float)
        ax.plot(tr[:, 0], tr[:, 1], color="0.75", lw=2.5, zorder=1)
        extra.append(Line2D([], [], color="0.75", lw=2.5, label="robot's path (estimate)"))
    for e in graph.edges.values():
        a = e.origin if (e.origin is not None and not e.traversed) else pos.get(e.tail)
        b = pos.get(e.head)
        if a is None or b is None:
            continue
        c = graph.certainty(e.key)
        ax.annotate(
            "",
            xy=b,
            xytext=a,
            arrowprops={
                "arrowstyle": "-|>",
                "color": cmap(c),
                "lw": 2.2 if e.traversed else 1.6,
                "ls": "-" if e.traversed else "--",
                "shrinkA": 6,
                "shrinkB": 9,
            },
            zorder=2,
        )
        mid = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0)
        label = f"{c:.2f}" + (f" {e.turn.value[0].upper()}" if e.turn is not None else "")
        ax.annotate(
            label,
            mid,
            fontsize=8,
            ha="center",
            va="center",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": cmap(c), "lw": 0.8},
            zorder=4,
        )
    for node_id, xy in pos.items():
        _draw_node(ax, graph, node_id, xy)
    if GOAL not in pos:
        ax.text(0.99, 0.01, "goal G: no known way to it", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=9, color="tab:red")  # fmt: skip
    if graph.current in pos:
        ax.plot(*pos[graph.current], "o", ms=17, mfc="none", mec="tab:orange", mew=2.0, zorder=4)
        extra.append(
            Line2D(
                [],
                [],
                marker="o",
                ls="",
                ms=12,
                mfc="none",
                mec="tab:orange",
                mew=2.0,
                label="current node",
            )
        )
    ax.legend(
        handles=[
            Line2D([], [], color="0.2", lw=2.2, label="driven (metric)"),
            Line2D([], [], color="0.2", lw=1.6, ls="--", label="ahead (topological)"),
            Line2D([], [], marker="o", ls="", color="tab:blue", label="metric node (c = 1)"),
            Line2D([], [], marker="o", ls="", mfc="white", color="tab:blue", label="topological"),
            Line2D([], [], marker="s", ls="", color="k", label="start"),
            Line2D([], [], marker="*", ls="", color="tab:red", ms=12, label="goal"),
            *extra,
        ],
        loc="best",
        fontsize=8,
        framealpha=0.85,
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.15)
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m)")
    ax.set_title("edges: certainty (colour scale at right) and turn asked (L/R/S)", fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.5)


def _draw_node(ax: Any, graph: RouteGraph, node_id: str, xy: tuple[float, float]) -> None:
    n = graph.nodes[node_id]
    if node_id == START:
        ax.plot(*xy, "s", color="k", ms=9, zorder=5)
    elif node_id == GOAL:
        ax.plot(*xy, "*", color="tab:red", ms=16, zorder=5, mfc="tab:red" if n.metric else "white")
    elif n.metric:
        ax.plot(*xy, "o", color="tab:blue", ms=9, zorder=5)
    else:
        ax.plot(*xy, "o", color="tab:blue", mfc="white", ms=9, zorder=5)
    text = node_id if node_id != GOAL or n.metric else "G (?)"
    ax.annotate(text, xy, xytext=(7, 7), textcoords="offset points", fontsize=10, zorder=6)


def draw_matrix(ax: Any, graph: RouteGraph, cmap: Any) -> Any:
    """The adjacency-matrix panel; returns the image (for a colour bar)."""
    m = graph.matrix
    cmap = cmap.with_extremes(bad="white")  # no connection: white, not the colour of 0
    image = ax.imshow(
        np.ma.masked_equal(m, 0.0), cmap=cmap, vmin=0.0, vmax=1.0, interpolation="nearest"
    )
    ticks = np.arange(len(graph.ids))
    ax.set_xticks(ticks - 0.5, minor=True)
    ax.set_yticks(ticks - 0.5, minor=True)
    ax.grid(which="minor", color="0.85", lw=0.6)
    ax.tick_params(which="minor", length=0)
    ax.set_xticks(ticks, graph.ids)
    ax.set_yticks(ticks, graph.ids)
    ax.set_xlabel("to")
    ax.set_ylabel("from")
    ax.set_title(f"adjacency matrix ({m.shape[0]}×{m.shape[1]})", fontsize=10)
    if m.shape[0] <= 16:
        for (i, j), v in np.ndenumerate(m):
            if v > 0:
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=8,
                        color="k" if v > 0.6 else "w")  # fmt: skip
    return image
