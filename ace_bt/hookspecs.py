"""Every hook of ace-bt, and every blackboard key with its type.

What it is: the pluggy hook specifications (grouped by stage under banner comments; each
says when it is called, what it gets and what it returns) and :data:`BLACKBOARD_KEYS`, the one
list of keys behaviours and the runner share. What it is not: the plugin manager
(:mod:`ace_bt.plugins`) or the stage protocols (:mod:`ace_bt.stages`).

Stage hooks *register* implementations: each returns :class:`ace_bt.stages.StagePlugin`
descriptors; an experiment then picks one per stage by name. The runner calls the chosen
stage objects through :class:`ace_bt.plugins.Stages`, never through ``pm.hook`` directly.
The module-level hooks (stages and behaviours: the robot's side) are the stage manager's;
:class:`ObserverSpecs` (the episode's event stream) are the observer manager's, apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pluggy

from ace_bt import PROJECT_NAME
from ace_bt.stages import StagePlugin

hookspec = pluggy.HookspecMarker(PROJECT_NAME)

# ============================================================================ slam ==


@hookspec
def ace_slam_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        The SLAM implementations this plugin provides (stage ``"slam"``): odometry and LMS200
        scans in, :class:`ace_bt.messages.PoseEstimate` (pose and g^b) out.
    """


# ================================================================== traversability ==


@hookspec
def ace_traversability_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Traversability implementations (stage ``"traversability"``): LMS400 clouds and the
        pose estimate in, classified points and the grid g^t out.
    """


# ========================================================================== fusion ==


@hookspec
def ace_fusion_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Grid-fusion implementations (stage ``"fusion"``): g^b and g^t in, g^f out.
    """


# ======================================================================== tracking ==


@hookspec
def ace_tracking_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Person-tracking implementations (stage ``"tracking"``): anonymous detections in,
        tracks with ids out.
    """


# ========================================================================= roadmap ==


@hookspec
def ace_roadmap_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Roadmap implementations (stage ``"roadmap"``): g^f in, a graph of maximum-clearance
        paths out.
    """


# ========================================================================= planner ==


@hookspec
def ace_planner_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Global planners (stage ``"planner"``): g^f, roadmap, start and goal in, waypoints out.
    """


# =========================================================================== local ==


@hookspec
def ace_local_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Local obstacle avoidance (stage ``"local"``): waypoints, scan and tracks in, (v, ω) out.
    """


# ===================================================================== exploration ==


@hookspec
def ace_exploration_plugins() -> Sequence[StagePlugin]:
    """Called once when the plugin manager is built.

    Returns:
        Exploration-goal generators (stage ``"exploration"``): maps in, rated goals out.
    """


# ====================================================================== behaviours ==


@hookspec
def ace_behaviours() -> Sequence[type]:
    """Called once when the plugin manager is built.

    Returns:
        Behaviour classes usable from tree YAML by their ``NAME``: subclasses of
        :class:`ace_bt.tree.behaviour.AceBehaviour`.
    """


# ======================================================================= observers ==


class ObserverSpecs:
    """The hooks of episode observers (SPEC "The information wall").

    They hand over what the robot must never see — the event stream carries the true pose,
    the simulator's events and the outcome — so they live on a plugin manager of their own
    (:func:`ace_bt.plugins.make_observer_manager`), loaded from the ``"ace_bt.observers"``
    entry-point group; the stage manager does not know them, and a plugin implementing both
    an observer hook and a stage or behaviour hook is rejected on either manager.
    """

    @hookspec
    def ace_episode_start(self, info: dict[str, Any]) -> None:
        """Called by the runner before the first step; ``info`` holds the world name, seed,
        chosen plugins and output folder. The return value is ignored."""

    @hookspec
    def ace_episode_event(self, event: dict[str, Any]) -> None:
        """Called for every event the runner writes to events.jsonl, after writing it
        (``tick`` events carry the true pose, ``sim`` events the simulator's)."""

    @hookspec
    def ace_episode_end(self, summary: dict[str, Any]) -> None:
        """Called once with the summary.json content after the episode ended."""


# ===================================================================== blackboard ==


@dataclass(frozen=True)
class BlackboardKey:
    """One key: its absolute name, the type of its value, who writes it, what it means."""

    name: str
    type: Any
    writer: str
    doc: str


def _key(name: str, type_: Any, writer: str, doc: str) -> BlackboardKey:
    return BlackboardKey(name, type_, writer, doc)


BLACKBOARD_KEYS: dict[str, BlackboardKey] = {
    k.name: k
    for k in (
        # -- written by the runner before each tick (the robot's percepts) ------------
        _key("/time", float, "runner", "Simulated time of this tick (s)."),
        _key("/pose", "Pose2D", "runner", "SLAM pose estimate, map frame."),
        _key("/velocity", "tuple[float, float]", "runner", "Measured (v, ω) from odometry."),
        _key("/grid", "FusedGrid", "runner", "Fused grid g^f (with its changed window)."),
        _key("/roadmap", "Roadmap | None", "runner", "Current roadmap, if a roadmap stage runs."),
        _key(
            "/carriageway",
            "CarriagewayMap | None",
            "runner",
            "The carriageway as the robot perceives it (ground a curb step below the sidewalk, "
            "ramps excluded; ace_bt.runner.carriageway), a layer of its own: navigation keeps "
            "out of it unless NavGoal.allow_carriageway.",
        ),
        _key("/tracks", "tuple[Track, ...]", "runner", "Tracked people, map frame."),
        _key(
            "/intersection",
            "IntersectionDetection | None",
            "runner",
            "Newest intersection detection (robot frame at its stamp), None if none yet.",
        ),
        _key("/place", "PlaceRecognition | None", "runner", "Newest goal-place recognition."),
        _key(
            "/hri/replies",
            "tuple[HriReply, ...]",
            "runner",
            "This tick's HRI replies, oldest first (empty when none arrived); each names the "
            "utterance it answers in in_reply_to.",
        ),
        _key(
            "/hri/reply",
            "HriReply | None",
            "runner",
            "The newest HRI reply so far; it stays until a newer one arrives (match it by "
            "in_reply_to; /hri/replies has every reply of the tick, none hidden by another).",
        ),
        _key("/nav/status", "NavStatus", "runner", "Navigation state for the current goal."),
        _key("/path", "Path | None", "runner", "The waypoints navigation is following."),
        _key(
            "/error",
            "str | None",
            "runner",
            "Newest stage error code (ErrorCode value) before this tick, else None.",
        ),
        _key(
            "/exploration/goals",
            "tuple[ExplorationGoal, ...]",
            "runner",
            "Rated exploration goals, if an exploration stage runs.",
        ),
        _key(
            "/course",
            "tuple[tuple[float, float], ...] | None",
            "runner",
            "With --course: the world's course in the map frame (an instruction).",
        ),
        _key("/goal_name", "str", "runner", "The name of the place the mission must reach."),
        # -- written by behaviours (the robot's intentions) -------------------------
        _key(
            "/nav/goal",
            "NavGoal | None",
            "behaviours",
            "Where navigation should go; None stops the robot.",
        ),
        _key(
            "/hri/say",
            "Utterance | None",
            "behaviours",
            "Something to say; the runner sends it on the HRI channel and clears it.",
        ),
        _key("/head_pan", "float", "behaviours", "Camera pan command (rad, robot frame)."),
        _key("/stop", "bool", "behaviours", "True holds the robot still (safety guard)."),
        _key(
            "/mission/engaged_track",
            "int | None",
            "behaviours",
            "Track id of the person being approached, addressed or leading, None when nobody "
            "is; the mission behaviours set it, and safety_guard lets that person come close.",
        ),
        _key(
            "/mission/error",
            "str | None",
            "behaviours",
            "The mission's newest error code (ErrorCode value: person_*, route_*, dead_end, "
            "lost_person, no_person_found; stuck when safety_guard gives up a hold) for "
            "recovery branches.",
        ),
        _key(
            "/done",
            "str | None",
            "behaviours",
            "Set to an ErrorCode value by a behaviour that ends the episode (e.g. "
            "goal_reached); the runner stops after the tick.",
        ),
        # -- the mission's own keys (ace_bt.behaviours.mission / dialogue) -----------
        _key(
            "/route",
            "RouteGraph",
            "behaviours",
            "The route graph (ALGORITHMS §6), created by update_route on the first tick and "
            "changed in place by the mission's behaviours.",
        ),
        _key(
            "/mission/state",
            "MissionMemory",
            "behaviours",
            "What the mission remembers between ticks (ace_bt.mission.memory): people asked, "
            "the leader, the recognised place, the crossing's start; written by update_route.",
        ),
        _key(
            "/mission/events",
            "MissionEvents",
            "behaviours",
            "Events the mission's behaviours log (route changes, approaches); the runner "
            "drains them into events.jsonl after every tick.",
        ),
        _key(
            "/mission/leader",
            "int | None",
            "behaviours",
            "Track id of the person leading the robot across a street, None when nobody is "
            "(the runner's stuck detector does not count that time).",
        ),
    )
}
"""Every blackboard key, by absolute name."""
