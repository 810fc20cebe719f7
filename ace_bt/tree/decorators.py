"""The py_trees decorators tree YAML names, with their parameters, by snake_case name.

What it is: :data:`DECORATORS`, one :class:`DecoratorInfo` per YAML ``type`` (``retry``,
``timeout``, ``inverter``, ``eternal_guard``, ...), each with a frozen-dataclass ``Params``
checked like a behaviour's, a factory building the py_trees decorator, and the tag and
attributes it has in py_trees' XML format. Two decorators differ from py_trees' own:

* ``timeout`` is :class:`SimTimeout`: py_trees' ``Timeout`` on *simulated* time, read through
  a ``time`` input port (default key ``/time``), never the wall clock.
* ``eternal_guard`` is :class:`ConditionGuard`: py_trees' ``EternalGuard`` whose condition is
  a subtree written in YAML under ``condition:`` (ticked before every tick of ``child``; the
  child is stopped when it fails). It is shown as the decorator's first child.

What it is not: the YAML parser (:mod:`ace_bt.tree.spec`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import py_trees
from py_trees.common import OneShotPolicy, Status
from py_trees.ports import PortInformation, PortsMixin

from ace_bt.stages import NoParams

Behaviour = py_trees.behaviour.Behaviour


@dataclass(frozen=True)
class RetryParams:
    num_failures: int
    """The retry fails on the child's num_failures-th failure; earlier ones rerun it (RUNNING)."""

    def __post_init__(self) -> None:
        if self.num_failures < 1:
            raise ValueError("num_failures must be at least 1")


@dataclass(frozen=True)
class RepeatParams:
    num_success: int
    """Successes of the child needed (each rerun is RUNNING); -1 repeats forever."""

    def __post_init__(self) -> None:
        if self.num_success < 1 and self.num_success != -1:
            raise ValueError("num_success must be at least 1 (or -1 for ever)")


@dataclass(frozen=True)
class TimeoutParams:
    duration: float = 5.0
    """Simulated seconds the child may stay RUNNING before the timeout fails it."""

    def __post_init__(self) -> None:
        if self.duration <= 0:
            raise ValueError("duration must be positive")


@dataclass(frozen=True)
class OneShotParams:
    policy: Literal["on_completion", "on_successful_completion"] = "on_completion"
    """When the one-shot latches: on any completion, or on success only."""


class SimTimeout(PortsMixin, py_trees.decorators.Timeout):
    """py_trees' Timeout measured on simulated time (the ``time`` input port, ``/time``)."""

    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {"time": PortInformation(float)}
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {}
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {"time": "/time"}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        kwargs["register"] = False
        super().__init_subclass__(**kwargs)

    def __init__(
        self,
        name: str,
        child: Behaviour,
        duration: float = 5.0,
        behaviour_class_name: str | None = None,
    ) -> None:
        super().__init__(
            name=name,
            child=child,
            duration=float(duration),
            behaviour_class_name=behaviour_class_name or "Timeout",
        )

    def _now(self) -> float:
        return float(self.get_input("time"))

    def initialise(self) -> None:
        """Start the clock at the current simulated time."""
        self.finish_time = self._now() + self.duration
        self.feedback_message = ""

    def update(self) -> Status:
        """FAILURE (and the child stopped) once RUNNING past the deadline, else the child's."""
        if self.decorated.status == Status.RUNNING and self._now() > self.finish_time:
            self.feedback_message = "timed out"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        return self.decorated.status


class ConditionGuard(py_trees.decorators.EternalGuard):
    """EternalGuard whose condition is a behaviour subtree, ticked before each child tick.

    The condition counts as passed unless it returns FAILURE. It is listed first in
    ``children`` so that setup, display and visitors see it; ``decorated`` is the child.
    """

    def __init__(self, name: str, child: Behaviour, condition: Behaviour) -> None:
        self.guard = condition
        super().__init__(name=name, child=child, condition=self._check)
        condition.parent = self
        self.children.insert(0, condition)

    def _check(self) -> bool:
        for _ in self.guard.tick():
            pass
        return self.guard.status != Status.FAILURE

    def tick(self) -> Iterator[Behaviour]:
        """Tick the condition, then (if it passed) the child."""
        yield from super().tick()

    def stop(self, new_status: Status) -> None:
        """Stop the child as py_trees does, and the condition if it is still running."""
        if self.guard.status == Status.RUNNING:
            self.guard.stop(Status.INVALID)
        super().stop(new_status)


def _retry(name: str, child: Behaviour, p: RetryParams) -> Behaviour:
    return py_trees.decorators.Retry(name=name, child=child, num_failures=p.num_failures)


def _repeat(name: str, child: Behaviour, p: RepeatParams) -> Behaviour:
    return py_trees.decorators.Repeat(name=name, child=child, num_success=p.num_success)


def _timeout(name: str, child: Behaviour, p: TimeoutParams) -> Behaviour:
    return SimTimeout(name=name, child=child, duration=p.duration)


def _one_shot(name: str, child: Behaviour, p: OneShotParams) -> Behaviour:
    return py_trees.decorators.OneShot(
        name=name, child=child, policy=OneShotPolicy[p.policy.upper()]
    )


def _plain(cls: type) -> Callable[[str, Behaviour, Any], Behaviour]:
    def make(name: str, child: Behaviour, _p: Any) -> Behaviour:
        return cls(name=name, child=child)

    return make


@dataclass(frozen=True)
class DecoratorInfo:
    """One decorator YAML can name."""

    name: str
    """The YAML ``type``."""
    factory: Callable[[str, Behaviour, Any], Behaviour]
    """(name, child, params) → the py_trees decorator (ConditionGuard is built apart)."""
    xml_tag: str
    """Its tag in py_trees' XML format."""
    Params: type = NoParams
    ported: type | None = None
    """The PortsMixin class when the decorator has ports (SimTimeout), else None."""

    def xml_attrs(self, params: Any) -> dict[str, str]:
        """Constructor attributes in py_trees' XML format."""
        if isinstance(params, RetryParams):
            return {"num_failures": str(params.num_failures)}
        if isinstance(params, RepeatParams):
            return {"num_success": str(params.num_success)}
        if isinstance(params, TimeoutParams):
            return {"duration": repr(params.duration)}
        if isinstance(params, OneShotParams):
            return {"policy": params.policy.upper()}
        return {}


_D = py_trees.decorators
DECORATORS: dict[str, DecoratorInfo] = {
    d.name: d
    for d in (
        DecoratorInfo("retry", _retry, "Retry", RetryParams),
        DecoratorInfo("repeat", _repeat, "Repeat", RepeatParams),
        DecoratorInfo("timeout", _timeout, "Timeout", TimeoutParams, ported=SimTimeout),
        DecoratorInfo("one_shot", _one_shot, "OneShot", OneShotParams),
        DecoratorInfo("eternal_guard", _plain(_D.PassThrough), "Sequence"),
        DecoratorInfo("inverter", _plain(_D.Inverter), "Inverter"),
        DecoratorInfo("pass_through", _plain(_D.PassThrough), "PassThrough"),
        DecoratorInfo("count", _plain(_D.Count), "Count"),
        DecoratorInfo("success_is_failure", _plain(_D.SuccessIsFailure), "SuccessIsFailure"),
        DecoratorInfo("failure_is_success", _plain(_D.FailureIsSuccess), "FailureIsSuccess"),
        DecoratorInfo("running_is_failure", _plain(_D.RunningIsFailure), "RunningIsFailure"),
        DecoratorInfo("running_is_success", _plain(_D.RunningIsSuccess), "RunningIsSuccess"),
        DecoratorInfo("failure_is_running", _plain(_D.FailureIsRunning), "FailureIsRunning"),
        DecoratorInfo("success_is_running", _plain(_D.SuccessIsRunning), "SuccessIsRunning"),
    )
}
"""Every decorator YAML can name, by ``type``."""
