"""Shared support of the tree tests: test-only behaviours, the data folder, a clean blackboard.

Not a test module (it holds no tests): the ``test_tree_*`` modules import from it. The
behaviours here are never registered as a plugin; they exercise parameters of several types,
ports with and without default keys, and scripted statuses. ``clean_blackboard`` is an autouse
fixture the modules import, so py_trees' global blackboard is empty around every test.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Literal

import py_trees
import pytest
from py_trees.common import Status

from ace_bt.behaviours.generic import BEHAVIOURS as GENERIC
from ace_bt.tree import AceBehaviour, PortInformation

DATA = Path(__file__).parent / "data" / "trees"


@pytest.fixture(autouse=True)
def clean_blackboard() -> Iterator[None]:
    """py_trees' blackboard is a global singleton: empty it around every test."""
    py_trees.blackboard.Blackboard.enable_activity_stream(False)
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def tick_statuses(tree: py_trees.trees.BehaviourTree, n: int) -> list[str]:
    """Tick ``n`` times; the root's status names."""
    out = []
    for _ in range(n):
        tree.tick()
        out.append(tree.root.status.name)
    return out


_STATUS = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}


@dataclass(frozen=True)
class ProduceParams:
    value: int = 1


class Produce(AceBehaviour):
    """Writes ``value`` to its ``out`` port."""

    NAME = "produce"
    Params = ProduceParams
    OUTPUT_PORTS: ClassVar = {"out": PortInformation(int)}

    def update(self) -> Status:
        self._set_output("out", self.params.value)
        return Status.SUCCESS


@dataclass(frozen=True)
class ConsumeParams:
    expect: int | None = None


class Consume(AceBehaviour):
    """Reads ``inp``, copies it to ``seen``; FAILURE when it differs from ``expect``."""

    NAME = "consume"
    Params = ConsumeParams
    INPUT_PORTS: ClassVar = {"inp": PortInformation(int)}
    OUTPUT_PORTS: ClassVar = {"seen": PortInformation(int)}

    def update(self) -> Status:
        value = self.get_input("inp")
        self._set_output("seen", value)
        ok = self.params.expect is None or value == self.params.expect
        return Status.SUCCESS if ok else Status.FAILURE


class Say(AceBehaviour):
    """Reads a string on ``text``."""

    NAME = "say"
    INPUT_PORTS: ClassVar = {"text": PortInformation(str)}

    def update(self) -> Status:
        return Status.SUCCESS if self.get_input("text") else Status.FAILURE


class NeedsRoute(AceBehaviour):
    """Reads ``/route`` by default (a key behaviours write, not the runner)."""

    NAME = "needs_route"
    INPUT_PORTS: ClassVar = {"route": PortInformation(object)}
    DEFAULT_KEYS: ClassVar = {"route": "/route"}


@dataclass(frozen=True)
class ScriptParams:
    statuses: tuple[Literal["success", "failure", "running"], ...] = ("success",)
    """Status of each tick; the last one repeats."""


class Script(AceBehaviour):
    """Returns scripted statuses and counts its ticks (``ticks`` and ``initialised``)."""

    NAME = "script"
    Params = ScriptParams

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.ticks = 0
        self.initialised = 0
        self.terminated: list[Status] = []

    def initialise(self) -> None:
        self.initialised += 1

    def update(self) -> Status:
        i = min(self.ticks, len(self.params.statuses) - 1)
        self.ticks += 1
        return _STATUS[self.params.statuses[i]]

    def terminate(self, new_status: Status) -> None:
        self.terminated.append(new_status)


@dataclass(frozen=True)
class DriveParams:
    speed: float
    count: int = 1
    label: str = "x"
    mode: Literal["a", "b"] = "a"


class Drive(AceBehaviour):
    """Only for parameter checks: one required float, several typed optionals."""

    NAME = "drive"
    Params = DriveParams


BEHAVIOURS: dict[str, type] = {
    b.NAME: b for b in (*GENERIC, Produce, Consume, Say, NeedsRoute, Script, Drive)
}
