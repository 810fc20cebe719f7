"""The information wall, made checkable: world data raises outside the simulator when enforced.

What it is: a context variable saying "we are inside the simulator" (set by the
:func:`inside` decorator on Simulator methods, the oracle and the world tools), and an
:func:`enforce` context manager a test enters so that reading a guarded :class:`WorldSpec`
field (areas, obstacles, intersections, streets, places, pedestrians, course, robot_start)
anywhere else raises :class:`WallViolation`. What it is not: security; it catches honest
mistakes (a plugin peeking at ``spec.obstacles``), not deliberate circumvention.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_INSIDE: ContextVar[int] = ContextVar("ace_bt_sim_inside", default=0)
_ENFORCED: ContextVar[bool] = ContextVar("ace_bt_sim_wall_enforced", default=False)


class WallViolation(RuntimeError):
    """World data was read from outside the simulator while the wall was enforced."""


def inside(fn: F) -> F:
    """Decorator: ``fn`` runs on the simulator's side of the wall."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        token = _INSIDE.set(_INSIDE.get() + 1)
        try:
            return fn(*args, **kwargs)
        finally:
            _INSIDE.reset(token)

    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def inside_block() -> Iterator[None]:
    """Context manager form of :func:`inside` (for code that is not a single method)."""
    token = _INSIDE.set(_INSIDE.get() + 1)
    try:
        yield
    finally:
        _INSIDE.reset(token)


@contextlib.contextmanager
def enforce() -> Iterator[None]:
    """While active, guarded world fields raise :class:`WallViolation` outside the simulator."""
    token = _ENFORCED.set(True)
    try:
        yield
    finally:
        _ENFORCED.reset(token)


def is_enforced() -> bool:
    """True while an :func:`enforce` block is active."""
    return _ENFORCED.get()


def check(field: str) -> None:
    """Raise if ``field`` may not be read here."""
    if _ENFORCED.get() and not _INSIDE.get():
        raise WallViolation(
            f"world field {field!r} read outside the simulator (information wall); plugins "
            "and behaviours may only use sensor messages, HRI events and the blackboard"
        )
