"""The one vocabulary of failure: SPEC "Error codes", typed planning errors, and input errors.

What it is: the :class:`ErrorCode` enum that recovery branches read from the blackboard and
summary.json records as ``reason``; the exceptions planners and plugins raise; and
:class:`InputError`, the bad-input error that names file, line and key and makes the CLI
exit 2. What it is not: error *handling* (the runner contains plugin exceptions, the CLI
prints input errors).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class ErrorCode(str, Enum):
    """SPEC "Error codes"; the string value is what the blackboard and summary.json hold."""

    NO_PATH = "no_path"
    START_OCCUPIED = "start_occupied"
    GOAL_OCCUPIED = "goal_occupied"
    NO_PERSON_FOUND = "no_person_found"
    PERSON_REFUSED = "person_refused"
    PERSON_DONT_KNOW = "person_dont_know"
    PERSON_WALKED_AWAY = "person_walked_away"
    PERSON_IGNORED = "person_ignored"
    ROUTE_CONFLICT = "route_conflict"
    ROUTE_EXHAUSTED = "route_exhausted"
    DEAD_END = "dead_end"
    LOST_PERSON = "lost_person"
    STUCK = "stuck"
    TIME_LIMIT = "time_limit"
    PLUGIN_ERROR = "plugin_error"
    TREE_FAILURE = "tree_failure"  # the root failed with no code
    TIMEOUT = "timeout"  # a sweep's per-episode wall-clock limit
    WRONG_PLACE = "wrong_place"  # the tree reported the goal, the truth says otherwise
    GOAL_REACHED = "goal_reached"

    def __str__(self) -> str:
        return self.value


class StageError(Exception):
    """A documented failure of a stage; ``code`` says which (an :class:`ErrorCode`)."""

    code: ErrorCode = ErrorCode.PLUGIN_ERROR


class PlanningError(StageError):
    """Base of the planner failures a recovery branch can react to."""

    code = ErrorCode.NO_PATH


class NoPathFound(PlanningError):
    """No collision-free path joins start and goal on the given grid."""

    code = ErrorCode.NO_PATH


class StartOccupied(PlanningError):
    """The start cell is occupied (after inflation by the robot radius)."""

    code = ErrorCode.START_OCCUPIED


class GoalOccupied(PlanningError):
    """The goal cell is occupied (after inflation by the robot radius)."""

    code = ErrorCode.GOAL_OCCUPIED


@dataclass
class InputError(Exception):
    """Bad input from a user file or the command line (CLI exit status 2).

    ``file`` and ``line`` (1-based) locate the mistake; ``where`` is the key path or node path
    (``areas[3].polygon``, ``/Mission/Ask``); ``hint`` a "did you mean" where one fits.
    """

    message: str
    file: str | None = None
    line: int | None = None
    where: str | None = None
    hint: str | None = None

    def __post_init__(self) -> None:
        super().__init__(str(self))

    def __str__(self) -> str:
        loc = ""
        if self.file:
            loc = self.file + (f":{self.line}" if self.line else "") + ": "
        at = f"{self.where}: " if self.where else ""
        tail = f" (did you mean {self.hint!r}?)" if self.hint else ""
        return f"{loc}{at}{self.message}{tail}"


class InputErrors(Exception):
    """Several :class:`InputError` found in one pass (``ace-bt validate`` reports them all)."""

    def __init__(self, errors: list[InputError]) -> None:
        self.errors = list(errors)
        super().__init__("\n".join(str(e) for e in self.errors))
