"""The episode's event log: events.jsonl, written line by line as the episode runs.

What it is: :class:`EventLog`, which turns each event into one JSON line (simulated time
only, never a wall-clock value, floats rounded so the log is byte-identical for the same
world, tree, experiment and seed), flushes it at once (an interrupted run keeps what
happened), keeps it in memory for tests, and tells the ``ace_episode_event`` observers;
:class:`Events`, a small query helper over a list of events (``events.of("dialogue")``,
ordered assertions). What it is not: the decision of *what* to log (the runner decides).

Every event is a mapping with ``t`` (simulated seconds) and ``type`` first, e.g.::

    {"t": 12.35, "type": "dialogue", "role": "robot", "question": "direction", "goal": "..."}
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from enum import Enum
from pathlib import Path
from typing import IO, Any

import numpy as np

DIGITS = 4
"""Decimal digits kept for floats in events (enough for cm and mrad)."""


def jsonable(value: Any) -> Any:
    """A JSON-friendly, deterministic copy of ``value`` (floats rounded to :data:`DIGITS`)."""
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return round(value, DIGITS)
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        items = sorted(value) if isinstance(value, (set, frozenset)) else value
        return [jsonable(v) for v in items]
    if hasattr(value, "__dataclass_fields__"):
        return {k: jsonable(getattr(value, k)) for k in value.__dataclass_fields__}
    return str(value)


class EventLog:
    """Events of one episode, written to ``path`` (if given) as they happen.

    Args:
        path: the events.jsonl file, or None to keep events in memory only.
        observers: callables receiving each event after it was written (the runner passes
            the ``ace_episode_event`` hook).
    """

    def __init__(
        self,
        path: str | Path | None = None,
        observers: Iterable[Callable[[dict[str, Any]], Any]] = (),
    ) -> None:
        self.events: list[dict[str, Any]] = []
        self._observers = list(observers)
        self._file: IO[str] | None = None
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self._file = open(path, "w", encoding="utf-8")  # noqa: SIM115 (closed in close())

    def emit(self, t: float, type_: str, /, **fields: Any) -> dict[str, Any]:
        """Record one event at simulated time ``t``; returns the event as logged (fields
        named ``t`` or ``type`` are ignored: those two are the log's own)."""
        event: dict[str, Any] = {"t": round(float(t), DIGITS), "type": type_}
        for key, value in fields.items():
            if key not in ("t", "type"):
                event[key] = jsonable(value)
        self.events.append(event)
        if self._file is not None:
            self._file.write(json.dumps(event, separators=(",", ":")) + "\n")
            self._file.flush()
        for observer in self._observers:
            observer(event)
        return event

    def close(self) -> None:
        """Close the file (events stay in memory)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> EventLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_events(path: str | Path) -> Events:
    """Load an events.jsonl file."""
    with open(path, encoding="utf-8") as fh:
        return Events([json.loads(line) for line in fh if line.strip()])


class Events:
    """A read-only query helper over a list of events (what tests assert on).

    Example::

        asked = events.of("dialogue", role="robot")
        events.assert_order(
            lambda e: e["type"] == "dialogue" and e["role"] == "robot",
            lambda e: e["type"] == "dialogue" and e["role"] == "person",
        )
    """

    def __init__(self, events: Iterable[Mapping[str, Any]]) -> None:
        self._events = [dict(e) for e in events]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self._events)

    def __len__(self) -> int:
        return len(self._events)

    def __getitem__(self, index: int) -> dict[str, Any]:
        return self._events[index]

    def of(self, type_: str, **match: Any) -> list[dict[str, Any]]:
        """Events of one type whose fields equal ``match`` (in order)."""
        return [
            e
            for e in self._events
            if e["type"] == type_ and all(e.get(k) == v for k, v in match.items())
        ]

    def types(self) -> list[str]:
        """The type of every event, in order."""
        return [e["type"] for e in self._events]

    def first(self, type_: str, **match: Any) -> dict[str, Any] | None:
        """The first matching event, or None."""
        found = self.of(type_, **match)
        return found[0] if found else None

    def index(self, predicate: Callable[[dict[str, Any]], bool], start: int = 0) -> int:
        """Index of the first event at or after ``start`` satisfying ``predicate`` (-1: none)."""
        for i in range(start, len(self._events)):
            if predicate(self._events[i]):
                return i
        return -1

    def assert_order(self, *predicates: Callable[[dict[str, Any]], bool]) -> list[int]:
        """Assert that events matching each predicate occur in this order; returns indices.

        Raises:
            AssertionError: naming the first predicate with no match after the previous one.
        """
        found, start = [], 0
        for n, predicate in enumerate(predicates):
            i = self.index(predicate, start)
            if i < 0:
                raise AssertionError(
                    f"no event matches condition #{n + 1} after event #{start} "
                    f"(types so far: {self.types()[:start]})"
                )
            found.append(i)
            start = i + 1
        return found
