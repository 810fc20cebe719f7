"""The information wall, made checkable: world data and truth raise outside their sides.

What it is: one context variable saying "this code runs on a side that may see the truth",
an :func:`enforce` context manager a test enters to switch the check on, and the few ways
of being on an allowed side (SPEC "The information wall"):

* the **simulator itself**: :func:`inside` (decorator) / :func:`inside_block` on Simulator
  methods, world loading and drawing;
* the **runner's measurement side**: :func:`measuring` (context manager or decorator),
  entered by the runner around its metrics (true pose, clearance, person distance, the stuck
  detector on the true pose), the world-side event drain, summary building (the outcome and
  the map metrics), and the one hand-over SPEC allows: the oracle, fetched only when a plugin
  named ``ground_truth`` is chosen;
* the **ground_truth oracles**: :class:`ace_bt.sim.oracle.SimOracle`'s methods are
  :func:`inside`; the object itself can only be made on an allowed side (its constructor is
  :func:`truth`), so holding it is the permission.

What is guarded: the :class:`~ace_bt.sim.spec.WorldSpec` fields (via :func:`check`) and
every Simulator method or property returning world truth, marked :func:`truth` (true pose in
any frame, truth raster, oracle, pedestrian poses, clearance, person distance, collisions,
world-side events and statistics). Called while enforced from anywhere else, they raise
:class:`WallViolation`. A new truth method must be marked :func:`truth` too.

Cost: entering a side is one ``ContextVar.set``/``reset``; a guarded call is one or two
``ContextVar.get`` on top — no exceptions on the allowed path, so the runner's per-step
metrics stay cheap. Code run on an allowed side must not call robot-side code (plugins,
behaviours): keep :func:`measuring` blocks narrow.

What it is not: security; it catches honest mistakes (a plugin peeking at ``spec.obstacles``
or a runner handing the true pose to a behaviour), not deliberate circumvention (the
Simulator's parts — ``physics``, ``crowd`` — are ordinary attributes; the robot's side never
holds the Simulator).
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
    """World data or truth was read from outside its sides while the wall was enforced."""


def inside(fn: F) -> F:
    """Decorator: ``fn`` runs on the simulator's side of the wall (callable from anywhere)."""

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


class _Measuring(contextlib.ContextDecorator):
    """One entry into the measurement side (a class, not a generator: the runner enters it
    every step, and this costs a fraction of a generator-based context manager)."""

    __slots__ = ("_token",)

    def __enter__(self) -> None:
        self._token = _INSIDE.set(_INSIDE.get() + 1)

    def __exit__(self, *exc: object) -> None:
        _INSIDE.reset(self._token)

    def _recreate_cm(self) -> _Measuring:  # as a decorator: a fresh entry per call
        return _Measuring()


def measuring() -> _Measuring:
    """The runner's measurement side (module docstring): truth may be read in here.

    Usable as ``with wall.measuring():`` or as a decorator ``@wall.measuring()``.
    """
    return _Measuring()


def truth(fn: F) -> F:
    """Decorator for a method returning world truth: raises :class:`WallViolation` when the
    wall is enforced and the caller is on no allowed side; otherwise runs it inside."""
    what = fn.__qualname__

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        depth = _INSIDE.get()
        if not depth and _ENFORCED.get():
            raise WallViolation(
                f"{what}() called outside the simulator, the runner's metrics and the "
                "ground_truth oracles (information wall); plugins and behaviours may only "
                "use sensor messages, HRI events and the blackboard"
            )
        token = _INSIDE.set(depth + 1)
        try:
            return fn(*args, **kwargs)
        finally:
            _INSIDE.reset(token)

    wrapper.wall_truth = True  # type: ignore[attr-defined]  (tests find every guarded method)
    return wrapper  # type: ignore[return-value]


def is_truth(attr: Any) -> bool:
    """True if ``attr`` (a function or a property) is guarded by :func:`truth`."""
    fn = attr.fget if isinstance(attr, property) else attr
    return bool(getattr(fn, "wall_truth", False))


@contextlib.contextmanager
def enforce() -> Iterator[None]:
    """While active, guarded world fields and truth methods raise outside their sides."""
    token = _ENFORCED.set(True)
    try:
        yield
    finally:
        _ENFORCED.reset(token)


def is_enforced() -> bool:
    """True while an :func:`enforce` block is active."""
    return _ENFORCED.get()


def check(field: str) -> None:
    """Raise if world field ``field`` may not be read here."""
    if _ENFORCED.get() and not _INSIDE.get():
        raise WallViolation(
            f"world field {field!r} read outside the simulator (information wall); plugins "
            "and behaviours may only use sensor messages, HRI events and the blackboard"
        )
