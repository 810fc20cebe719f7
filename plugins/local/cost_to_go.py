"""A local cost-to-go window: the navigation function of Brock & Khatib's global dynamic window.

What it is: :func:`cost_to_go` builds a square grid around the robot, in the robot frame, whose
cells cost 1 per metre plus graded penalties (an obstacle gap below ``clearance_m``, a person
gap below ``person_clearance_m``, a distance from the path beyond ``path_slack_m``) and are
impassable only where the robot disc would touch; Dijkstra (scipy.sparse.csgraph, 8-connected,
edge cost = mean of the two cells' costs × length) from the path's sub-goal (where the path
leaves the window, or its end) gives every cell its cost to go. Because the cell costs are
positive, the field has no local minimum but the sub-goal: a pocket, a facade or a narrow gap is
an ordinary part of it, and the way out is downhill. :class:`CostField` looks up the field
(bilinearly) and its descent direction at roll-out end points. Clearance is measured exactly
from cell centres to the obstacle points (a k-d tree), not from a rasterised mask, so the
0.2 m cells do not narrow a gap by quantisation.

What it is not: a planner of its own (it refines the path it is given, inside the window); a
time-dependent field (people are stamped where they are now; the roll-outs check their
predicted motion); it knows nothing beyond the window (the sub-goal stands for it).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class FieldSpec:
    """What shapes the field (lengths in m; costs per metre travelled)."""

    size_m: float  # the window's side, centred on the robot
    resolution: float  # cell side
    radius: float  # the robot disc
    contact_m: float  # an obstacle gap below this is contact (impassable)
    clearance_m: float  # obstacle gaps below this cost extra, linearly up to ...
    clearance_cost: float  # ... this much per metre at contact
    person_radius: float
    person_contact_m: float  # a person gap below this is contact
    person_clearance_m: float  # person gaps below this cost extra, up to ...
    person_cost: float  # ... this much per metre at contact
    path_slack_m: float  # distance from the path that costs nothing
    path_cost: float  # per metre of distance beyond the slack, per metre travelled


_BLOCKED = 1e9
"""The weight of an edge into an impassable cell: finite, so that the graph's structure never
changes (it is built once per window size), and far beyond any real cost to go."""


@lru_cache(maxsize=4)
def _graph(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 8-connected n × n grid as a directed CSR structure: indptr, indices, and per entry
    the two cells and the length in cells (the weights are filled in per field)."""
    r, c = np.divmod(np.arange(n * n), n)
    src, dst, length = [], [], []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == dc == 0:
                continue
            ok = (r + dr >= 0) & (r + dr < n) & (c + dc >= 0) & (c + dc < n)
            src.append(np.nonzero(ok)[0])
            dst.append((r[ok] + dr) * n + c[ok] + dc)
            length.append(np.full(int(ok.sum()), np.hypot(dr, dc)))
    a, b, ln = np.concatenate(src), np.concatenate(dst), np.concatenate(length)
    order = np.lexsort((b, a))
    a, b, ln = a[order], b[order], ln[order]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(a, minlength=n * n))])
    return indptr, b.astype(np.int32), a, b, ln


def _seed_cells(goal: np.ndarray, half: float, res: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The (up to) four cells whose centres surround ``goal`` and their distances from it: the
    field starts at the goal itself, not at a cell centre up to 0.7 of a cell away (or the
    robot would stop short of, or creep on to, the wrong point)."""
    u = (goal + half) / res - 0.5  # continuous cell coordinates (col, row)
    c0 = np.floor(u).astype(int)
    cells, dist = [], []
    for dc in (0, 1):
        for dr in (0, 1):
            col, row = c0[0] + dc, c0[1] + dr
            if 0 <= col < n and 0 <= row < n:
                centre = -half + res * (np.array([col, row]) + 0.5)
                cells.append(row * n + col)
                dist.append(max(1e-6, float(np.hypot(*(centre - goal)))))
    return np.array(cells, dtype=np.int32), np.array(dist)


def _distance(mask_points: np.ndarray, half: float, step: float, m: int) -> np.ndarray:
    """Euclidean distance (m) from each centre of an m × m raster (centres at -half + step·j,
    rows along y) to the nearest of ``mask_points`` (rasterised to it); inf if none."""
    if len(mask_points) == 0:
        return np.full((m, m), np.inf)
    j = np.rint((mask_points + half) / step).astype(int)
    ok = ((j >= 0) & (j < m)).all(axis=1)
    if not ok.any():
        return np.full((m, m), np.inf)
    free = np.ones((m, m), dtype=bool)
    free[j[ok, 1], j[ok, 0]] = False
    return ndimage.distance_transform_edt(free) * step


def graded(gap: np.ndarray, scale: float, cost: float) -> np.ndarray:
    """The graded penalty: ``cost`` at a gap of 0, falling linearly to 0 at ``scale``."""
    return cost * np.clip((scale - gap) / scale, 0.0, 1.0)


def obstacle_gaps(
    xy: np.ndarray, points: np.ndarray, mapped: np.ndarray, map_margin: float, radius: float,
    upper: float,
) -> np.ndarray:  # fmt: skip
    """Edge-to-obstacle gap of a robot disc at each of ``xy`` (N, 2); map cells count
    ``map_margin`` nearer (a cell centre is not the edge it stands for). Capped at ``upper``."""
    gap = np.full(len(xy), upper)
    for pts, extra in ((points, 0.0), (mapped, map_margin)):
        if len(pts):
            d, _ = cKDTree(pts).query(xy, distance_upper_bound=upper + radius + extra)
            gap = np.minimum(gap, d - radius - extra)
    return gap


def person_gaps(
    xy: np.ndarray, people: np.ndarray, radius: float, person_radius: float
) -> np.ndarray:
    """Edge-to-edge gap of a robot disc at each of ``xy`` (N, 2) to the nearest of ``people``."""
    if len(people) == 0:
        return np.full(len(xy), np.inf)
    d = np.hypot(xy[:, None, 0] - people[None, :, 0], xy[:, None, 1] - people[None, :, 1])
    return d.min(axis=1) - radius - person_radius


@dataclass(frozen=True)
class CostField:
    """A cost-to-go field over a window; ``connected`` is False when the robot's cell cannot
    reach the sub-goal (the field is then the straight-line distance to it). The window's axes
    are the map's (``frame``: robot frame → window by a rotation θ and a shift (dx, dy)), so
    that a robot turning on the spot sees the same field: a field drawn in the robot frame
    re-rasterises as it turns, and on a ridge (a person straight ahead) its slope flips side
    with every few millidegrees -- the robot dithers and never leaves."""

    field: np.ndarray  # (n, n), rows along the window's y, columns along its x; finite
    half: float
    resolution: float
    goal: np.ndarray  # the sub-goal (window frame)
    connected: bool
    cost: np.ndarray  # (n, n) the cells' costs per metre (impassable ones capped)
    frame: tuple[float, float, float] = (0.0, 0.0, 0.0)
    slope: tuple[np.ndarray, np.ndarray] | None = None  # smoothed (dF/dx, dF/dy) rasters

    def to_window(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robot-frame coordinates → window coordinates."""
        th, dx, dy = self.frame
        c, s = np.cos(th), np.sin(th)
        return c * x - s * y + dx, s * x + c * y + dy

    def cell_cost(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The cost per metre of the cell at robot-frame (x, y)."""
        u, v = self._uv(*self.to_window(x, y))
        return self.cost[np.rint(v).astype(int), np.rint(u).astype(int)]

    def _uv(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.field.shape[0]
        u = np.clip((x + self.half) / self.resolution - 0.5, 0.0, n - 1.000001)
        v = np.clip((y + self.half) / self.resolution - 0.5, 0.0, n - 1.000001)
        return u, v

    def lookup(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bilinear cost to go at robot-frame (x, y), and the field's gradient there (robot
        frame: dF/dx, dF/dy)."""
        u, v = self._uv(*self.to_window(x, y))
        c0, r0 = np.floor(u).astype(int), np.floor(v).astype(int)
        fu, fv = u - c0, v - r0
        f = self.field
        f00, f01 = f[r0, c0], f[r0, c0 + 1]
        f10, f11 = f[r0 + 1, c0], f[r0 + 1, c0 + 1]
        val = (f00 * (1 - fu) + f01 * fu) * (1 - fv) + (f10 * (1 - fu) + f11 * fu) * fv
        if self.slope is None:
            gx = ((f01 - f00) * (1 - fv) + (f11 - f10) * fv) / self.resolution
            gy = ((f10 - f00) * (1 - fu) + (f11 - f01) * fu) / self.resolution
        else:  # the bilinear slope jumps at cell edges; the smoothed one does not
            gx, gy = (
                (g[r0, c0] * (1 - fu) + g[r0, c0 + 1] * fu) * (1 - fv)
                + (g[r0 + 1, c0] * (1 - fu) + g[r0 + 1, c0 + 1] * fu) * fv
                for g in self.slope
            )
        c, s = np.cos(self.frame[0]), np.sin(self.frame[0])
        return val, c * gx + s * gy, -s * gx + c * gy


def sub_goal(ahead: np.ndarray, half: float, cell: float) -> int:
    """Index of the last of the path samples ``ahead`` (robot frame, in order) before the path
    first leaves the window (shrunk by a cell)."""
    inside = (np.abs(ahead) < half - cell).all(axis=1)
    out = np.nonzero(~inside)[0]
    last = (int(out[0]) - 1) if len(out) else len(ahead) - 1
    return max(last, 0)


def cost_to_go(
    spec: FieldSpec,
    points: np.ndarray,
    mapped: np.ndarray,
    map_margin: float,
    people: np.ndarray,
    ahead: np.ndarray,
    frame: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> CostField:
    """The field for obstacle ``points`` and occupied map cells ``mapped`` (robot frame),
    ``people`` (J, 2) where they stand now, and the path samples ``ahead`` (robot frame, from
    the robot's projection on; 0.1 m apart), over a window ``frame`` (see :class:`CostField`;
    the robot lies at (dx, dy) from its centre)."""
    res = spec.resolution
    n = 2 * max(4, round(0.5 * spec.size_m / res))  # even: the centre lies on cell edges
    half = 0.5 * n * res
    c, s = np.cos(frame[0]), np.sin(frame[0])
    rot = np.array([[c, s], [-s, c]])  # row vectors: p @ rot = R(θ) p

    def win(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        return p @ rot + np.array(frame[1:])

    points, mapped, people, ahead = win(points), win(mapped), win(people), win(ahead)
    centres = -half + res * (np.arange(n) + 0.5)
    cx, cy = np.meshgrid(centres, centres)  # rows along y
    xy = np.stack([cx.ravel(), cy.ravel()], axis=1)
    # distances on a raster of half the cell size whose odd centres are the cells' centres:
    # an exact transform of rasterised points, within 0.25·√2 of a cell of the truth
    fine, m = 0.5 * res, 2 * n + 1
    pick = (slice(1, m, 2), slice(1, m, 2))
    d_pts = _distance(points, half, fine, m)[pick]
    d_map = _distance(mapped, half, fine, m)[pick] - map_margin
    gap_o = (np.minimum(d_pts, d_map) - spec.radius).ravel()
    gap_p = person_gaps(xy, people, spec.radius, spec.person_radius)
    cost = 1.0 + graded(gap_o, spec.clearance_m, spec.clearance_cost)
    cost += graded(gap_p, spec.person_clearance_m, spec.person_cost)
    extra = np.zeros(n * n)
    trusted = ahead
    if len(people) and len(ahead):  # the path is no guide where a person now stands on it
        reach = spec.radius + spec.person_radius + spec.person_clearance_m
        trusted = ahead[person_gaps(ahead, people, 0.0, 0.0) > reach]
    if len(trusted) and spec.path_cost > 0.0:
        d = _distance(trusted, half, fine, m)[pick].ravel()
        extra = spec.path_cost * np.maximum(0.0, np.minimum(d, 2.0 * half) - spec.path_slack_m)
    cost += extra
    # half a cell of optimism: the grid only steers; the roll-outs check contact exactly
    blocked = (gap_o < spec.contact_m - 0.5 * res) | (gap_p < spec.person_contact_m - 0.5 * res)
    capped = np.minimum(cost, 1.0 + spec.clearance_cost + spec.person_cost).reshape(n, n)
    cost[blocked] = _BLOCKED
    k = sub_goal(ahead, half, res) if len(ahead) else -1
    goal = ahead[k] if k >= 0 else np.zeros(2)

    def cell_of(p: np.ndarray) -> int:
        c = np.clip(np.floor((p + half) / res).astype(int), 0, n - 1)
        return int(c[1] * n + c[0])

    seed = cell_of(goal)
    while k > 0 and cost[seed] >= _BLOCKED:  # a blocked sub-goal: the last free one
        k -= 1
        goal, seed = ahead[k], cell_of(ahead[k])
    field = np.full(n * n, np.inf)
    if cost[seed] < _BLOCKED:
        indptr, indices, a, b, length = _graph(n)
        w = np.where(
            (cost[a] >= _BLOCKED) | (cost[b] >= _BLOCKED),
            _BLOCKED,
            0.5 * (cost[a] + cost[b]) * length * res,
        )
        # a source node (the last) joined to the cells round the goal by their distances
        cells, dist = _seed_cells(goal, half, res, n)
        w_src = np.where(cost[cells] >= _BLOCKED, _BLOCKED, dist * cost[cells])
        graph = csr_matrix(
            (np.concatenate([w, w_src]), np.concatenate([indices, cells]),
             np.concatenate([indptr, [indptr[-1] + len(cells)]])),
            shape=(n * n + 1, n * n + 1),
        )  # fmt: skip
        field = dijkstra(graph, directed=True, indices=n * n, min_only=True)[: n * n]
        field[field >= _BLOCKED] = np.inf
    field = field.reshape(n, n)
    field = _fill(field, res * (1.0 + spec.clearance_cost))
    robot = cell_of(np.array(frame[1:]))
    connected = bool(np.isfinite(field.ravel()[robot]))
    if not connected:  # no way inside the window: head for the sub-goal in a straight line
        field = np.hypot(cx - goal[0], cy - goal[1])
    else:
        field = np.where(np.isfinite(field), field, np.nanmax(field[np.isfinite(field)]) + 1.0)
    # the descent direction from a field smoothed over a cell: an 8-connected Dijkstra metric's
    # slope turns by up to 22.5 degrees from cell to cell (a cell boundary beside the robot
    # made its heading cost jump and stood it still; generated city, seed 11)
    gy, gx = np.gradient(ndimage.gaussian_filter(field, 1.0, mode="nearest"), res)
    return CostField(field, half, res, goal, connected, capped, frame, (gx, gy))


def _fill(field: np.ndarray, step: float, rings: int = 3) -> np.ndarray:
    """Give impassable cells next to reachable ones (up to ``rings`` cells deep) the least
    neighbouring value plus ``step`` per ring: roll-outs end in them when the grid's contact
    test is stricter than the exact one, and must still see a slope there."""
    out = field.copy()
    for _ in range(rings):
        inf = ~np.isfinite(out)
        if not inf.any():
            break
        low = ndimage.minimum_filter(np.where(inf, np.inf, out), size=3, mode="nearest")
        out = np.where(inf & np.isfinite(low), low + step, out)
    return out
