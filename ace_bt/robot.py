"""The robot's fixed specification (SPEC "The simulated robot and world").

What it is: one frozen dataclass of physical limits shared by the simulator, the runner and
the plugins (planners inflate by ``radius``, local controllers respect the limits). What it
is not: the robot's state or its sensors (those are the simulator's).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotSpec:
    """Differential-drive robot limits."""

    radius: float = 0.4
    height: float = 1.5
    v_max: float = 1.0
    omega_max: float = 1.0
    acc_max: float = 0.5
    omega_acc_max: float = 1.0
    wheel_base: float = 0.5
    control_hz: float = 20.0

    @property
    def dt(self) -> float:
        """Control period in seconds."""
        return 1.0 / self.control_hz

    @property
    def stopping_distance(self) -> float:
        """Distance to stop from full speed at the acceleration limit, v²/(2a)."""
        return self.v_max**2 / (2.0 * self.acc_max)
