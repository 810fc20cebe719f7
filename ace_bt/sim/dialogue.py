"""Dialogue scripts (SPEC "Dialogue script format"): loading and validation.

What it is: :func:`load_dialogue` and the parser shared with inline scripts in world files.
Each entry becomes an :class:`~ace_bt.sim.spec.Answer`; YAML booleans (``yes``/``no``) become
the replies "yes"/"no"; bearings are degrees in YAML and radians after. Entries answer the
dialogue protocol's steps by their ``ask`` name: ``help`` (yes: touches the screen; refuse,
walk_away, ignore), ``direction`` (both pointing steps, and with ``route`` the buttons too),
``route`` (the buttons only: ``route: [left, straight]``, or a reply such as walk_away),
``confirm``, ``cross_street``, or ``any``. What it is not: the
matching rule (that is :mod:`ace_bt.sim.hri`), nor the check of ``point_to`` ids against a
world's intersections (done by :func:`ace_bt.sim.parse.load_world`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ace_bt.sim.reader import Reader, source_of
from ace_bt.sim.spec import ASK_VALUES, REPLY_VALUES, TURN_VALUES, Answer, Dialogue
from ace_bt.validation import did_you_mean, expect_kind
from ace_bt.yamlio import line_of


def load_dialogue(path_or_mapping: str | Path | dict, source: str | None = None) -> Dialogue:
    """Load and validate a dialogue script (SPEC "Dialogue script format").

    Intersection ids in ``point_to`` are checked against a world only when the script is
    loaded through :func:`load_world`. Bearings are degrees in YAML, radians after.

    Raises:
        InputError: naming file, line and key path (``answers[1].reply``).
    """
    doc, source = source_of(path_or_mapping, source)
    expect_kind(doc, "dialogue", source)
    return parse_dialogue(Reader(source), doc, "")


def parse_dialogue(c: Reader, doc: Any, prefix: str) -> Dialogue:
    """Validate a parsed script; ``prefix`` is its key path inside a world file ("" alone)."""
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
        route: tuple[str, ...] | None = None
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
        reply = _check_combination(c, a, w, ask, reply, point_to, route)
        out.append(Answer(ask, reply, point_to, route, line_of(seq, i)))
    return Dialogue(tuple(out), c.file)


def _check_combination(
    c: Reader,
    a: dict,
    w: str,
    ask: str,
    reply: str | None,
    point_to: str | float | None,
    route: tuple[str, ...] | None,
) -> str | None:
    """The reply an entry stands for, after checking that its keys fit its ``ask``."""
    if ask == "route":  # the buttons only: a route, or a reply such as walk_away
        if point_to is not None:
            raise c.error(
                "a route entry answers only the buttons: point_to belongs to a direction entry",
                a,
                "point_to",
                f"{w}.point_to",
            )
        if route is None and reply is None:
            raise c.error("a route entry needs route or reply", a, None, w)
        if route is not None and reply not in (None, "answer"):
            raise c.error(
                f"route goes with reply 'answer', not {reply!r}", a, "reply", f"{w}.reply"
            )
        return "answer" if route is not None else reply
    if point_to is not None and ask not in ("direction", "any"):
        raise c.error(
            f"point_to and route answer a direction question, not {ask!r}", a, "ask", f"{w}.ask"
        )
    if route is not None and ask not in ("direction", "any"):
        raise c.error(
            f"route answers a direction or route question, not {ask!r}", a, "ask", f"{w}.ask"
        )
    if point_to is None and route is not None:
        raise c.error("a route needs point_to (where the first leg goes)", a, "route", f"{w}.route")
    if point_to is None and reply is None:
        raise c.error("an answer needs reply or point_to", a, None, w)
    if point_to is not None and reply not in (None, "answer"):
        raise c.error(f"point_to goes with reply 'answer', not {reply!r}", a, "reply", f"{w}.reply")
    return "answer" if point_to is not None else reply
