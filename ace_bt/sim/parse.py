"""Loading and validating world files (SPEC "World format").

What it is: :func:`load_world`, turning YAML (a path, or an already-parsed mapping) into a
:class:`WorldSpec`; dialogue scripts named or inlined there go through
:mod:`ace_bt.sim.dialogue`. Every mistake is an
:class:`~ace_bt.errors.InputError` naming the file, the line and the key path (``areas[3].
polygon``), with a "did you mean" where one fits. Angles are degrees in YAML, radians after.
What it is not: the geometry checks that need the composed ground (start free of prisms and
curbs is checked here through :mod:`ace_bt.sim.ground`, but nothing is simulated).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError
from ace_bt.sim.dialogue import load_dialogue, parse_dialogue
from ace_bt.sim.reader import Reader, source_of
from ace_bt.sim.spec import (
    AREA_KINDS,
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
from ace_bt.sim.wall import inside
from ace_bt.validation import did_you_mean, expect_kind, referred
from ace_bt.yamlio import line_of, resolve_path

WORLD_KEYS_REQUIRED = ("world", "bounds", "areas", "places", "robot")
WORLD_KEYS_OPTIONAL = ("obstacles", "intersections", "streets", "course", "pedestrians")


@inside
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
    doc, source = source_of(path_or_mapping, source)
    expect_kind(doc, "world", source)
    c = Reader(source)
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
    places, approaches = _places(c, doc)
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
        "place_approaches": approaches,
        "robot_start": start,
        "course": course,
        "pedestrians": peds,
    }
    spec = WorldSpec(name=name, bounds=bounds, goal_name=goal, source=source, _data=data)
    _check_start(c, doc, spec)
    return spec


def _bounds(c: Reader, doc: Any) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = c.numbers(doc, "bounds", "bounds", 4, "[xmin, ymin, xmax, ymax]")
    if not (x1 > x0 and y1 > y0):
        raise c.error(
            "bounds must be [xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin",
            doc,
            "bounds",
            "bounds",
        )
    return (x0, y0, x1, y1)


def _area(c: Reader, a: Any, where: str, parent: Any, i: int) -> Area:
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


def _prism(c: Reader, o: Any, where: str, parent: Any, i: int) -> Prism:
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


def _named_points(c: Reader, doc: Any, key: str) -> dict[str, tuple[float, float]]:
    if key not in doc or doc[key] is None:
        return {}
    m = c.mapping(doc, key, key)
    out = {}
    for k in m:
        if not isinstance(k, str):
            raise c.error(f"a name must be a string, got {k!r}", m, k, f"{key}.{k}")
        out[k] = c.point(m, k, f"{key}.{k}")
    return out


def _places(
    c: Reader, doc: Any
) -> tuple[dict[str, tuple[float, float]], dict[str, tuple[float, float]]]:
    """Places as ``name: [x, y]`` or ``name: {at: [x, y], approach: [x, y]}`` (SPEC: a place
    mid-block names the sidewalk point from which it counts as reached)."""
    if "places" not in doc or doc["places"] is None:
        return {}, {}
    m = c.mapping(doc, "places", "places")
    places, approaches = {}, {}
    for k, v in m.items():
        where = f"places.{k}"
        if not isinstance(k, str):
            raise c.error(f"a name must be a string, got {k!r}", m, k, where)
        if isinstance(v, dict):
            c.keys(v, where, ("at",), ("approach",))
            places[k] = c.point(v, "at", f"{where}.at")
            if v.get("approach") is not None:
                approaches[k] = c.point(v, "approach", f"{where}.approach")
        else:
            places[k] = c.point(m, k, where)
    return places, approaches


def _streets(c: Reader, doc: Any, inters: dict) -> tuple[tuple[str, str], ...]:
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


def _robot(c: Reader, doc: Any, places: dict) -> tuple[tuple[float, float, float], str]:
    r = doc["robot"]
    c.keys(r, "robot", ("start", "goal"))
    x, y, yaw = c.numbers(r, "start", "robot.start", 3, "start: [x, y, yaw]")
    goal = c.string(r, "goal", "robot.goal")
    if goal not in places:
        raise c.error(
            f"unknown place {goal!r}", r, "goal", "robot.goal", did_you_mean(goal, places)
        )
    return (x, y, math.radians(yaw)), goal


def _pedestrians(
    c: Reader, doc: Any, inters: dict, source: str | None
) -> tuple[PedestrianSpec, ...]:
    if "pedestrians" not in doc or doc["pedestrians"] is None:
        return ()
    seq = c.seq(doc, "pedestrians", "pedestrians")
    out: list[PedestrianSpec] = []
    seen: set[str] = set()
    for i, p in enumerate(seq):
        w = f"pedestrians[{i}]"
        if not isinstance(p, dict):
            raise c.error(f"expected a mapping, got {p!r}", seq, i, w)
        c.keys(p, w, ("id", "at"), ("walk", "knows", "misleads", "dialogue", "steps_aside"))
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
        knows, legs = _knows(c, p, w)
        misleads = c.boolean(p, "misleads", f"{w}.misleads") if "misleads" in p else False
        if misleads and not knows:
            raise c.error(
                "misleads needs a person who knows (knows: true or {legs: N})",
                p,
                "misleads",
                f"{w}.misleads",
            )
        dialogue = None
        if p.get("dialogue") is not None:
            d = p["dialogue"]
            if isinstance(d, str):
                path = resolve_path(d, source)
                if not path.is_file():
                    raise c.error(
                        f"dialogue file not found: {path}", p, "dialogue", f"{w}.dialogue"
                    )
                try:
                    dialogue = load_dialogue(path)
                except InputError as exc:  # a file of another kind: say where it is named
                    raise referred(exc, c.file, line_of(p, "dialogue"), f"{w}.dialogue") from None
                dfile = str(path)
            elif isinstance(d, dict):
                dialogue = parse_dialogue(Reader(c.file), d, f"{w}.dialogue")
                dfile = c.file
            else:
                raise c.error(
                    f"dialogue is a file name or a script, got {d!r}",
                    p,
                    "dialogue",
                    f"{w}.dialogue",
                )
            _check_point_to(dialogue, inters, dfile, f"{w}.dialogue" if isinstance(d, dict) else "")
        aside = _steps_aside(c, p, w) if p.get("steps_aside") is not None else None
        out.append(PedestrianSpec(pid, at, walk, knows, dialogue, legs, misleads, aside))
    return tuple(out)


def _steps_aside(c: Reader, p: dict, w: str) -> float:
    """``steps_aside: true | false | p`` as a probability (true 1, false 0, p in [0, 1])."""
    v = p["steps_aside"]
    if isinstance(v, bool):
        return 1.0 if v else 0.0
    if not isinstance(v, (int, float)):
        raise c.error(
            f"expected true, false or a probability in [0, 1], got {v!r}",
            p,
            "steps_aside",
            f"{w}.steps_aside",
        )
    prob = c.number(p, "steps_aside", f"{w}.steps_aside")
    if not 0.0 <= prob <= 1.0:
        raise c.error(
            f"a probability lies in [0, 1], got {prob:g}", p, "steps_aside", f"{w}.steps_aside"
        )
    return prob


def _knows(c: Reader, p: dict, w: str) -> tuple[bool, int | None]:
    """``knows: true | false | {legs: N}`` as (knows, legs); legs None: the whole route."""
    if "knows" not in p:
        return True, None
    k = p["knows"]
    if not isinstance(k, dict):
        return c.boolean(p, "knows", f"{w}.knows"), None
    c.keys(k, f"{w}.knows", ("legs",))
    legs = k["legs"]
    if isinstance(legs, bool) or not isinstance(legs, int) or legs < 1:
        raise c.error(
            f"legs is how many legs of the route the person describes, an integer >= 1, "
            f"got {legs!r}",
            k,
            "legs",
            f"{w}.knows.legs",
        )
    return True, legs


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


def _check_start(c: Reader, doc: Any, spec: WorldSpec) -> None:
    from ace_bt.sim.ground import start_problem  # local: ground imports spec types

    x, y, _ = spec.robot_start
    x0, y0, x1, y1 = spec.bounds
    r = doc["robot"]
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise c.error(f"the start ({x:g}, {y:g}) lies outside bounds", r, "start", "robot.start")
    problem = start_problem(spec)
    if problem:
        raise c.error(f"the start is not free: {problem}", r, "start", "robot.start")
