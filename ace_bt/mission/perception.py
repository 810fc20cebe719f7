"""What the mission's behaviours read off the robot's own percepts: free rays and dead ends in
the fused grid, whether a street must be crossed at the route node the robot stands at.

What it is: pure functions on messages and the route graph — :func:`free_ray` (how far the
robot can drive straight along a direction in g^f), :func:`way_ahead` (ALGORITHMS §6 "dead
end": is there, through observed free cells, a path along the edge's direction to a frontier
or far enough ahead?), :func:`nearest_free` (the nearest cell the robot fits in) and
:func:`crossing_bearing` (the street to cross before the next edge). What it is not: a stage,
or anything that reads the world (only the fused grid, the pose estimate and the graph).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import ndimage

from ace_bt.geometry import Pose2D
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.messages import CarriagewayMap
from ace_bt.mission.route_graph import GOAL, START, RouteEdge, RouteGraph


@functools.lru_cache(maxsize=8)
def _disc(radius: float, resolution: float) -> np.ndarray:
    n = math.ceil(radius / resolution)
    r, c = np.mgrid[-n : n + 1, -n : n + 1]
    return (r * r + c * c) * resolution**2 <= radius * radius


def _window(grid: OccupancyGrid, x: float, y: float, half: float) -> tuple[int, int, int, int]:
    r0, c0 = grid.world_to_cell(np.array([[x - half, y - half]]))[0]
    r1, c1 = grid.world_to_cell(np.array([[x + half, y + half]]))[0]
    rows, cols = grid.shape
    lo_r, hi_r = sorted((int(r0), int(r1)))
    lo_c, hi_c = sorted((int(c0), int(c1)))
    return max(lo_r, 0), min(hi_r + 1, rows), max(lo_c, 0), min(hi_c + 1, cols)


PERSON_CLEAR = 0.6
"""Occupied cells this near (m) a tracked person's centre are taken for the person: their
legs in the laser (a 0.25 m body, the tracker's error of about 0.1 m) and what the tilted
LMS400 marked on them. A person is not a wall: told where people stand, :func:`free_ray` and
:func:`way_ahead` look past them (follow_sidewalk's dead-end test does: a leader standing
where they crossed is no reason to delete the street)."""


def _near_people(xy: np.ndarray, people: np.ndarray | None) -> np.ndarray:
    """(N,) bool: which of the map-frame points ``xy`` lie within :data:`PERSON_CLEAR` of
    one of ``people`` ((K, 2) centres; None or empty: none)."""
    if people is None or len(people) == 0:
        return np.zeros(len(xy), dtype=bool)
    d2 = ((xy[:, None, :] - np.asarray(people, dtype=float)[None, :, :2]) ** 2).sum(axis=2)
    return (d2 <= PERSON_CLEAR**2).any(axis=1)


def _blocked(
    grid: OccupancyGrid,
    win: tuple[int, int, int, int],
    radius: float,
    people: np.ndarray | None = None,
) -> np.ndarray:
    r0, r1, c0, c1 = win
    occ = grid.prob[r0:r1, c0:c1] >= P_OCC
    if people is not None and len(people) and occ.any():
        rc = np.argwhere(occ)
        xy = grid.cell_to_world(rc + np.array([r0, c0]))
        occ[tuple(rc[_near_people(xy, people)].T)] = False
    if not occ.any():
        return occ
    return ndimage.binary_dilation(occ, structure=_disc(radius, grid.resolution))


def free_ray(
    grid: OccupancyGrid | None,
    x: float,
    y: float,
    phi: float,
    max_len: float,
    clearance: float = 0.45,
    carriageway: CarriagewayMap | None = None,
    people: np.ndarray | None = None,
) -> float:
    """How far (m, up to ``max_len``) the robot can drive from (x, y) along ``phi`` before a
    cell of g^f within ``clearance`` of its centre line is occupied, or (given the perceived
    ``carriageway``) lies on the carriageway, which the sidewalk behaviours keep out of.
    Unknown cells count as free (they are the explorer's); with no grid the whole length is
    free. Occupied cells near ``people`` ((K, 2) tracked centres) do not stop the ray
    (:data:`PERSON_CLEAR`), nor do cells already within ``clearance`` of (x, y) that the
    ray leads away from (the robot stands beside them; munich_mini missions, seeds 3 and
    4: beside the ramp's edge it had just driven up, every ray was 0 m)."""
    if grid is None:
        return max_len
    step = grid.resolution
    s = np.arange(step, max_len + 1e-9, step)
    pts = np.stack([x + s * math.cos(phi), y + s * math.sin(phi)], axis=1)
    rc = grid.world_to_cell(pts)
    r = math.ceil(clearance / step)
    off = np.argwhere(_disc(clearance, step)) - r
    cells = (rc[:, None, :] + off[None, :, :]).reshape(-1, 2)
    inside = grid.in_bounds(cells)
    hit = np.zeros(len(cells), dtype=bool)
    hit[inside] = grid.prob[cells[inside, 0], cells[inside, 1]] >= P_OCC
    if hit.any():
        k = np.nonzero(hit)[0]
        xy = grid.cell_to_world(cells[k])
        # a cell already within clearance of the robot stops it only where driving on would
        # bring it closer: it cannot drive away from a ramp's edge beside it otherwise
        d_start = np.hypot(xy[:, 0] - x, xy[:, 1] - y)
        sample = pts[k // len(off)]
        d_sample = np.hypot(xy[:, 0] - sample[:, 0], xy[:, 1] - sample[:, 1])
        behind = (d_start < clearance) & (d_sample >= d_start)
        hit[k[behind | _near_people(xy, people)]] = False
    if carriageway is not None and carriageway.mask.any():
        # the same disc round each sample, in metres (rows are y, columns x)
        around = (pts[:, None, :] + off[None, :, ::-1] * step).reshape(-1, 2)
        hit |= carriageway.at(around)
    hit = hit.reshape(len(s), -1).any(axis=1)
    if not hit.any():
        return max_len
    return float(max(s[int(np.argmax(hit))] - step, 0.0))


def way_ahead(
    grid: OccupancyGrid | None,
    pose: Pose2D,
    phi: float,
    *,
    corridor: float = 4.0,
    far: float = 6.0,
    radius: float = 0.45,
    people: np.ndarray | None = None,
) -> bool:
    """ALGORITHMS §6's dead-end test, on perception only: True when, through observed free
    cells the robot fits in (occupied cells grown by ``radius``), within ``corridor`` of the
    line along ``phi`` and not behind the robot, it can reach a cell ``far`` metres ahead or a
    frontier (a free cell beside an unobserved one) at least 1.5 m ahead. False is a dead end.
    Occupied cells near ``people`` ((K, 2) tracked centres) count as free: a person standing
    in the way is not a dead end (:data:`PERSON_CLEAR`). The robot's own disc is passable
    where its cells are free, though within ``radius`` of an obstacle beside it."""
    if grid is None:
        return True
    half = far + corridor + 2.0
    win = _window(grid, pose.x, pose.y, half)
    r0, r1, c0, c1 = win
    if r1 <= r0 or c1 <= c0:
        return True
    blocked = _blocked(grid, win, radius, people)
    observed = grid.observed[r0:r1, c0:c1]
    rows, cols = np.mgrid[r0:r1, c0:c1]
    xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1))
    dx, dy = xy[:, 0] - pose.x, xy[:, 1] - pose.y
    along = (dx * math.cos(phi) + dy * math.sin(phi)).reshape(blocked.shape)
    lateral = (-dx * math.sin(phi) + dy * math.cos(phi)).reshape(blocked.shape)
    inside = (along >= -1.0) & (np.abs(lateral) <= corridor)
    passable = ~blocked & observed & inside
    rc = grid.world_to_cell(np.array([[pose.x, pose.y]]))[0]
    me = (int(rc[0]) - r0, int(rc[1]) - c0)
    if not (0 <= me[0] < passable.shape[0] and 0 <= me[1] < passable.shape[1]):
        return True
    # the robot is there: the free cells of its own disc are passable, though within radius
    # of an obstacle beside it (a ramp's edge it has just driven up)
    near_me = np.hypot(dx, dy).reshape(blocked.shape) <= radius
    passable |= near_me & inside & observed & (grid.prob[r0:r1, c0:c1] < P_OCC)
    passable[me] = True
    labels, _ = ndimage.label(passable)
    mine = labels == labels[me]
    if (mine & (along >= far)).any():
        return True
    unseen = ndimage.binary_dilation(~observed & inside)
    return bool((mine & unseen & (along >= 1.5)).any())


def nearest_free(
    grid: OccupancyGrid | None, x: float, y: float, radius: float = 0.45, search: float = 4.0
) -> tuple[float, float]:
    """(x, y) itself when the robot fits there in g^f, else the nearest cell within
    ``search`` where it does (the goal place may lie on a building's wall)."""
    if grid is None:
        return (x, y)
    win = _window(grid, x, y, search)
    r0, r1, c0, c1 = win
    if r1 <= r0 or c1 <= c0:
        return (x, y)
    free = ~_blocked(grid, win, radius)
    rc = grid.world_to_cell(np.array([[x, y]]))[0]
    here = (int(rc[0]) - r0, int(rc[1]) - c0)
    if 0 <= here[0] < free.shape[0] and 0 <= here[1] < free.shape[1] and free[here]:
        return (x, y)
    cand = np.argwhere(free)
    if len(cand) == 0:
        return (x, y)
    d = np.hypot(cand[:, 0] - here[0], cand[:, 1] - here[1])
    r, c = cand[int(np.argmin(d))]
    p = grid.cell_to_world(np.array([[r + r0, c + c0]]))[0]
    return (float(p[0]), float(p[1]))


def crossing_bearing(
    graph: RouteGraph, pose: Pose2D, edge: RouteEdge | None = None, near: float = math.inf
) -> float | None:
    """The direction across the street that must be crossed before driving ``edge`` (default:
    the plan's next action), map frame; None when no street lies ahead.

    The robot stands near the metric node it reached (within ``near`` of the intersection's
    position; however far, a robot behind the intersection must still cross first). The next
    action's street runs from the intersection along its
    bearing; the robot's sidewalk runs beside it only when the robot is not behind the
    intersection along that bearing. Otherwise the street between the robot's corner and the
    action's must be crossed first, heading the action's way.
    """
    if graph.following is not None:
        return None
    node = graph.nodes[graph.current]
    if not node.metric or node.xy is None or graph.current in (START, GOAL):
        return None
    if edge is None:
        edge = graph.next_edge()
    if edge is None:
        return None
    px, py = node.xy
    dx, dy = pose.x - px, pose.y - py
    if math.hypot(dx, dy) > near:
        return None
    along = dx * math.cos(edge.bearing) + dy * math.sin(edge.bearing)
    return float(edge.bearing) if along < -1.0 else None
