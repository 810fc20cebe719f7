"""Navigation behaviours: following the course (``ace-bt run --course``) and navigation
conditions.

What it is: :class:`FollowCourse`, which reads the course (``/course``, map frame) and the
pose estimate, hands navigation one waypoint at a time on ``/nav/goal`` (switching to the next
when the robot is within ``lookahead`` of the current one), and succeeds with
``/done = "goal_reached"`` within ``tolerance`` of the last waypoint; :class:`NavReached`, a
condition on ``/nav/status``. What it is not: navigation itself (the runner plans and avoids
obstacles for whatever goal is on the blackboard).

Failure: FollowCourse fails when navigation reports ``plugin_error`` (a stage it needs
broke); other navigation errors are left to the runner's retries (and the stuck detector),
except ``goal_occupied`` on an intermediate waypoint, which skips that waypoint.

:class:`PersonGuard` is the course tree's safety guard: ``/stop`` while a tracked person is
within stopping distance ahead (a give-way that times out), except the person on
``/mission/engaged_track`` (the one ``excuse_me`` is passing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import py_trees
from py_trees.common import Status

from ace_bt.errors import ErrorCode
from ace_bt.geometry import Pose2D
from ace_bt.messages import NavGoal, NavState, NavStatus, Track
from ace_bt.tree.behaviour import AceBehaviour, PortInformation


@dataclass(frozen=True)
class FollowCourseParams:
    """Parameters of :class:`FollowCourse`."""

    lookahead: float = 3.0
    """Switch to the next waypoint within this distance of the current one (m)."""
    tolerance: float = 0.5
    """Success within this distance of the last waypoint (m)."""


class FollowCourse(AceBehaviour):
    """Drive the course waypoint by waypoint; SUCCESS (and ``/done``) at its end."""

    NAME = "follow_course"
    Params = FollowCourseParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "course": PortInformation(tuple, description="waypoints, map frame"),
        "pose": PortInformation(Pose2D, description="pose estimate"),
        "nav_status": PortInformation(NavStatus, required=False, description="navigation"),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "goal": PortInformation(NavGoal, description="the waypoint navigation should reach"),
        "done": PortInformation(str, description="goal_reached at the end of the course"),
    }
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {
        "course": "/course",
        "pose": "/pose",
        "nav_status": "/nav/status",
        "goal": "/nav/goal",
        "done": "/done",
    }

    def initialise(self) -> None:
        """Start from the first waypoint; the course is an instruction read once."""
        self.index = 0
        self._goal: NavGoal | None = None
        try:
            self._course = self.get_input("course")
        except py_trees.ports.NoDataAvailable:
            self._course = None

    def update(self) -> Status:
        """Advance along the course; never blocks."""
        course = self._course
        try:
            pose = self.get_input("pose")
        except py_trees.ports.NoDataAvailable:
            self.feedback_message = "no pose yet"
            return Status.FAILURE
        if not course:
            self.feedback_message = "no course (run with --course on a world that has one)"
            return Status.FAILURE
        last = len(course) - 1
        status = self._nav_status()
        if status is not None and status.state is NavState.FAILED:
            if status.error == ErrorCode.PLUGIN_ERROR.value:
                self.feedback_message = "navigation failed: plugin_error"
                return Status.FAILURE
            if status.error == ErrorCode.GOAL_OCCUPIED.value and self.index < last:
                self.index += 1
        while self.index < last and self._dist(pose, course[self.index]) <= self.params.lookahead:
            self.index += 1
        if self.index == last and self._dist(pose, course[last]) <= self.params.tolerance:
            self._set_output("done", ErrorCode.GOAL_REACHED.value)
            self.feedback_message = "end of course"
            return Status.SUCCESS
        x, y = course[self.index]
        tol = self.params.tolerance if self.index == last else min(self.params.lookahead, 1.0)
        # a course is an instruction: it may cross the carriageway (SPEC "The mission tree")
        goal = NavGoal(float(x), float(y), tolerance=tol, allow_carriageway=True)
        if goal != self._goal:
            self._set_output("goal", goal)
            self._goal = goal
        self.feedback_message = f"waypoint {self.index + 1}/{last + 1}"
        return Status.RUNNING

    def _nav_status(self) -> NavStatus | None:
        try:
            return self.get_input("nav_status")
        except (py_trees.ports.NoDataAvailable, KeyError):
            return None

    @staticmethod
    def _dist(pose: Pose2D, point: tuple[float, float]) -> float:
        return math.hypot(pose.x - point[0], pose.y - point[1])


@dataclass(frozen=True)
class PersonGuardParams:
    """Parameters of :class:`PersonGuard`."""

    distance: float = 1.8
    """Hold still while a tracked person's centre is this close (m): contact (0.65 m) plus
    the stopping distance from full speed (1 m) plus a margin."""
    fov_deg: float = 50.0
    """... and within this bearing of the robot's heading (either side, degrees)."""
    max_wait_s: float = 8.0
    """Give way at most this long per encounter (a person standing on the path does not
    hold the robot for ever; navigation then plans around what the map shows)."""
    rearm_s: float = 1.0
    """An encounter ends once nobody has been close ahead for this long (s): a track whose
    noisy distance flickers across ``distance`` does not restart the wait."""


class PersonGuard(AceBehaviour):
    """Safety guard: writes ``/stop`` True while a tracked person is close ahead. Always
    RUNNING (run it beside the task in a parallel)."""

    NAME = "person_guard"
    Params = PersonGuardParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "tracks": PortInformation(tuple, description="tracked people, map frame"),
        "pose": PortInformation(Pose2D, description="pose estimate"),
        "time": PortInformation(float, description="simulated time"),
        "engaged": PortInformation(
            object, required=False, description="track id of a person excepted (excuse_me)"
        ),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "stop": PortInformation(bool, description="hold the robot still"),
    }
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {
        "tracks": "/tracks",
        "pose": "/pose",
        "time": "/time",
        "engaged": "/mission/engaged_track",
        "stop": "/stop",
    }

    def initialise(self) -> None:
        """No encounter yet."""
        self._since: float | None = None
        self._clear_since: float | None = None
        self._stopped = False

    def update(self) -> Status:
        """Decide ``/stop`` for this tick."""
        try:
            tracks = self.get_input("tracks")
            close = False
            if tracks:  # the usual case costs one port read
                pose = self.get_input("pose")
                engaged = self.read("engaged")
                close = any(self._ahead(pose, tr) for tr in tracks if tr.id != engaged)
            t = self.get_input("time") if close or self._since is not None else 0.0
        except py_trees.ports.NoDataAvailable:
            return Status.RUNNING
        if close:
            self._clear_since = None
            if self._since is None:
                self._since = t
        elif self._since is not None:
            self._clear_since = t if self._clear_since is None else self._clear_since
            if t - self._clear_since >= self.params.rearm_s:
                self._since = self._clear_since = None
        since = t if self._since is None else self._since  # (0.0 is a time, not "none")
        stop = close and t - since < self.params.max_wait_s
        if stop != self._stopped:
            self._set_output("stop", stop)
            self._stopped = stop
        self.feedback_message = "person ahead: holding" if stop else "clear"
        return Status.RUNNING

    def _ahead(self, pose: Pose2D, track: Track) -> bool:
        dx, dy = track.x - pose.x, track.y - pose.y
        if math.hypot(dx, dy) > self.params.distance:
            return False
        bearing = math.atan2(dy, dx) - pose.theta
        bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
        return abs(bearing) <= math.radians(self.params.fov_deg)


class NavReached(AceBehaviour):
    """Condition: SUCCESS when navigation reports the current goal reached."""

    NAME = "nav_reached"
    IS_CONDITION = True
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "nav_status": PortInformation(NavStatus, description="navigation"),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {}
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {"nav_status": "/nav/status"}

    def update(self) -> Status:
        """SUCCESS if REACHED, else FAILURE."""
        try:
            status = self.get_input("nav_status")
        except py_trees.ports.NoDataAvailable:
            return Status.FAILURE
        return Status.SUCCESS if status.state is NavState.REACHED else Status.FAILURE


BEHAVIOURS: list[type] = [FollowCourse, PersonGuard, NavReached]
"""Collected by :mod:`ace_bt.behaviours`."""
