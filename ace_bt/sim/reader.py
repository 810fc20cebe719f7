"""Typed reading of parsed YAML with positions: the one helper behind the world and dialogue
loaders.

What it is: :class:`Reader`, whose methods read a number, a point, a list of points, a name...
from a mapping or list and raise :class:`~ace_bt.errors.InputError` naming the file, the line
and the key path when the value is wrong. What it is not: a format (the loaders in
:mod:`ace_bt.sim.parse` and :mod:`ace_bt.sim.dialogue` say which keys exist).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ace_bt.errors import InputError
from ace_bt.validation import did_you_mean
from ace_bt.yamlio import line_of, load_yaml


class Reader:
    """Reads values out of one file's parsed YAML, raising located errors."""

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


def source_of(path_or_mapping: Any, source: str | None) -> tuple[Any, str | None]:
    if isinstance(path_or_mapping, (str, Path)):
        return load_yaml(path_or_mapping), str(path_or_mapping)
    return path_or_mapping, source or getattr(path_or_mapping, "file", None)
