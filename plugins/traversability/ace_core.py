"""The ACE neighbour rule (ALGORITHMS §2) as plain numpy functions.

What it is: classification of one LMS400 scan (map-frame points, z relative to the driving
plane, rows in beam order, NaN rows for beams without return) given the previous scan and its
classes. What it is not: the stage plugin (:mod:`.ace_neighbours`), the frame transform or the
counting grid (:mod:`.counting_grid`).

The rule, for every new point x_i with candidates x_{t,i-k..i+k} and x_{t-1,i-k..i+k}:
x_i is traversable if (a) ``z_lower < z_i < z_upper``, or (b) ``|z_i - z_nn| < z_diff`` and
its nearest candidate x_nn is traversable. The first scan uses (a) alone.

Two formulations are offered (``rule``):

``"paper"`` — the literal reading. x_nn is the single nearest candidate over both scans; when
it lies in the previous scan its class is known; when it is a point of the current scan the
class follows the chain of nearest neighbours (open: resolved as the least fixed point,
"propagate outward from the points that pass (a) until nothing changes"), computed with
pointer doubling (log2 n vectorised sweeps). A chain that closes on itself without reaching a
point passing (a) or the previous scan stays non-traversable.

``"components"`` (default) — the same two conditions with the within-scan propagation as
connected components. The literal rule presumes the previous scan lies nearer than the
in-scan neighbours (the real LMS400 scans at hundreds of Hz: a few mm between scans). At the
simulated rate (one scan per control step: ~5 cm between scans at 1 m/s against ~1.5 cm
between beams) the nearest candidate is practically always an in-scan neighbour, nearest
neighbour pairs close on themselves, and the region can neither grow across scans nor along
a ramp. So each point gets its nearest candidate *in each scan*: its nearest in-scan
candidate on either side (i-k..i-1, i+1..i+k) is a within-scan link when ``|dz| < z_diff``,
and its nearest previous-scan candidate is a cross-scan link when ``|dz| < z_diff`` and that
candidate is traversable. The within-scan links form components (the propagation "outward
until nothing changes" in closed form); a component is traversable if one of its points
passes (a) or if at least ``vote`` of its points that have a previous-scan candidate hold a
cross-scan link (``vote = 0``: any one link, the literal "propagation" semantics).

Additions to the paper's rule, each measured in bench/bench_perception.py (each can be
switched off, which gives the paper's rule in its components form):

- ``common_mode``: cross-scan height changes are taken relative to the scan's median change.
  The shaking pitch (1° at 2.8 m ≈ ±5 cm, up to 1.5 cm per scan) moves a whole scan at once;
  on a ramp, that drift plus the ramp's own change per scan exceeds ``z_diff`` now and then,
  and one broken scan loses the ramp for good (nothing re-seeds it: it is outside (a)).
- ``slope_max``/``slope_tol`` (with ``veto``): a cross-scan link also needs
  ``|dz| <= slope_max * d_xy + slope_tol``. A vertical curb face seen head-on by the tilted
  scanner climbs by ``travel * tan(depression)`` per scan (~1.4 cm at 0.8 m/s) with no
  horizontal displacement, which ``z_diff`` alone lets through scan after scan; a point that
  climbs so also loses its within-scan links (``veto``).
- ``history_slope``: the same guard over ``history`` scans (same beam index, compensated
  height change against the distance the hit moved): a face's climb accumulates over a few
  scans above the noise that hides it from one scan to the next; ramps and level ground move
  their hits far for little height.
- ``chord_slope_max``: a point where the scan line climbs faster than this over the chord
  x_{i-2} .. x_{i+2} neither links nor inherits: a face seen obliquely is a chain of small
  in-scan steps (slope ``tan(depression)``) that ``z_diff`` alone would propagate along.
  Condition (a) still holds for such points (the paper's rule).

- ``column`` (with ``column_radius``, ``column_dz``, ``column_k``, ``column_overrides_a``):
  the map-frame height memory of :mod:`.ace_memory`. A point is a *face* when one of the
  last ``column`` scans (heights moved into this scan's frame with the common-mode changes)
  has a point within ``column_radius`` horizontally of it but more than ``column_dz`` above
  or below: ground has one height per place, a vertical face many. Under shaking a face
  seen head-on may climb only a few mm per scan (a pitch change cancels the travel) and its
  points drift horizontally with the pitch error, so no per-scan guard sees it; the column
  does within a few scans. Faces so found neither link nor inherit, and (with
  ``column_overrides_a``) are non-traversable even inside the band of (a), where shaking
  puts low face points. Candidates: ``column_k`` points on either side of where the point
  falls along the scan line in each remembered scan (beam indices do not follow a place
  as the robot moves). The memory's frame follows each beam's median height change since
  the previous scan (``column_same_beam``; the links' nearest-neighbour common mode is
  biased by ~1 mm per scan, which 8 scans of memory would accumulate). Measured on the
  full munich_mini course (seed 1, bench/bench_perception.py), share of curb-face points
  traversable: 0.050 -> 0.000 without shaking, 0.628 -> 0.006 with it
  (seed 2: 0.069 -> 0.000 and 0.664 -> 0.027); level 0.996 -> 0.995 and 0.992 -> 0.990,
  ramps unchanged within 0.001. Cost ~0.25 ms per 211-point scan (unloaded).

- ``lip_dz`` (with ``lip_slope``): the *lips* of height steps along the scan line
  (:func:`step_lips`), for g^t rather than the classes. Where two consecutive valid points
  differ in height by more than ``lip_dz`` and more steeply than ``lip_slope`` per metre
  between them, the upper one lies at the step's edge (a drop seen from above shows no face:
  the scan line jumps from the lip over the step's shadow to the lower ground; a step seen
  from below, from its face to its top). Without it a drop is blocked only through its lower
  side being non-traversable, and a lower level joined to the robot's by a ramp is
  traversable (known limits, below): the ramp's own side edges (a step from 0 at its top to
  the full curb at its foot, between the ramp and the raised sidewalk beside it) and the
  curb next to a ramp showed no occupied cells from the sidewalk, and the robot cut over
  them (issue 14, item 5: generated cities, curb contacts of every planner). The lips keep
  their class (they are ground, and the next scan inherits from them as before);
  :class:`.ace_neighbours.AceNeighbours` counts, for each traversable lip, every point in
  its g^t cell as blocked and the lip as ``lip_weight`` further blocked hits, because the
  step's edge lies in that cell (one point among the cell's ~5 of a scan line would not make
  it occupied, nor would the lip's cell alone when other scan lines cross the edge's cell
  beside their lips: measured on tests/test_traversability_ramp_edges.py's corner ramp,
  0.6-1.0 of a side edge's cells occupied without the weight, 0.8-1.0 with 4; the cells
  beside keep their counts). The cost: the cell holding a curb's edge is now occupied from
  the sidewalk too, so the sidewalk is up to one cell narrower in g^t than before (generated
  city seed 1, course seed 1: the legacy dynamic_window no longer squeezes between the curb
  and a person standing 1.55 m from it, and the run ends stuck at 40 s). Ramps climb at
  most 0.1 per metre; a drop's shadow is about range / sensor height ≈ 2.5 times its height
  long, a slope of 0.4.

Known limits (measured): under shaking, the first scan or two that reach a face head-on
can still be traversable (the shaking pitch puts them inside the band of (a) before the
column has formed: the remaining misses, 0.006 of face points on seed 1, 0.027 on seed 2);
the common mode is the median change of the scan's ground beams (both heights within
``common_band`` of the driving plane; all beams when fewer than ``common_min``), so a face
covering more than half of those sets it. Before ``common_band`` the median was over all
beams: turning towards a facade, the beams sweeping up the wall biased it by ~7 mm per scan,
the height memory accumulated that past ``column_dz`` within 3 scans and the column test
marked level sidewalk as faces (worlds/narrow.yaml, seed 1: a phantom streak mid-sidewalk
stopped every planner; on munich_mini, bench_perception, level share 0.995 -> 0.994 and
0.990 unchanged with shaking, faces 0.000 / 0.006 unchanged). A lower level joined to the
robot's by a ramp becomes traversable and stays so (it is reachable: the rule has no notion
of carriageway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.traversability.ace_memory import column_faces
from scipy.spatial import cKDTree

RULES = ("components", "paper")


@dataclass(frozen=True)
class AceRule:
    """Parameters of the neighbour rule (paper values as defaults, ACE §VI).

    Attributes:
        k: neighbourhood half-width in beam indices.
        z_lower: condition (a) lower height bound (m, relative to the driving plane).
        z_upper: condition (a) upper height bound (m).
        z_diff: condition (b) largest height step to a traversable nearest neighbour (m).
        rule: "components" (default) or "paper" (the literal single-nearest-neighbour rule).
        vote: "components" only: fraction of a component's points with a previous-scan
            candidate that must hold a cross-scan link; 0 means any one.
        slope_max: cross-scan links need |dz| <= slope_max * d_xy + slope_tol; inf: off.
        slope_tol: height tolerance of that guard (m), for range noise.
        chord: half-length (beams) of the in-scan chord for ``chord_slope_max``.
        chord_slope_max: in-scan climb (dz / d_xy over the chord) above which a point
            neither links nor inherits; inf: off.
        veto: a point failing the cross-scan slope guard also loses its in-scan links.
        common_mode: cross-scan dz relative to the scan's median dz (shaking).
        common_band: the median is taken over the beams whose heights, in both scans, lie
            within this of the driving plane (ground, where the shaking shows alone: beams
            sweeping up a wall as the robot turns biased an all-beam median by ~7 mm per
            scan, which the height memory accumulated into phantom faces on level ground);
            over all beams when fewer than ``common_min`` beams qualify; inf: all beams.
        common_min: see ``common_band``.
        common_max: the cross-scan median change is clipped to ± this (m): more than the
            shaking moves one scan against the last (SPEC's 1° at 1 Hz plus 0.05° per scan,
            scans at 20 Hz; measured at most 3.1 cm in the synthetic sidewalk and crossing
            drives). The history test, over several scans, is not clipped.
            Unclipped, a scan line that crossed a curb down all at once (driving head-on
            towards the street) was taken for a pitch change, and the street inherited
            "traversable" from the sidewalk (narrow world, seed 1: the robot turned the
            corner onto the street's curb).
        guard_compensated: the slope guard uses the compensated dz too.
        history: how many scans back ``older`` is (the stage keeps them).
        history_slope: a beam whose hit changed height (relative to the scan's median
            change) faster than this per metre it moved since ``older`` neither links nor
            inherits; inf: off.
        history_tol: height tolerance of that test (m).
        column: scans of height memory for the column test (0: off); see
            :mod:`.ace_memory`.
        column_k: candidates on either side along the scan line in each remembered scan.
        column_radius: a remembered point within this horizontal distance (m) ...
        column_dz: ... more than this above or below (m) makes the point a face: it
            neither links nor inherits.
        column_overrides_a: a face found so is non-traversable even inside the band of
            condition (a) (shaking moves face points into it).
        column_same_beam: the memory's frame follows each beam's median height change
            (else the nearest-neighbour common mode of the links).
        lip_dz: consecutive valid points of a scan more than this apart in height (m) ...
        lip_slope: ... and more steeply than this (height / horizontal distance) mark a
            step; its upper point is a lip (see :func:`step_lips`); inf: off.
        lip_reach: between consecutive scans, a point's partner is its nearest point of
            the previous scan within this horizontal distance (m; a full curb's shadow is
            ~0.3 m long), see :func:`cross_scan_lips`.
        The "paper" rule uses k, z_lower, z_upper and z_diff only; the lips are not part of
        the classification (:func:`step_lips`, used by the stage for g^t).
    """

    k: int = 5
    z_lower: float = -0.02
    z_upper: float = 0.02
    z_diff: float = 0.025
    rule: str = "components"
    vote: float = 0.5
    slope_max: float = 1.0
    slope_tol: float = 0.002
    chord: int = 2
    chord_slope_max: float = 0.25
    veto: bool = True
    common_mode: bool = True
    common_band: float = 0.06
    common_min: int = 16
    common_max: float = 0.05
    guard_compensated: bool = True
    history: int = 4
    history_slope: float = 0.3
    history_tol: float = 0.01
    column: int = 8
    column_k: int = 3
    column_radius: float = 0.05
    column_dz: float = 0.02
    column_overrides_a: bool = True
    column_same_beam: bool = True
    lip_dz: float = 0.025
    lip_slope: float = 0.15
    lip_reach: float = 0.4

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, not {self.rule!r}")
        if self.k < 1:
            raise ValueError("k must be at least 1")
        if not self.z_lower < self.z_upper:
            raise ValueError("z_lower must be below z_upper")


def condition_a(points: np.ndarray, rule: AceRule) -> np.ndarray:
    """Condition (a): ``z_lower < z < z_upper`` (False for NaN rows)."""
    z = points[:, 2]
    with np.errstate(invalid="ignore"):
        return (z > rule.z_lower) & (z < rule.z_upper)


def classify_scan(
    points: np.ndarray,
    prev_points: np.ndarray | None,
    prev_traversable: np.ndarray | None,
    rule: AceRule,
    older: np.ndarray | None = None,
    memory: np.ndarray | None = None,
) -> np.ndarray:
    """Classify one scan (see :func:`classify_scan_offset`, which also returns the scan's
    common-mode height change)."""
    return classify_scan_offset(points, prev_points, prev_traversable, rule, older, memory)[0]


def classify_scan_offset(
    points: np.ndarray,
    prev_points: np.ndarray | None,
    prev_traversable: np.ndarray | None,
    rule: AceRule,
    older: np.ndarray | None = None,
    memory: np.ndarray | None = None,
    seed: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Classify one scan.

    Args:
        points: (N, 3) map-frame points of the new scan in beam order; NaN rows allowed.
        prev_points: (M, 3) the previous scan, or None for the first scan.
        prev_traversable: (M,) its classes.
        rule: the parameters.
        older: (N, 3) the scan ``history`` scans back (same beams), for ``history_slope``.
        memory: (M, N, 3) earlier scans with heights in ``prev_points``' frame
            (:class:`.ace_memory.HeightMemory`), for the column test.
        seed: (N,) bool: points at the height of remembered traversable ground beside them
            (the "components" rule: they seed their component as condition (a) does,
            unless steep; see ``remembered_dz`` in :mod:`.ace_neighbours`).

    Returns:
        (N,) bool: traversable (False for NaN rows); and the scan's common-mode height
        change against ``prev_points`` (0 without ``common_mode``).
    """
    points = np.asarray(points, dtype=float)
    a = condition_a(points, rule)
    if prev_points is None or len(prev_points) == 0 or len(points) == 0:
        return a, 0.0
    prev_points = np.asarray(prev_points, dtype=float)
    prev_traversable = np.asarray(prev_traversable, dtype=bool)
    if rule.rule == "paper":
        return _classify_paper(points, prev_points, prev_traversable, a, rule), 0.0
    return _classify_components(points, prev_points, prev_traversable, a, rule, older, memory, seed)


def step_lips(points: np.ndarray, rule: AceRule) -> np.ndarray:
    """(N,) bool: the lips of height steps along the scan line (module docstring, ``lip_dz``):
    of two consecutive valid points (NaN rows skipped) more than ``lip_dz`` apart in height
    and steeper than ``lip_slope``, the upper one."""
    points = np.asarray(points, dtype=float)
    out = np.zeros(len(points), dtype=bool)
    if not math.isfinite(rule.lip_dz) or len(points) < 2:
        return out
    idx = np.nonzero(~np.isnan(points).any(axis=1))[0]
    if len(idx) < 2:
        return out
    p = points[idx]
    dz = np.diff(p[:, 2])
    dxy = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    j = np.nonzero((np.abs(dz) > rule.lip_dz) & (np.abs(dz) > rule.lip_slope * dxy))[0]
    out[idx[np.where(dz[j] < 0, j, j + 1)]] = True
    return out


def cross_scan_lips(
    points: np.ndarray,
    prev_points: np.ndarray,
    offset: float,
    rule: AceRule,
) -> tuple[np.ndarray, np.ndarray]:
    """The lips of height steps *between* two consecutive scans: (N,) bool over ``points``
    and (M,) bool over ``prev_points``.

    :func:`step_lips` looks along the scan line, which runs across the robot's way: an edge
    met head-on (a ramp's side edge as the robot drives along the sidewalk beside the curb)
    lies along the scan line, and no two consecutive points of one scan straddle it. Between
    scans they do: the last scan on the upper level and the first beyond the step's shadow.
    So each valid point is paired with its nearest valid point of the previous scan
    (horizontally, within ``lip_reach``); where their heights, the scan's common-mode change
    ``offset`` taken out (the shaking pitch moves a whole scan), differ by more than
    ``lip_dz`` and more steeply than ``lip_slope``, the upper one is a lip, in whichever
    scan it lies."""
    points = np.asarray(points, dtype=float)
    prev_points = np.asarray(prev_points, dtype=float)
    cur = np.zeros(len(points), dtype=bool)
    prev = np.zeros(len(prev_points), dtype=bool)
    if not math.isfinite(rule.lip_dz) or len(points) == 0 or len(prev_points) == 0:
        return cur, prev
    ok = np.nonzero(~np.isnan(points).any(axis=1))[0]
    ok_prev = np.nonzero(~np.isnan(prev_points).any(axis=1))[0]
    if len(ok) == 0 or len(ok_prev) == 0:
        return cur, prev
    tree = cKDTree(prev_points[ok_prev, :2])
    dxy, j = tree.query(points[ok, :2], distance_upper_bound=rule.lip_reach)
    found = np.isfinite(dxy)
    i, j, dxy = ok[found], ok_prev[j[found]], dxy[found]
    dz = points[i, 2] - offset - prev_points[j, 2]
    step = (np.abs(dz) > rule.lip_dz) & (np.abs(dz) > rule.lip_slope * dxy)
    cur[i[step & (dz > 0)]] = True
    prev[j[step & (dz < 0)]] = True
    return cur, prev


# ------------------------------------------------------------------------ candidates --


def _band(points: np.ndarray, n: int, lo: int, hi: int) -> np.ndarray:
    """(N, 3, hi - lo + 1) view: [i, :, j] is points[i + lo + j], NaN outside."""
    m, w = len(points), hi - lo + 1
    pre, post = max(0, -lo), max(0, n - 1 + hi - (m - 1))
    if pre or post:
        points = np.concatenate([np.full((pre, 3), np.nan), points, np.full((post, 3), np.nan)])
    view = np.lib.stride_tricks.sliding_window_view(points, w, axis=0)
    return view[lo + pre : lo + pre + n]


def _window(points: np.ndarray, n: int, offsets: np.ndarray) -> np.ndarray:
    """(N, 3, len(offsets)): points[i + d] for each i < n, NaN outside the array."""
    band = _band(points, n, int(offsets.min()), int(offsets.max()))
    return band[:, :, offsets - offsets.min()]


def _dist2(points: np.ndarray, band: np.ndarray) -> np.ndarray:
    """(N, W) squared distances from each point to its band, inf where NaN."""
    d2 = (band[:, 0] - points[:, :1]) ** 2
    d2 += (band[:, 1] - points[:, 1:2]) ** 2
    d2 += (band[:, 2] - points[:, 2:3]) ** 2
    d2[np.isnan(d2)] = np.inf
    return d2


def _nearest(points: np.ndarray, cands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column of the nearest candidate per row, and its distance (inf when none)."""
    d2 = _dist2(points, cands)
    col = np.argmin(d2, axis=1)
    return col, np.sqrt(d2[np.arange(len(points)), col])


def _steep(points: np.ndarray, rule: AceRule) -> np.ndarray:
    """Points where the scan line climbs faster than ``chord_slope_max`` over the chord
    x_{i-c} .. x_{i+c} (a face seen obliquely); NaN chords are never steep."""
    out = np.zeros(len(points), dtype=bool)
    if not math.isfinite(rule.chord_slope_max):
        return out
    ends = _band(points, len(points), -rule.chord, rule.chord)
    t1 = ends[:, :, -1] - ends[:, :, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.abs(t1[:, 2]) / np.hypot(t1[:, 0], t1[:, 1])
    out |= slope > rule.chord_slope_max
    return out


def _cross_links(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    rule: AceRule,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Per point: has a previous-scan candidate; holds a cross-scan link (condition (b));
    is steep (see :func:`_steep`); and the scan's common-mode height change."""
    n, k = len(points), rule.k
    offsets = np.arange(-k, k + 1)
    col, dist = _nearest(points, _band(prev_points, n, -k, k))
    has = np.isfinite(dist)
    j = np.clip(np.arange(n) + offsets[col], 0, len(prev_points) - 1)
    nn = prev_points[j]
    steep = _steep(points, rule)
    with np.errstate(invalid="ignore"):
        raw = points[:, 2] - nn[:, 2]
        common = (
            _common_change(raw, has, points, nn, rule, rule.common_max) if rule.common_mode else 0.0
        )
        dz = np.abs(raw - common)
        ok = has & (dz < rule.z_diff) & prev_traversable[j]
        if math.isfinite(rule.slope_max):
            dxy = np.hypot(points[:, 0] - nn[:, 0], points[:, 1] - nn[:, 1])
            dzs = dz if rule.guard_compensated else np.abs(raw)
            climbs = has & (dz < rule.z_diff) & (dzs > rule.slope_max * dxy + rule.slope_tol)
            ok &= ~climbs
            if rule.veto:
                steep |= climbs
    return has, ok & ~steep, steep, common


# ---------------------------------------------------------------- "components" rule --


def _classify_components(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    a: np.ndarray,
    rule: AceRule,
    older: np.ndarray | None = None,
    memory: np.ndarray | None = None,
    seed: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    n, k = len(points), rule.k
    valid = ~np.isnan(points).any(axis=1)
    # Nearest in-scan candidate on the left (i-k..i-1) and on the right (i+1..i+k).
    d2 = _dist2(points, _band(points, n, -k, k))
    i = np.arange(n)
    left, right = d2[:, :k], d2[:, k + 1 :]
    jl, jr = np.argmin(left, axis=1), np.argmin(right, axis=1)
    ok_l = np.isfinite(left[i, jl])
    ok_r = np.isfinite(right[i, jr])
    src = np.concatenate([i[ok_r], i[ok_l]])
    dst = np.concatenate([(i + 1 + jr)[ok_r], (i - k + jl)[ok_l]])
    has, link, steep, common = _cross_links(points, prev_points, prev_traversable, rule)
    if older is not None and math.isfinite(rule.history_slope) and len(older) == n:
        steep = steep | _climbs_in_place(points, older, rule)
    if rule.common_mode and rule.column_same_beam and len(prev_points) == n:
        common = _same_beam_change(points, prev_points, common, rule)
    face = np.zeros(n, dtype=bool)
    if memory is not None and rule.column > 0:
        comp = points - [0.0, 0.0, common]
        face = column_faces(comp, memory, rule.column_k, rule.column_radius, rule.column_dz)
        steep = steep | face
    z = points[:, 2]
    keep = (np.abs(z[src] - z[dst]) < rule.z_diff) & ~steep[src] & ~steep[dst]
    src, dst = src[keep], dst[keep]
    ncomp, label = _components(n, src, dst)
    seeds = a if seed is None else a | (np.asarray(seed, dtype=bool) & ~steep)
    seeded = np.bincount(label, weights=seeds, minlength=ncomp) > 0
    n_has = np.bincount(label, weights=has, minlength=ncomp)
    n_link = np.bincount(label, weights=link, minlength=ncomp)
    linked = (n_link > 0) & (n_link >= rule.vote * n_has)  # vote 0: any one link
    trav = valid & (a | ((seeded | linked)[label] & ~steep))
    if rule.column_overrides_a:
        trav &= ~face
    return trav, common


def _same_beam_change(
    points: np.ndarray, prev_points: np.ndarray, default: float, rule: AceRule
) -> float:
    """Median height change of each beam since the previous scan (no nearest-neighbour
    selection, whose choice of the candidate displaced towards the new scan biases the
    change by ~1 mm per scan, which the memory would accumulate)."""
    raw = points[:, 2] - prev_points[:, 2]
    ok = ~np.isnan(raw)
    return _common_change(raw, ok, points, prev_points, rule) if ok.any() else default


def _common_change(
    raw: np.ndarray,
    ok: np.ndarray,
    new: np.ndarray,
    old: np.ndarray,
    rule: AceRule,
    limit: float = math.inf,
) -> float:
    """Median of ``raw[ok]`` over the ground beams (both heights within ``common_band`` of
    the driving plane), or over all ``ok`` beams when fewer than ``common_min`` are ground;
    clipped to ±``limit``."""
    with np.errstate(invalid="ignore"):
        ground = (
            ok & (np.abs(new[:, 2]) < rule.common_band) & (np.abs(old[:, 2]) < rule.common_band)
        )
    use = ground if ground.sum() >= rule.common_min else ok
    return float(np.clip(np.median(raw[use]), -limit, limit))


def _climbs_in_place(points: np.ndarray, older: np.ndarray, rule: AceRule) -> np.ndarray:
    """Beams whose hit rose or fell, relative to the scan's median change, faster than
    ``history_slope`` per metre the hit moved, since an older scan: a face seen head-on."""
    raw = points[:, 2] - older[:, 2]
    ok = ~np.isnan(raw)
    if not ok.any():
        return np.zeros(len(points), dtype=bool)
    dz = np.abs(raw - _common_change(raw, ok, points, older, rule))
    dxy = np.hypot(points[:, 0] - older[:, 0], points[:, 1] - older[:, 1])
    with np.errstate(invalid="ignore"):
        return ok & (dz > rule.history_slope * dxy + rule.history_tol)


def _components(n: int, src: np.ndarray, dst: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of an undirected graph on n nodes: minimum-label propagation
    along the edges with pointer jumping (a few vectorised sweeps for scan-line graphs)."""
    label = np.arange(n)
    if len(src) == 0:
        return n, label
    while True:
        m = np.minimum(label[src], label[dst])
        new = label.copy()
        np.minimum.at(new, src, m)
        np.minimum.at(new, dst, m)
        new = new[new]
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    _, label = np.unique(label, return_inverse=True)
    return int(label.max()) + 1, label


# --------------------------------------------------------------------- "paper" rule --


def _classify_paper(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    a: np.ndarray,
    rule: AceRule,
) -> np.ndarray:
    n, k = len(points), rule.k
    valid = ~np.isnan(points).any(axis=1)
    cur_off = np.concatenate([np.arange(-k, 0), np.arange(1, k + 1)])
    prev_off = np.arange(-k, k + 1)
    cands = np.concatenate([_window(points, n, cur_off), _window(prev_points, n, prev_off)], axis=2)
    col, dist = _nearest(points, cands)
    found = np.isfinite(dist)
    in_prev = found & (col >= len(cur_off))
    i = np.arange(n)
    j_cur = np.clip(i + cur_off[np.minimum(col, len(cur_off) - 1)], 0, n - 1)
    j_prev = np.clip(i + prev_off[np.maximum(col - len(cur_off), 0)], 0, len(prev_points) - 1)
    z = points[:, 2]
    with np.errstate(invalid="ignore"):
        small_prev = np.abs(z - prev_points[j_prev, 2]) < rule.z_diff
        small_cur = np.abs(z - z[j_cur]) < rule.z_diff
    trav = a | (in_prev & small_prev & prev_traversable[j_prev])
    # Chains of not-yet-classified in-scan nearest neighbours: least fixed point.
    follow = found & ~in_prev & small_cur & ~trav
    ptr = np.where(follow, j_cur, i)
    for _ in range(max(1, math.ceil(math.log2(max(n, 2)))) + 1):
        trav = trav | trav[ptr]
        ptr = ptr[ptr]
    return valid & trav
