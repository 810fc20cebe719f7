"""The velocity a local controller plans its next command from.

What it is: :func:`planned_from`, shared by dynamic_window and pure_pursuit. The odometry's
speeds carry SPEC's per-step noise (about 0.05 m/s and 0.05 rad/s at 20 Hz), as large as one
step's acceleration limit; a controller that steps from the measured value each step turns
that noise into a random walk of its command. So the last command stands for the current
velocity while the measurement agrees with it, and the measurement is used when it does not
(the robot was blocked, or pushed). What it is not: a velocity estimator or filter.
"""

from __future__ import annotations

from ace_bt.robot import RobotSpec


def planned_from(
    measured: tuple[float, float],
    last: tuple[float, float] | None,
    robot: RobotSpec,
    tolerance: float,
) -> tuple[float, float]:
    """``last`` while ``measured`` lies within ``tolerance`` of it (m/s, and twice that in
    rad/s for the turn rate), else ``measured``; clipped to the robot's limits."""
    v = min(max(measured[0], -robot.v_max), robot.v_max)
    w = min(max(measured[1], -robot.omega_max), robot.omega_max)
    if last is not None and abs(v - last[0]) <= tolerance and abs(w - last[1]) <= 2 * tolerance:
        return last
    return v, w
