"""The built-in behaviours, registered through the ``behaviours`` entry point like any plugin.

What it is: the ``ace_behaviours`` hook implementation collecting the classes listed by the
modules of this package (``generic``: blackboard and timing utilities; ``navigation``: course
following and navigation conditions; ``safety``: the mission's safety guard; ``passing``:
"excuse me" to a person in the way on a narrow sidewalk). What it is not:
the tree machinery (:mod:`ace_bt.tree`) or the runner.
"""

from __future__ import annotations

from ace_bt import hookimpl
from ace_bt.behaviours import dialogue, generic, mission, navigation, passing, safety


@hookimpl
def ace_behaviours() -> list[type]:
    """Every built-in behaviour class."""
    return [
        *generic.BEHAVIOURS,
        *navigation.BEHAVIOURS,
        *safety.BEHAVIOURS,
        *mission.BEHAVIOURS,
        *dialogue.BEHAVIOURS,
        *passing.BEHAVIOURS,
    ]
