"""Loading and validating world files and dialogue scripts (SPEC "World format", "Dialogue
script format").

What it is: :func:`load_world` and :func:`load_dialogue`, turning YAML (a path, or an
already-parsed mapping) into :class:`WorldSpec` / :class:`Dialogue`. Every mistake is an
:class:`~ace_bt.errors.InputError` naming the file, the line and the key path (``areas[3].
polygon``), with a "did you mean" where one fits. Angles are degrees in YAML, radians after.
What it is not: the geometry checks that need the composed ground (start free of prisms and
curbs is checked here through :mod:`ace_bt.sim.ground`, but nothing is simulated).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ace_bt.errors import InputError
from ace_bt.sim.spec import (
    AREA_KINDS,
    ASK_VALUES,
    REPLY_VALUES,
    TURN_VALUES,
    Answer,
    Area,
    Dialogue,
    PedestrianSpec,
    Prism,
    Walk,
    WorldSpec,
    box_polygon,
    ccw,
    circle_polygon,
)
from ace_bt.validation import did_you_mean
from ace_bt.yamlio import line_of, load_yaml, resolve_path

WORLD_KEYS_REQUIRED = ("world", "bounds", "areas", "places", "robot")
WORLD_KEYS_OPTIONAL = ("obstacles", "intersections", "streets", "course", "pedestrians")


class _Ctx:
    """Where we are: the file, for error messages."""

    def __init__(self, file: str | None) -> None:
        self.file = file

    def error(
        self, message: str, container: Any, key: Any, where: str, hint: str | None = None
    ) -> InputError:
        line = line_of(container, key) if key is not None else line_of(container)
        return InputError(message, self.file, line, where or None, hint)

    # -- typed readers ------------------------------------------------------------
    def keys(self, m: Any, where: str, required: tuple, optional: tuple = ()) -> None:
        if not isinstance(m, dict):
            raise InputError("expected a mapping", self.file, line_of(m), where or None)
        allowed = (*required, *optional)
        for k in m:
            if k not in allowed:
                raise self.error(
                    f"unknown key {k!r}",
                    m,
                    k,
                    f"{where}.{k}" if where else str(k),
                    did_you_mean(str(k), allowed),
                )
        for k in required:
            if k not in m:
                raise self.error(f"missing key {k!r}", m, None, where)

    def number(self, parent: Any, key: Any, where: str) -> float:
        v = parent[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(f"expected a number, got {v!r}", parent, key, where)
        return float(v)

    def numbers(self, parent: Any, key: Any, where: str, n: int, what: str) -> list[float]:
        v = parent[key]
        if not isinstance(v, list) or len(v) != n:
            raise self.error(f"expected {what}, got {v!r}", parent, key, where)
        return [self.number(v, i, f"{where}[{i}]") for i in range(n)]

    def point(self, parent: Any, key: Any, where: str) -> tuple[float, float]:
        x, y = self.numbers(parent, key, where, 2, "a point [x, y]")
        return (x, y)

    def points(self, parent: Any, key: Any, where: str, min_n: int, what: str) -> np.ndarray:
        v = parent[key]
        if not isinstance(v, list):
            raise self.error(
                f"expected a list of points [[x, y], ...], got {v!r}", parent, key, where
            )
        if len(v) < min_n:
            raise self.error(
                f"{what} needs {min_n} or more points, got {len(v)}", parent, key, where
            )
        return np.array([self.point(v, i, f"{where}[{i}]") for i in range(len(v))], dtype=float)

    def string(self, parent: Any, key: Any, where: str) -> str:
        v = parent[key]
        if not isinstance(v, str) or not v:
            raise self.error(f"expected a name (a string), got {v!r}", parent, key, where)
        return v

    def boolean(self, parent: Any, key: Any, where: str) -> bool:
        v = parent[key]
        if not isinstance(v, bool):
            raise self.error(f"expected true or false, got {v!r}", parent, key, where)
        return v

    def mapping(self, parent: Any, key: Any, where: str) -> dict:
        v = parent[key]
        if not isinstance(v, dict):
            raise self.error(f"expected a mapping, got {v!r}", parent, key, where)
        return v

    def seq(self, parent: Any, key: Any, where: str) -> list:
        v = parent[key]
        if not isinstance(v, list):
            raise self.error(f"expected a list, got {v!r}", parent, key, where)
        return v


# ============================================================================= world ==


def _source_of(path_or_mapping: Any, source: str | None) -> tuple[Any, str | None]:
    if isinstance(path_or_mapping, (str, Path)):
        return load_yaml(path_or_mapping), str(path_or_mapping)
    return path_or_mapping, source or getattr(path_or_mapping, "file", None)


def load_world(path_or_mapping: str | Path | dict, source: str | None = None) -> WorldSpec:
    """Load and validate a world (SPEC "World format").

    Args:
        path_or_mapping: a YAML file, or a mapping already parsed (e.g. from
            :func:`generate_world` or a test's dict).
        source: the file name used in errors and to resolve dialogue paths when a mapping
            is given (defaults to the mapping's own file, if it came from ``load_yaml``).

    Returns:
        The validated :class:`WorldSpec` (angles in radians).

    Raises:
        InputError: naming file, line and key path of the first mistake.
    """
    doc, source = _source_of(path_or_mapping, source)
    c = _Ctx(source)
    c.keys(doc, "", WORLD_KEYS_REQUIRED, WORLD_KEYS_OPTIONAL)
    name = c.string(doc, "world", "world")
    bounds = _bounds(c, doc)
    areas = tuple(
        _area(c, a, f"areas[{i}]", doc["areas"], i)
        for i, a in enumerate(c.seq(doc, "areas", "areas"))
    )
    if not areas:
        raise c.error("a world needs at least one area", doc, "areas", "areas")
    obstacles = tuple(
        _prism(c, o, f"obstacles[{i}]", doc["obstacles"], i)
        for i, o in enumerate(c.seq(doc, "obstacles", "obstacles") if "obstacles" in doc else [])
    )
    inters = _named_points(c, doc, "intersections")
    streets = _streets(c, doc, inters)
    places = _named_points(c, doc, "places")
    start, goal = _robot(c, doc, places)
    course = (
        tuple(map(tuple, c.points(doc, "course", "course", 2, "a course")))
        if "course" in doc and doc["course"] is not None
        else ()
    )
    peds = _pedestrians(c, doc, inters, source)
    data = {
        "areas": areas,
        "obstacles": obstacles,
        "intersections": inters,
        "streets": streets,
        "places": places,
        "robot_start": start,
        "course": course,
        "pedestrians": peds,
    }
    spec = WorldSpec(name=name, bounds=bounds, goal_name=goal, source=source, _data=data)
    _check_start(c, doc, spec)
    return spec


def _bounds(c: _Ctx, doc: Any) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = c.numbers(doc, "bounds", "bounds", 4, "[xmin, ymin, xmax, ymax]")
    if not (x1 > x0 and y1 > y0):
        raise c.error(
            "bounds must be [xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin",
            doc,
            "bounds",
            "bounds",
        )
    return (x0, y0, x1, y1)


def _area(c: _Ctx, a: Any, where: str, parent: Any, i: int) -> Area:
    if not isinstance(a, dict):
        raise c.error(f"expected a mapping, got {a!r}", parent, i, where)
    kind = a.get("kind")
    if kind not in AREA_KINDS:
        if "kind" not in a:
            raise c.error("missing key 'kind'", a, None, where)
        raise c.error(
            f"unknown area kind {kind!r}",
            a,
            "kind",
            f"{where}.kind",
            did_you_mean(str(kind), AREA_KINDS),
        )
    if kind == "ramp":
        c.keys(a, where, ("kind", "polygon", "height", "axis"))
    else:
        c.keys(a, where, ("kind", "polygon", "height"))
    poly = ccw(c.points(a, "polygon", f"{where}.polygon", 3, "a polygon"))
    if kind == "ramp":
        h = a["height"]
        if not isinstance(h, list) or len(h) != 2:
            raise c.error(
                f"a ramp's height is [at axis start, at axis end], got {h!r}",
                a,
                "height",
                f"{where}.height",
            )
        h0, h1 = (c.number(h, j, f"{where}.height[{j}]") for j in range(2))
        ax = a["axis"]
        if not isinstance(ax, list) or len(ax) != 2:
            raise c.error(
                f"a ramp's axis is [[x0, y0], [x1, y1]], got {ax!r}", a, "axis", f"{where}.axis"
            )
        p0, p1 = c.point(ax, 0, f"{where}.axis[0]"), c.point(ax, 1, f"{where}.axis[1]")
        if math.hypot(p1[0] - p0[0], p1[1] - p0[1]) < 1e-6:
            raise c.error("a ramp's axis needs two different points", a, "axis", f"{where}.axis")
        return Area(kind, poly, (h0, h1), (p0, p1))
    return Area(kind, poly, c.number(a, "height", f"{where}.height"))


def _prism(c: _Ctx, o: Any, where: str, parent: Any, i: int) -> Prism:
    if not isinstance(o, dict):
        raise c.error(f"expected a mapping, got {o!r}", parent, i, where)
    shapes = [k for k in ("polygon", "box", "circle") if k in o]
    c.keys(o, where, ("kind", "z"), ("polygon", "box", "circle"))
    if len(shapes) != 1:
        raise c.error(
            f"an obstacle needs exactly one footprint (polygon, box or circle), got {len(shapes)}",
            o,
            shapes[1] if len(shapes) > 1 else None,
            where,
        )
    kind = c.string(o, "kind", f"{where}.kind")
    bottom, top = c.numbers(o, "z", f"{where}.z", 2, "[bottom, top]")
    if not bottom < top:
        raise c.error(
            f"bottom must be below top, got z: [{bottom:g}, {top:g}]", o, "z", f"{where}.z"
        )
    shape = shapes[0]
    circle = None
    if shape == "polygon":
        poly = ccw(c.points(o, "polygon", f"{where}.polygon", 3, "a polygon"))
    elif shape == "box":
        cx, cy, ln, wd, yaw = c.numbers(
            o, "box", f"{where}.box", 5, "box: [cx, cy, length, width, yaw]"
        )
        if ln <= 0 or wd <= 0:
            raise c.error("a box's length and width must be positive", o, "box", f"{where}.box")
        poly = box_polygon(cx, cy, ln, wd, math.radians(yaw))
    else:
        cx, cy, r = c.numbers(o, "circle", f"{where}.circle", 3, "circle: [cx, cy, r]")
        if r <= 0:
            raise c.error(
                f"a circle's radius must be positive, got {r:g}", o, "circle", f"{where}.circle"
            )
        circle = (cx, cy, r)
        poly = circle_polygon(cx, cy, r)
    return Prism(kind, poly, bottom, top, circle)


def _named_points(c: _Ctx, doc: Any, key: str) -> dict[str, tuple[float, float]]:
    if key not in doc or doc[key] is None:
        return {}
    m = c.mapping(doc, key, key)
    out = {}
    for k in m:
        if not isinstance(k, str):
            raise c.error(f"a name must be a string, got {k!r}", m, k, f"{key}.{k}")
        out[k] = c.point(m, k, f"{key}.{k}")
    return out


def _streets(c: _Ctx, doc: Any, inters: dict) -> tuple[tuple[str, str], ...]:
    if "streets" not in doc or doc["streets"] is None:
        return ()
    seq = c.seq(doc, "streets", "streets")
    out = []
    for i, s in enumerate(seq):
        w = f"streets[{i}]"
        if not isinstance(s, list) or len(s) != 2:
            raise c.error(f"a street is [intersection, intersection], got {s!r}", seq, i, w)
        for j in range(2):
            if not isinstance(s[j], str) or s[j] not in inters:
                raise c.error(
                    f"unknown intersection {s[j]!r}",
                    seq,
                    i,
                    f"{w}[{j}]",
                    did_you_mean(str(s[j]), inters),
                )
        if s[0] == s[1]:
            raise c.error("a street joins two different intersections", seq, i, w)
        out.append((s[0], s[1]))
    return tuple(out)


def _robot(c: _Ctx, doc: Any, places: dict) -> tuple[tuple[float, float, float], str]:
    r = doc["robot"]
    c.keys(r, "robot", ("start", "goal"))
    x, y, yaw = c.numbers(r, "start", "robot.start", 3, "start: [x, y, yaw]")
    goal = c.string(r, "goal", "robot.goal")
    if goal not in places:
        raise c.error(
            f"unknown place {goal!r}", r, "goal", "robot.goal", did_you_mean(goal, places)
        )
    return (x, y, math.radians(yaw)), goal


def _pedestrians(c: _Ctx, doc: Any, inters: dict, source: str | None) -> tuple[PedestrianSpec, ...]:
    if "pedestrians" not in doc or doc["pedestrians"] is None:
        return ()
    seq = c.seq(doc, "pedestrians", "pedestrians")
    out: list[PedestrianSpec] = []
    seen: set[str] = set()
    for i, p in enumerate(seq):
        w = f"pedestrians[{i}]"
        if not isinstance(p, dict):
            raise c.error(f"expected a mapping, got {p!r}", seq, i, w)
        c.keys(p, w, ("id", "at"), ("walk", "knows", "dialogue"))
        pid = c.string(p, "id", f"{w}.id")
        if pid in seen:
            raise c.error(f"duplicate pedestrian id {pid!r}", p, "id", f"{w}.id")
        seen.add(pid)
        at = c.point(p, "at", f"{w}.at")
        walk = None
        if p.get("walk") is not None:
            wk = p["walk"]
            c.keys(wk, f"{w}.walk", ("path",), ("speed", "loop"))
            path = c.points(wk, "path", f"{w}.walk.path", 1, "a walk path")
            speed = c.number(wk, "speed", f"{w}.walk.speed") if "speed" in wk else 1.2
            if speed <= 0:
                raise c.error(
                    f"speed must be positive, got {speed:g}", wk, "speed", f"{w}.walk.speed"
                )
            loop = c.boolean(wk, "loop", f"{w}.walk.loop") if "loop" in wk else True
            walk = Walk(tuple(map(tuple, path)), speed, loop)
        knows = c.boolean(p, "knows", f"{w}.knows") if "knows" in p else True
        dialogue = None
        if p.get("dialogue") is not None:
            d = p["dialogue"]
            if isinstance(d, str):
                path = resolve_path(d, source)
                if not path.is_file():
                    raise c.error(
                        f"dialogue file not found: {path}", p, "dialogue", f"{w}.dialogue"
                    )
                dialogue = load_dialogue(path)
                dfile = str(path)
            elif isinstance(d, dict):
                dialogue = _dialogue(_Ctx(c.file), d, f"{w}.dialogue")
                dfile = c.file
            else:
                raise c.error(
                    f"dialogue is a file name or a script, got {d!r}",
                    p,
                    "dialogue",
                    f"{w}.dialogue",
                )
            _check_point_to(dialogue, inters, dfile, f"{w}.dialogue" if isinstance(d, dict) else "")
        out.append(PedestrianSpec(pid, at, walk, knows, dialogue))
    return tuple(out)


def _check_point_to(dialogue: Dialogue, inters: dict, file: str | None, prefix: str) -> None:
    for j, a in enumerate(dialogue.answers):
        if isinstance(a.point_to, str) and a.point_to not in inters:
            where = f"{prefix}.answers[{j}].point_to" if prefix else f"answers[{j}].point_to"
            raise InputError(
                f"unknown intersection {a.point_to!r}",
                file,
                a.line,
                where,
                did_you_mean(a.point_to, inters),
            )


def _check_start(c: _Ctx, doc: Any, spec: WorldSpec) -> None:
    from ace_bt.sim.ground import start_problem  # local: ground imports spec types

    x, y, _ = spec.robot_start
    x0, y0, x1, y1 = spec.bounds
    r = doc["robot"]
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise c.error(f"the start ({x:g}, {y:g}) lies outside bounds", r, "start", "robot.start")
    problem = start_problem(spec)
    if problem:
        raise c.error(f"the start is not free: {problem}", r, "start", "robot.start")


# ========================================================================== dialogue ==


def load_dialogue(path_or_mapping: str | Path | dict, source: str | None = None) -> Dialogue:
    """Load and validate a dialogue script (SPEC "Dialogue script format").

    Intersection ids in ``point_to`` are checked against a world only when the script is
    loaded through :func:`load_world`. Bearings are degrees in YAML, radians after.

    Raises:
        InputError: naming file, line and key path (``answers[1].reply``).
    """
    doc, source = _source_of(path_or_mapping, source)
    return _dialogue(_Ctx(source), doc, "")


def _dialogue(c: _Ctx, doc: Any, prefix: str) -> Dialogue:
    c.keys(doc, prefix, ("answers",))
    seq = c.seq(doc, "answers", f"{prefix}.answers" if prefix else "answers")
    out = []
    for i, a in enumerate(seq):
        w = f"{prefix}.answers[{i}]" if prefix else f"answers[{i}]"
        if not isinstance(a, dict):
            raise c.error(f"expected a mapping, got {a!r}", seq, i, w)
        c.keys(a, w, ("ask",), ("reply", "point_to", "route"))
        ask = a["ask"]
        if ask not in ASK_VALUES:
            raise c.error(
                f"unknown question {ask!r}",
                a,
                "ask",
                f"{w}.ask",
                did_you_mean(str(ask), ASK_VALUES),
            )
        reply = a.get("reply")
        if isinstance(reply, bool):
            reply = "yes" if reply else "no"
        if reply is not None and reply not in REPLY_VALUES:
            raise c.error(
                f"unknown reply {reply!r}",
                a,
                "reply",
                f"{w}.reply",
                did_you_mean(str(reply), REPLY_VALUES),
            )
        point_to: str | float | None = None
        if "point_to" in a:
            pt = a["point_to"]
            if isinstance(pt, str):
                point_to = pt
            elif isinstance(pt, dict):
                c.keys(pt, f"{w}.point_to", ("bearing",))
                point_to = math.radians(c.number(pt, "bearing", f"{w}.point_to.bearing"))
            else:
                raise c.error(
                    f"point_to is an intersection id or {{bearing: degrees}}, got {pt!r}",
                    a,
                    "point_to",
                    f"{w}.point_to",
                )
        route: tuple[str, ...] = ()
        if "route" in a:
            rs = c.seq(a, "route", f"{w}.route")
            for j, t in enumerate(rs):
                if t not in TURN_VALUES:
                    raise c.error(
                        f"unknown turn {t!r}",
                        rs,
                        j,
                        f"{w}.route[{j}]",
                        did_you_mean(str(t), TURN_VALUES),
                    )
            route = tuple(rs)
        if (point_to is not None or route) and ask not in ("direction", "any"):
            raise c.error(
                f"point_to and route answer a direction question, not {ask!r}", a, "ask", f"{w}.ask"
            )
        if point_to is None and route:
            raise c.error(
                "a route needs point_to (where the first leg goes)", a, "route", f"{w}.route"
            )
        if point_to is None and reply is None:
            raise c.error("an answer needs reply or point_to", a, None, w)
        if point_to is not None and reply not in (None, "answer"):
            raise c.error(
                f"point_to goes with reply 'answer', not {reply!r}", a, "reply", f"{w}.reply"
            )
        if point_to is not None:
            reply = "answer"
        out.append(Answer(ask, reply, point_to, route, line_of(seq, i)))
    return Dialogue(tuple(out), c.file)
