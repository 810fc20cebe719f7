"""What pedestrians know: the street graph's shortest routes, and where the crossings are.

What it is: :class:`StreetGraph` (intersections and streets, Dijkstra towards the goal's
nearest intersection, the pointed target and the left/right/straight turns of a generated
answer; :meth:`GeneratedAnswer.truncated` and :meth:`StreetGraph.mislead` for people who know
only the next legs or get one leg or turn wrong) and :func:`find_crossings` (pairs of ramps
facing each other across a carriageway). What it is not: anything the robot sees; these are
the people's knowledge and the world's layout, used only on the simulator's side of the wall.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace

import numpy as np

from ace_bt.geometry import wrap_angle
from ace_bt.sim.geom import segment_distance
from ace_bt.sim.spec import Area

AT_INTERSECTION = 6.0
"""Within this distance (m) of an intersection the robot is "at" it."""


def turn_between(incoming: np.ndarray, outgoing: np.ndarray) -> str:
    """left / right / straight for a heading change (straight within 45°)."""
    d = float(
        wrap_angle(math.atan2(outgoing[1], outgoing[0]) - math.atan2(incoming[1], incoming[0]))
    )
    if abs(d) < math.radians(45.0):
        return "straight"
    return "left" if d > 0 else "right"


@dataclass(frozen=True)
class GeneratedAnswer:
    """A directions answer: the world point pointed at, its intersection id (None when
    pointing at the place), and the turns. ``path`` holds the node indices the answer
    describes (the pointed one first), ``start`` where its first leg starts (the robot, or the
    intersection it stands at) and ``first_options`` the nodes that first leg could have gone
    to (the street ends reachable from ``start``, the right one included)."""

    target: tuple[float, float]
    target_id: str | None
    route: tuple[str, ...]
    path: tuple[int, ...] = ()
    start: tuple[float, float] | None = None
    first_options: tuple[int, ...] = ()

    def truncated(self, legs: int) -> GeneratedAnswer:
        """The answer of someone who knows only the next ``legs`` legs: the pointed one and
        ``legs - 1`` turns (``knows: {legs: N}``)."""
        n = max(legs - 1, 0)
        return replace(self, route=self.route[:n], path=self.path[: n + 1])


class StreetGraph:
    """Intersections joined by streets, with lengths as weights."""

    def __init__(
        self, intersections: dict[str, tuple[float, float]], streets: tuple[tuple[str, str], ...]
    ) -> None:
        self.ids = list(intersections)
        self.xy = np.array([intersections[i] for i in self.ids], dtype=float).reshape(-1, 2)
        self.index = {k: i for i, k in enumerate(self.ids)}
        self.adj: list[list[tuple[int, float]]] = [[] for _ in self.ids]
        self.edges = []
        for a, b in streets:
            i, j = self.index[a], self.index[b]
            w = float(np.hypot(*(self.xy[i] - self.xy[j])))
            self.adj[i].append((j, w))
            self.adj[j].append((i, w))
            self.edges.append((i, j))

    def dijkstra(self, source: int) -> tuple[np.ndarray, np.ndarray]:
        """(distance, parent) of every node from ``source`` (parent -1 at the source/unreached)."""
        n = len(self.ids)
        dist = np.full(n, np.inf)
        parent = np.full(n, -1, dtype=np.int64)
        dist[source] = 0.0
        heap = [(0.0, source)]
        while heap:
            d, u = heapq.heappop(heap)
            if d > dist[u]:
                continue
            for v, w in self.adj[u]:
                if d + w < dist[v]:
                    dist[v] = d + w
                    parent[v] = u
                    heapq.heappush(heap, (d + w, v))
        return dist, parent

    def nearest(self, xy: tuple[float, float]) -> int:
        """Index of the intersection nearest a point."""
        return int(np.argmin(np.hypot(self.xy[:, 0] - xy[0], self.xy[:, 1] - xy[1])))

    def path_to(self, start: int, goal: int) -> list[int]:
        """Node indices of a shortest path start → goal ([] if unreachable)."""
        dist, parent = self.dijkstra(goal)
        if not math.isfinite(dist[start]):
            return []
        path = [start]
        while path[-1] != goal:
            path.append(int(parent[path[-1]]))
        return path

    def answer(
        self, robot_xy: tuple[float, float], place_xy: tuple[float, float]
    ) -> GeneratedAnswer:
        """What a knowing pedestrian says: point at the next intersection on the shortest route
        to the intersection nearest the place, and the turns at it and each one after (the last
        one towards the place); or straight at the place, route [], when already there."""
        if not self.ids:
            return GeneratedAnswer((float(place_xy[0]), float(place_xy[1])), None, ())
        goal = self.nearest(place_xy)
        dist, parent = self.dijkstra(goal)
        r = np.asarray(robot_xy, dtype=float)
        d_robot = np.hypot(self.xy[:, 0] - r[0], self.xy[:, 1] - r[1])
        here = int(np.argmin(d_robot))
        if d_robot[here] <= AT_INTERSECTION:
            first, prev_xy = here, r
            options = tuple(v for v, _ in self.adj[here])
        else:
            cands = self._street_ends_near(r) or [here]
            first = min(cands, key=lambda k: d_robot[k] + dist[k])
            prev_xy = r
            options = tuple(cands)
        if first == goal:
            return GeneratedAnswer((float(place_xy[0]), float(place_xy[1])), None, ())
        path = [first]
        while path[-1] != goal and parent[path[-1]] >= 0:
            path.append(int(parent[path[-1]]))
        if d_robot[first] <= AT_INTERSECTION:
            prev_xy = self.xy[path[0]]
            path = path[1:]
        pts = [prev_xy] + [self.xy[k] for k in path] + [np.asarray(place_xy, dtype=float)]
        turns = []
        for k in range(1, len(pts) - 1):
            if k == len(pts) - 2 and np.hypot(*(pts[-1] - pts[-2])) < 3.0:
                break
            turns.append(turn_between(pts[k] - pts[k - 1], pts[k + 1] - pts[k]))
        t = self.xy[path[0]]
        return GeneratedAnswer(
            (float(t[0]), float(t[1])),
            self.ids[path[0]],
            tuple(turns),
            tuple(path),
            (float(prev_xy[0]), float(prev_xy[1])),
            options,
        )

    def mislead(self, ans: GeneratedAnswer, rng: np.random.Generator) -> GeneratedAnswer:
        """The same answer with exactly one leg or turn wrong (``misleads: true``), drawn from
        ``rng``: either the first leg points at another street end reachable from the start,
        or one turn becomes another (one that a street there takes, when there is one).
        Unchanged when the answer has nothing to get wrong (pointing straight at the place)."""
        wrong: list[tuple[int, tuple]] = []  # (element, alternatives); element 0: first leg
        legs = tuple(k for k in ans.first_options if ans.path and k != ans.path[0])
        if legs:
            wrong.append((0, legs))
        for k, turn in enumerate(ans.route):
            wrong.append((k + 1, self._other_turns(ans, k, turn)))
        if not wrong:
            return ans
        element, alts = wrong[int(rng.integers(len(wrong)))]
        pick = alts[int(rng.integers(len(alts)))]
        if element == 0:
            t = self.xy[pick]
            return replace(
                ans, target=(float(t[0]), float(t[1])), target_id=self.ids[pick], path=(pick,)
            )
        route = list(ans.route)
        route[element - 1] = pick
        return replace(ans, route=tuple(route), path=ans.path[:element])

    def _other_turns(self, ans: GeneratedAnswer, k: int, turn: str) -> tuple[str, ...]:
        """Turns other than ``turn`` at the k-th node of the answer: those a street leaving
        it takes (never back the way the route came), or else the other two buttons."""
        others = tuple(t for t in ("left", "right", "straight") if t != turn)
        if k >= len(ans.path) or ans.start is None:
            return others
        node = ans.path[k]
        prev = np.asarray(ans.start) if k == 0 else self.xy[ans.path[k - 1]]
        inc = self.xy[node] - prev
        real = []
        for v, _ in self.adj[node]:
            out = self.xy[v] - self.xy[node]
            change = float(wrap_angle(math.atan2(out[1], out[0]) - math.atan2(inc[1], inc[0])))
            if abs(change) < math.radians(135.0):  # not back the way it came
                real.append(turn_between(inc, out))
        found = tuple(t for t in others if t in real)
        return found or others

    def _street_ends_near(self, r: np.ndarray) -> list[int]:
        if not self.edges:
            return []
        a = np.array([self.xy[i] for i, _ in self.edges])
        b = np.array([self.xy[j] for _, j in self.edges])
        k = int(np.argmin(segment_distance(r[None], a, b)[0]))
        return list(self.edges[k])

    def follow(
        self, start_xy: tuple[float, float], target: int, route: tuple[str, ...], place_xy=None
    ) -> list[int]:
        """Drive an answer along the graph: go to ``target``, then at each node take the street
        that best matches the turn. Returns the visited node indices (for tests)."""
        visited = [target]
        prev = np.asarray(start_xy, dtype=float)
        for turn in route:
            cur = visited[-1]
            inc = self.xy[cur] - prev
            best, best_err = None, math.inf
            for v, _ in self.adj[cur]:
                out = self.xy[v] - self.xy[cur]
                d = float(wrap_angle(math.atan2(out[1], out[0]) - math.atan2(inc[1], inc[0])))
                want = {"straight": 0.0, "left": math.pi / 2, "right": -math.pi / 2}[turn]
                err = abs(float(wrap_angle(d - want)))
                if err < best_err:
                    best, best_err = v, err
            if best is None or best_err > math.radians(45.0):
                break  # the last turn points at the place, off the graph
            prev = self.xy[cur]
            visited.append(best)
        return visited


@dataclass(frozen=True)
class Crossing:
    """A street crossing: two ramps facing each other; points from side A to side B."""

    a_top: tuple[float, float]
    a_low: tuple[float, float]
    b_low: tuple[float, float]
    b_top: tuple[float, float]


def find_crossings(areas: tuple[Area, ...], max_width: float = 25.0) -> list[Crossing]:
    """Pairs of ramps whose low ends face each other across a carriageway."""
    ramps = []
    for a in areas:
        if a.kind != "ramp" or a.axis is None:
            continue
        (p0, p1), (h0, h1) = a.axis, a.height  # type: ignore[misc]
        low, top = (np.array(p0), np.array(p1)) if h0 <= h1 else (np.array(p1), np.array(p0))
        u = (top - low) / np.linalg.norm(top - low)
        ramps.append((low, top, u))
    out = []
    used: set[int] = set()
    for i, (lo_i, top_i, u_i) in enumerate(ramps):
        if i in used:
            continue
        best, best_d = None, math.inf
        for j, (lo_j, _top_j, u_j) in enumerate(ramps):
            if j == i or j in used or float(u_i @ u_j) > -0.9:
                continue
            v = lo_j - lo_i
            along = -float(v @ u_i)
            lateral = abs(float(v[0] * u_i[1] - v[1] * u_i[0]))
            if 0.0 < along < max_width and lateral < 1.5 and along < best_d:
                best, best_d = j, along
        if best is not None:
            used.update((i, best))
            lo_j, top_j, _ = ramps[best]
            out.append(Crossing(tuple(top_i), tuple(lo_i), tuple(lo_j), tuple(top_j)))
    return out
