"""Grid cities in the SPEC world format (``ace-bt world generate --blocks NxM --seed N``).

What it is: :func:`generate_world`, building a YAML-ready mapping: carriageways on a grid,
raised sidewalk blocks with curbs, an outer sidewalk ring and boundary walls, a pair of ramps
and a crosswalk at every crossing (both ends of every street), buildings, parked cars, poles,
benches, pedestrians near corners (some walking), a goal place far from the start, and a course
of two loops round blocks on the sidewalks joined by one crossing over ramps. Sidewalk
furniture leaves the course at least ``course_clearance`` (m) from curbs and obstacles. What it
is not: a loader (pass the mapping to :func:`ace_bt.sim.load_world`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GenParams:
    """Dimensions of a generated city (metres)."""

    block_w: float = 52.0
    block_h: float = 36.0
    carriageway: float = 8.0
    sidewalk: float = 4.0
    curb_height: float = 0.12
    ramp_length: float = 1.2
    ramp_width: float = 2.4
    crossing_offset: float = 2.5  # from the intersection box to the crossing's centre line
    wall: float = 1.0
    course_offset: float = 2.2  # course line from the curb
    ramps: bool = True
    benches: bool = True
    cars: bool = True
    walkers: bool = True
    weave: bool = False  # course waypoints swerve round sidewalk furniture (narrow sidewalks)


def _r(v: float) -> float:
    return round(float(v), 3)


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[_r(x0), _r(y0)], [_r(x1), _r(y0)], [_r(x1), _r(y1)], [_r(x0), _r(y1)]]


class _City:
    def __init__(self, nx: int, ny: int, p: GenParams, rng: np.random.Generator) -> None:
        self.nx, self.ny, self.p, self.rng = nx, ny, p, rng
        w, s = p.carriageway, p.sidewalk
        base = p.wall + s + w / 2
        self.X = [base + i * (w + p.block_w) for i in range(nx + 1)]
        self.Y = [base + j * (w + p.block_h) for j in range(ny + 1)]
        self.xmax = self.X[-1] + w / 2 + s + p.wall
        self.ymax = self.Y[-1] + w / 2 + s + p.wall
        self.areas: list[dict] = []
        self.obstacles: list[dict] = []
        self.ramp_spans: list[tuple[float, float, float, float]] = []  # keep-out boxes
        self.side_items: dict[tuple[int, int, int], list[tuple[float, float, float]]] = {}

    def block(self, i: int, j: int) -> tuple[float, float, float, float]:
        h = self.p.carriageway / 2
        return (self.X[i] + h, self.Y[j] + h, self.X[i + 1] - h, self.Y[j + 1] - h)

    def iid(self, i: int, j: int) -> str:
        return f"I{i}{j}" if max(self.nx, self.ny) < 10 else f"I{i}_{j}"

    # -- ground -----------------------------------------------------------------------
    def ground(self) -> None:
        p, xm, ym = self.p, self.xmax, self.ymax
        self.areas.append({"kind": "street", "height": 0.0, "polygon": _rect(0, 0, xm, ym)})
        ring = p.wall + p.sidewalk
        for r in (
            _rect(0, 0, xm, ring),
            _rect(0, ym - ring, xm, ym),
            _rect(0, 0, ring, ym),
            _rect(xm - ring, 0, xm, ym),
        ):
            self.areas.append({"kind": "sidewalk", "height": p.curb_height, "polygon": r})
        for i in range(self.nx):
            for j in range(self.ny):
                self.areas.append(
                    {
                        "kind": "sidewalk",
                        "height": p.curb_height,
                        "polygon": _rect(*self.block(i, j)),
                    }
                )
        if p.ramps:
            self.crossings()
        for r in (
            _rect(0, 0, xm, p.wall),
            _rect(0, ym - p.wall, xm, ym),
            _rect(0, 0, p.wall, ym),
            _rect(xm - p.wall, 0, xm, ym),
        ):
            self.obstacles.append({"kind": "wall", "polygon": r, "z": [0.0, 3.0]})

    def crossings(self) -> None:
        p = self.p
        h, off, hw, ln = p.carriageway / 2, p.crossing_offset, p.ramp_width / 2, p.ramp_length
        for j in range(self.ny + 1):  # east-west streets: crossings run north-south
            y = self.Y[j]
            for i in range(self.nx):
                for xc in (self.X[i] + h + off, self.X[i + 1] - h - off):
                    self._crossing_ns(xc, y, h, hw, ln)
        for i in range(self.nx + 1):  # north-south streets: crossings run east-west
            x = self.X[i]
            for j in range(self.ny):
                for yc in (self.Y[j] + h + off, self.Y[j + 1] - h - off):
                    self._crossing_ew(x, yc, h, hw, ln)

    def _ramp(self, poly, low, high) -> None:
        self.areas.append(
            {
                "kind": "ramp",
                "polygon": poly,
                "height": [0.0, self.p.curb_height],
                "axis": [[_r(low[0]), _r(low[1])], [_r(high[0]), _r(high[1])]],
            }
        )

    def _crossing_ns(self, xc: float, y: float, h: float, hw: float, ln: float) -> None:
        self._ramp(_rect(xc - hw, y - h - ln, xc + hw, y - h), (xc, y - h), (xc, y - h - ln))
        self._ramp(_rect(xc - hw, y + h, xc + hw, y + h + ln), (xc, y + h), (xc, y + h + ln))
        self.areas.append(
            {"kind": "crosswalk", "height": 0.0, "polygon": _rect(xc - hw, y - h, xc + hw, y + h)}
        )
        self.ramp_spans.append((xc - hw, y - h - ln, xc + hw, y + h + ln))

    def _crossing_ew(self, x: float, yc: float, h: float, hw: float, ln: float) -> None:
        self._ramp(_rect(x - h - ln, yc - hw, x - h, yc + hw), (x - h, yc), (x - h - ln, yc))
        self._ramp(_rect(x + h, yc - hw, x + h + ln, yc + hw), (x + h, yc), (x + h + ln, yc))
        self.areas.append(
            {"kind": "crosswalk", "height": 0.0, "polygon": _rect(x - h, yc - hw, x + h, yc + hw)}
        )
        self.ramp_spans.append((x - h - ln, yc - hw, x + h + ln, yc + hw))

    # -- obstacles --------------------------------------------------------------------
    def furniture(self) -> None:
        p, rng = self.p, self.rng
        s = p.sidewalk
        for i in range(self.nx):
            for j in range(self.ny):
                x0, y0, x1, y1 = self.block(i, j)
                top = float(rng.uniform(8.0, 25.0))
                self.obstacles.append(
                    {
                        "kind": "building",
                        "polygon": _rect(x0 + s, y0 + s, x1 - s, y1 - s),
                        "z": [0.0, _r(top)],
                    }
                )
                for side in range(4):
                    items = self._side_furniture(x0, y0, x1, y1, side)
                    self.side_items[(i, j, side)] = items

    def _side(self, x0, y0, x1, y1, side):
        """(start, end, inward normal) of a block side along its curb, counter-clockwise."""
        if side == 0:
            return np.array([x0, y0]), np.array([x1, y0]), np.array([0.0, 1.0])
        if side == 1:
            return np.array([x1, y0]), np.array([x1, y1]), np.array([-1.0, 0.0])
        if side == 2:
            return np.array([x1, y1]), np.array([x0, y1]), np.array([0.0, -1.0])
        return np.array([x0, y1]), np.array([x0, y0]), np.array([1.0, 0.0])

    def _free(self, xy: np.ndarray, margin: float) -> bool:
        return all(
            not (a - margin <= xy[0] <= c + margin and b - margin <= xy[1] <= d + margin)
            for a, b, c, d in self.ramp_spans
        )

    def _side_furniture(self, x0, y0, x1, y1, side) -> list[tuple[float, float, float]]:
        """Place furniture along one side; returns (s, lo, hi): position along the side and
        the extent across the sidewalk (from the curb) of each item on the sidewalk."""
        p, rng = self.p, self.rng
        items = []
        a, b, n = self._side(x0, y0, x1, y1, side)
        length = float(np.hypot(*(b - a)))
        u = (b - a) / length
        yaw = float(np.degrees(np.arctan2(u[1], u[0])))
        for _ in range(int(rng.integers(1, 4))):  # poles near the curb
            s = float(rng.uniform(5.0, length - 5.0))
            c = a + u * s + n * min(0.4, p.sidewalk * 0.15)
            if self._free(c, 2.0):
                self.obstacles.append(
                    {"kind": "pole", "circle": [_r(c[0]), _r(c[1]), 0.08], "z": [0.0, 4.0]}
                )
                dist = min(0.4, p.sidewalk * 0.15)
                items.append((s, dist - 0.08, dist + 0.08))
        if p.benches and rng.random() < 0.7:  # a bench against the facade
            s = float(rng.uniform(length * 0.3, length * 0.7))
            depth = 0.5 if p.sidewalk >= 3.0 else 0.4
            gap = 0.1 if p.sidewalk >= 3.0 else 0.0
            c = a + u * s + n * (p.sidewalk - gap - depth / 2)
            self.obstacles.append(
                {
                    "kind": "bench",
                    "box": [_r(c[0]), _r(c[1]), 1.8, depth, _r(yaw)],
                    "z": [0.45, 0.9],
                }
            )
            lo = p.sidewalk - gap - depth
            items += [(s - 0.9, lo, lo + depth), (s, lo, lo + depth), (s + 0.9, lo, lo + depth)]
        if p.cars:  # parked cars on the carriageway beside this side
            for _ in range(int(rng.integers(0, 3))):
                s = float(rng.uniform(8.0, length - 8.0))
                c = a + u * s - n * 1.1
                if self._free(c, 3.5) and self._car_clear(c):
                    self.obstacles.append(
                        {
                            "kind": "car",
                            "box": [_r(c[0]), _r(c[1]), 4.2, 1.8, _r(yaw)],
                            "z": [0.3, 1.5],
                        }
                    )
        return items

    def _car_clear(self, c: np.ndarray) -> bool:
        for ob in self.obstacles:
            if ob["kind"] == "car" and np.hypot(ob["box"][0] - c[0], ob["box"][1] - c[1]) < 5.0:
                return False
        return True

    # -- people, places, course ------------------------------------------------------
    def pedestrians(self) -> list[dict]:
        p, rng = self.p, self.rng
        out = []
        k = 0
        d = p.sidewalk - 0.7 if p.sidewalk >= 3.0 else p.sidewalk / 2
        for i in range(self.nx):
            for j in range(self.ny):
                if p.sidewalk < 3.0 and (i, j) == (0, 0):
                    continue  # a narrow sidewalk's course block: nobody standing on the course
                x0, y0, x1, y1 = self.block(i, j)
                corner = int(rng.integers(0, 4))
                cx = x0 + d if corner in (0, 3) else x1 - d
                cy = y0 + d if corner in (0, 1) else y1 - d
                k += 1
                out.append(
                    {"id": f"p{k}", "at": [_r(cx), _r(cy)], "knows": bool(rng.random() < 0.8)}
                )
                if p.walkers and rng.random() < 0.5:
                    side = int(rng.integers(0, 4))
                    a, b, n = self._side(x0, y0, x1, y1, side)
                    u = (b - a) / np.hypot(*(b - a))
                    off = 0.85 if p.sidewalk >= 3.0 else p.sidewalk / 2
                    pa, pb = a + u * 6.0 + n * off, b - u * 6.0 + n * off
                    k += 1
                    out.append(
                        {
                            "id": f"p{k}",
                            "at": [_r(pa[0]), _r(pa[1])],
                            "walk": {
                                "path": [[_r(pa[0]), _r(pa[1])], [_r(pb[0]), _r(pb[1])]],
                                "speed": _r(rng.uniform(0.8, 1.3)),
                                "loop": True,
                            },
                            "knows": bool(rng.random() < 0.8),
                        }
                    )
        return out

    def loop(self, i: int, j: int, off: float) -> list[np.ndarray]:
        """Corners of the course loop round block (i, j), counter-clockwise from south-west."""
        x0, y0, x1, y1 = self.block(i, j)
        return [
            np.array(c)
            for c in (
                (x0 + off, y0 + off),
                (x1 - off, y0 + off),
                (x1 - off, y1 - off),
                (x0 + off, y1 - off),
            )
        ]

    def course(self) -> tuple[list[list[float]], tuple[float, float, float]]:
        p = self.p
        off = p.course_offset
        x0, y0, x1, _y1 = self.block(0, 0)
        start = np.array([(x0 + x1) / 2, y0 + off])
        sw, se, ne, nw = self.loop(0, 0, off)
        pts = [start, *self.weave(0, 0, 0, start, se), se, *self.weave(0, 0, 1, se, ne), ne]
        pts += [*self.weave(0, 0, 2, ne, nw), nw, *self.weave(0, 0, 3, nw, sw), sw]
        pts += [*self.weave(0, 0, 0, sw, start), start, *self.weave(0, 0, 0, start, se), se]
        if self.nx > 1 and p.ramps:
            yc = y0 + p.crossing_offset
            bx0, _, _, _ = self.block(1, 0)
            q_sw, q_se, q_ne, q_nw = self.loop(1, 0, off)
            entry = np.array([bx0 + off, yc])
            pts += [
                np.array([x1 - off, yc]),
                np.array([x1, yc]),
                np.array([bx0, yc]),
                entry,
                q_sw,
                q_se,
                q_ne,
                q_nw,
                entry,
            ]
        return [[_r(q[0]), _r(q[1])] for q in pts], (_r(start[0]), _r(start[1]), 0.0)

    def weave(self, i: int, j: int, side: int, pa: np.ndarray, pb: np.ndarray) -> list[np.ndarray]:
        """Waypoints strictly between pa and pb (on one side's course line) that swerve to the
        middle of the free sidewalk beside each piece of furniture (only with ``weave``)."""
        if not self.p.weave:
            return []
        a, b, n = self._side(*self.block(i, j), side)
        u = (b - a) / np.hypot(*(b - a))
        sa, sb = float((pa - a) @ u), float((pb - a) @ u)
        out = []
        for s, lo, hi in sorted(self.side_items.get((i, j, side), [])):
            if not (sa + 0.5 < s < sb - 0.5):
                continue
            below, above = lo, self.p.sidewalk - hi
            mid = lo / 2 if below >= above else (hi + self.p.sidewalk) / 2
            out.append(a + u * s + n * mid)
        return out

    def goal(self) -> tuple[str, list[float]]:
        x0, _, x1, y1 = self.block(self.nx - 1, self.ny - 1)
        return "Marienplatz", [_r(x0 + 0.35 * (x1 - x0)), _r(y1 - self.p.course_offset)]


def generate_world(
    blocks: tuple[int, int], seed: int, *, params: GenParams | None = None, name: str | None = None
) -> dict:
    """A grid city of ``blocks`` = (columns, rows) as a YAML-ready mapping (SPEC world format).

    Args:
        blocks: number of blocks east-west and north-south (each >= 1).
        seed: seeds the furniture, cars, pedestrians and building heights.
        params: dimensions (sidewalk width, ramps on/off...).
        name: the world's name (default ``grid-NxM-sS``).

    Returns:
        A mapping ready for ``yaml.safe_dump`` or :func:`ace_bt.sim.load_world`.
    """
    nx, ny = int(blocks[0]), int(blocks[1])
    if nx < 1 or ny < 1:
        raise ValueError("blocks must be at least 1 x 1")
    p = params or GenParams()
    city = _City(nx, ny, p, np.random.default_rng(seed))
    city.ground()
    city.furniture()
    inters = {
        city.iid(i, j): [_r(city.X[i]), _r(city.Y[j])] for i in range(nx + 1) for j in range(ny + 1)
    }
    streets = [[city.iid(i, j), city.iid(i + 1, j)] for j in range(ny + 1) for i in range(nx)]
    streets += [[city.iid(i, j), city.iid(i, j + 1)] for i in range(nx + 1) for j in range(ny)]
    course, start = city.course()
    goal, goal_xy = city.goal()
    return {
        "world": name or f"grid-{nx}x{ny}-s{seed}",
        "bounds": [0.0, 0.0, _r(city.xmax), _r(city.ymax)],
        "areas": city.areas,
        "obstacles": city.obstacles,
        "intersections": inters,
        "streets": streets,
        "places": {goal: goal_xy},
        "robot": {"start": list(start), "goal": goal},
        "course": course,
        "pedestrians": city.pedestrians(),
    }
