"""Mission logic that is not a stage (SPEC "The mission tree").

What it is: the route graph of ALGORITHMS §6 (:mod:`ace_bt.mission.route_graph`), the matching
of anonymous intersection detections to its nodes (:mod:`ace_bt.mission.matching`), the
mass-spring relaxation of its driven part (:mod:`ace_bt.mission.relax`) and its picture,
route_graph.png (:mod:`ace_bt.mission.draw`). What it is not: the behaviours that use them
(:mod:`ace_bt.behaviours`), the dialogue with pedestrians, or the runner that logs the graph's
``route`` events.
"""

from __future__ import annotations

from ace_bt.mission.matching import IntersectionMatcher, MatchParams, MatchResult
from ace_bt.mission.relax import Relaxed, RelaxParams, relax
from ace_bt.mission.route_graph import (
    GOAL,
    START,
    Answer,
    AnswerResult,
    Conflict,
    ConflictKind,
    EdgeOdometry,
    RouteEdge,
    RouteGraph,
    RouteNode,
    RouteParams,
)

__all__ = [
    "GOAL",
    "START",
    "Answer",
    "AnswerResult",
    "Conflict",
    "ConflictKind",
    "EdgeOdometry",
    "IntersectionMatcher",
    "MatchParams",
    "MatchResult",
    "RelaxParams",
    "Relaxed",
    "RouteEdge",
    "RouteGraph",
    "RouteNode",
    "RouteParams",
    "relax",
]
