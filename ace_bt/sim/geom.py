"""Small vectorised polygon and segment helpers for the simulator.

What it is: point-in-polygon (crossing number), point-to-segment distances, polygon edges,
and 2-D ray/segment and ray/circle intersection in numpy. What it is not: shared geometry
for plugins (that is :mod:`ace_bt.geometry`; world polygons never leave the simulator).
"""

from __future__ import annotations

import numpy as np


def contains(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(N,) bool: which of the (N, 2) points lie inside the polygon (M, 2)."""
    pts = np.asarray(pts, dtype=float)
    x, y = pts[:, 0], pts[:, 1]
    inside = np.zeros(pts.shape[0], dtype=bool)
    xj, yj = poly[-1]
    for xi, yi in poly:
        if yi != yj:
            crosses = (yi > y) != (yj > y)
            xint = (xj - xi) * (y - yi) / (yj - yi) + xi
            inside ^= crosses & (x < xint)
        xj, yj = xi, yi
    return inside


def edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends), each (M, 2), of the polygon's closed boundary."""
    return poly, np.roll(poly, -1, axis=0)


def segment_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, S) distances from (N, 2) points to (S, 2)-(S, 2) segments."""
    pts = np.asarray(pts, dtype=float)[:, None, :]
    d = (b - a)[None, :, :]
    ll = np.maximum((d * d).sum(-1), 1e-18)
    t = np.clip(((pts - a[None]) * d).sum(-1) / ll, 0.0, 1.0)
    proj = a[None] + t[..., None] * d
    return np.linalg.norm(pts - proj, axis=-1)


def polygon_distance(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(N,) distance from points to the polygon region (0 inside)."""
    a, b = edges(poly)
    d = segment_distance(pts, a, b).min(axis=1)
    d[contains(poly, pts)] = 0.0
    return d


def ray_segments(origin: np.ndarray, dirs: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(R, S) ray parameter t >= 0 where ray (origin + t dir) crosses segment a-b; inf if
    none. ``dirs`` (R, 2) need not be unit (t is in units of |dir|)."""
    e = b - a  # (S, 2)
    w = a - origin  # (S, 2)
    den = dirs[:, 0:1] * e[None, :, 1] - dirs[:, 1:2] * e[None, :, 0]  # (R, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * dirs[:, 1:2] - w[None, :, 1] * dirs[:, 0:1]) / den
    ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    return np.where(ok, t, np.inf)


def ray_circles(
    origin: np.ndarray, dirs: np.ndarray, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """(R, C) first t >= 0 where unit rays hit circles from outside; inf if none."""
    oc = origin[None, :] - centres  # (C, 2)
    b = dirs @ oc.T  # (R, C)
    cc = (oc * oc).sum(-1) - radii**2  # (C,)
    disc = b * b - cc[None, :]
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(disc)
    t = -b - sq
    ok = (disc >= 0.0) & (t >= 0.0)
    return np.where(ok, t, np.inf)
