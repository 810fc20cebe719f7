"""Generic behaviours: fixed statuses, waiting on simulated time, blackboard checks and writes.

What it is: small :class:`~ace_bt.tree.AceBehaviour` leaves every tree may use —
``succeed``, ``fail``, ``running``, ``wait`` (simulated seconds, read from ``/time``; never the
wall clock), ``check_blackboard`` (compare a key with a value), ``set_blackboard`` (write a
value to a key) and ``error_is`` (a condition: ``/error`` holds one of the given SPEC error
codes, for recovery branches). They are collected through :data:`BEHAVIOURS`. What it is not:
mission or navigation behaviours.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from py_trees.common import Status

from ace_bt.errors import ErrorCode
from ace_bt.tree.behaviour import AceBehaviour, PortInformation
from ace_bt.tree.spec import KEY_RE


class Succeed(AceBehaviour):
    """Always SUCCESS."""

    NAME = "succeed"

    def update(self) -> Status:
        return Status.SUCCESS


class Fail(AceBehaviour):
    """Always FAILURE."""

    NAME = "fail"

    def update(self) -> Status:
        return Status.FAILURE


class Running(AceBehaviour):
    """Always RUNNING."""

    NAME = "running"

    def update(self) -> Status:
        return Status.RUNNING


@dataclass(frozen=True)
class WaitParams:
    seconds: float
    """Simulated seconds to stay RUNNING after the first tick."""

    def __post_init__(self) -> None:
        if self.seconds < 0:
            raise ValueError("seconds must not be negative")


class Wait(AceBehaviour):
    """RUNNING until ``seconds`` of simulated time (``/time``) passed since it started."""

    NAME = "wait"
    Params = WaitParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {"time": PortInformation(float)}
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {"time": "/time"}

    def initialise(self) -> None:
        self.start: float | None = None

    def update(self) -> Status:
        now = float(self.get_input("time"))
        if self.start is None:
            self.start = now
        return Status.SUCCESS if now - self.start >= self.params.seconds else Status.RUNNING


def _check_key(key: str) -> None:
    if not KEY_RE.match(key):
        raise ValueError(f"key {key!r} is not a blackboard key (e.g. /route or route)")


_OPS = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "in": lambda a, b: a in b,
}


@dataclass(frozen=True)
class CheckBlackboardParams:
    key: str
    """The key to read (absolute, or relative to the subtree namespace)."""
    op: Literal["==", "!=", "<", "<=", ">", ">=", "in", "exists", "is_none"] = "=="
    """How to compare the key's value with ``value`` (``exists``/``is_none`` ignore it)."""
    value: Any = None
    """What to compare with."""

    def __post_init__(self) -> None:
        _check_key(self.key)


class CheckBlackboard(AceBehaviour):
    """A condition on one key: SUCCESS when ``<key's value> <op> value`` holds."""

    NAME = "check_blackboard"
    Params = CheckBlackboardParams
    IS_CONDITION = True
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {"entry": PortInformation(object)}

    @classmethod
    def params_remap(cls, params: CheckBlackboardParams) -> dict[str, str]:
        return {"entry": params.key}

    def update(self) -> Status:
        missing = object()
        value = self.read("entry", missing)
        op = self.params.op
        if op == "exists":
            return Status.SUCCESS if value is not missing else Status.FAILURE
        if op == "is_none":
            return Status.SUCCESS if value is missing else Status.FAILURE
        if value is missing:
            return Status.FAILURE
        try:
            ok = bool(_OPS[op](value, self.params.value))
        except TypeError:
            ok = False
        return Status.SUCCESS if ok else Status.FAILURE


@dataclass(frozen=True)
class SetBlackboardParams:
    key: str
    """The key to write (absolute, or relative to the subtree namespace)."""
    value: Any = None
    """The value written on every tick."""

    def __post_init__(self) -> None:
        _check_key(self.key)


class SetBlackboard(AceBehaviour):
    """Writes ``value`` to ``key`` and succeeds."""

    NAME = "set_blackboard"
    Params = SetBlackboardParams
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {"entry": PortInformation(object)}

    @classmethod
    def params_remap(cls, params: SetBlackboardParams) -> dict[str, str]:
        return {"entry": params.key}

    def update(self) -> Status:
        self._set_output("entry", self.params.value)
        return Status.SUCCESS


_CODES = tuple(c.value for c in ErrorCode)


@dataclass(frozen=True)
class ErrorIsParams:
    codes: tuple[str, ...]
    """SPEC error codes (ErrorCode values) that make the condition true."""

    def __post_init__(self) -> None:
        for code in self.codes:
            if code not in _CODES:
                raise ValueError(f"unknown error code {code!r} (one of {', '.join(_CODES)})")


class ErrorIs(AceBehaviour):
    """A condition: SUCCESS when ``/error`` holds one of ``codes``, FAILURE otherwise."""

    NAME = "error_is"
    Params = ErrorIsParams
    IS_CONDITION = True
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {"error": PortInformation(object)}
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {"error": "/error"}

    def update(self) -> Status:
        error = self.read("error")
        return (
            Status.SUCCESS
            if error is not None and str(error) in self.params.codes
            else Status.FAILURE
        )


BEHAVIOURS: list[type] = [Succeed, Fail, Running, Wait, CheckBlackboard, SetBlackboard, ErrorIs]
"""The behaviours this module registers."""
