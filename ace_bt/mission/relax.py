"""The driven part of the route graph relaxed as a mass-spring system (ALGORITHMS §8, Rybski).

What it is: :func:`relax`. The nodes joined by driven connections are masses; each driven
connection is a linear spring whose rest length is the straight-line odometric displacement
along it, and each pair of consecutive driven connections through a node is a torsional spring
whose rest angle is the odometric heading change between them (odometry is one continuous
frame, so both come from the poses each edge recorded); stiffness is the odometry's certainty
(σ proportional to the distance driven). Metric nodes are held by springs to their matched
positions (their σ), the start to the map origin. The minimum-energy configuration
(scipy.optimize.least_squares) places the nodes reached without a matched detection between
the ones that were, and spreads the error round a loop closed by merging a revisited node.

What it is not: a change to the graph (it returns positions; the caller decides what to do
with them, and the graph logs what it changes), or SLAM (the map frame stays the SLAM
estimate's; this only redistributes the route graph's own positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ace_bt.geometry import wrap_angle
from ace_bt.mission.route_graph import START, RouteEdge, RouteGraph


@dataclass(frozen=True)
class RelaxParams:
    """Spring stiffnesses, as the σ of what each spring measures."""

    distance_sigma: float = 0.02  # σ of an odometric displacement, per metre driven
    distance_floor: float = 0.1  # σ (m) of the shortest displacement
    heading_sigma_deg: float = 3.0  # σ of the heading change between consecutive edges
    anchor_floor: float = 0.05  # σ (m) below which an anchor is not held tighter


@dataclass(frozen=True)
class Relaxed:
    """The result: ``positions`` of the nodes on driven edges, and the energy (sum of squared
    normalised spring extensions) before and after."""

    positions: dict[str, tuple[float, float]]
    energy_before: float
    energy_after: float


def _springs(graph: RouteGraph) -> tuple[list[RouteEdge], list[tuple[RouteEdge, RouteEdge]]]:
    """The driven edges, and the consecutive pairs (driven into a node, then out of it)."""
    driven = [e for e in graph.edges.values() if e.traversed and e.odometry is not None]
    pairs = [(a, b) for a in driven for b in driven if a.head == b.tail and a is not b]
    return driven, pairs


def _displacement(e: RouteEdge) -> tuple[float, float]:
    o = e.odometry
    assert o is not None
    return (o.end.x - o.start.x, o.end.y - o.start.y)


def relax(graph: RouteGraph, params: RelaxParams | None = None) -> Relaxed:
    """Relax the driven part of ``graph`` (see the module docstring). Nodes with no position
    yet start at the layout's guess."""
    p = params or RelaxParams()
    edges, pairs = _springs(graph)
    names = sorted({n for e in edges for n in (e.tail, e.head)}, key=graph.ids.index)
    if not names:
        return Relaxed({}, 0.0, 0.0)
    index = {n: i for i, n in enumerate(names)}
    layout = graph.layout()
    x0 = np.array([layout.get(n, (0.0, 0.0)) for n in names], dtype=float).ravel()
    anchors = [
        (index[n], graph.nodes[n].xy, max(graph.nodes[n].sigma, p.anchor_floor))
        for n in names
        if (graph.nodes[n].metric or n == START) and graph.nodes[n].xy is not None
    ]
    sig_h = math.radians(p.heading_sigma_deg)

    def residuals(x: np.ndarray) -> np.ndarray:
        pos = x.reshape(-1, 2)
        out = []
        for e in edges:
            d = pos[index[e.head]] - pos[index[e.tail]]
            rest = math.hypot(*_displacement(e))
            sigma = max(p.distance_sigma * e.odometry.distance, p.distance_floor)  # type: ignore[union-attr]
            out.append((math.hypot(d[0], d[1]) - rest) / sigma)
        for a, b in pairs:
            da = pos[index[a.head]] - pos[index[a.tail]]
            db = pos[index[b.head]] - pos[index[b.tail]]
            turn = math.atan2(db[1], db[0]) - math.atan2(da[1], da[0])
            oa, ob = _displacement(a), _displacement(b)
            rest = math.atan2(ob[1], ob[0]) - math.atan2(oa[1], oa[0])
            out.append(float(wrap_angle(turn - rest)) / sig_h)
        for i, xy, sigma in anchors:
            out.extend((pos[i] - np.asarray(xy)) / sigma)
        return np.asarray(out, dtype=float)

    before = float(np.sum(residuals(x0) ** 2))
    fit = least_squares(residuals, x0, method="lm" if residuals(x0).size >= x0.size else "trf")
    pos = fit.x.reshape(-1, 2)
    return Relaxed(
        {n: (float(pos[i, 0]), float(pos[i, 1])) for n, i in index.items()},
        before,
        float(np.sum(fit.fun**2)),
    )
