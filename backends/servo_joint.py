"""One servo as a joint of the robot: its bus ID, its place in the robot and its units.

The robot description gives each joint `servo_id`, `direction`, `zero` and `kt`; this is the
one place they turn raw servo units into SI and back:

    raw = zero + direction * q * 4096 / (2π)        (position counts <-> joint angle, rad)
    tau = direction * kt * current * 3.36e-3        (Present Current units -> N·m)

The calibration of the force estimate (`torque_gain`, `torque_offset`) is the Robot's, on top.
"""

from __future__ import annotations

from dataclasses import dataclass

from bt_probe.dxl.units import COUNTS_PER_RAD, CURRENT_UNIT_A
from bt_probe.model.robot_description import JointSpec, RobotDescription


@dataclass(frozen=True)
class ServoJoint:
    """One joint as the bus sees it: its servo, where it sits in the robot, its calibration."""

    servo_id: int
    leg: str
    joint: str
    leg_index: int
    joint_index: int
    spec: JointSpec

    def raw(self, q: float) -> int:
        """Goal position (counts) for joint angle `q` (rad)."""
        return round(self.spec.zero + self.spec.direction * q * COUNTS_PER_RAD)

    def angle(self, raw: int) -> float:
        """Joint angle (rad) at position `raw` (counts)."""
        return self.spec.direction * (raw - self.spec.zero) / COUNTS_PER_RAD

    def torque(self, current: int) -> float:
        """Joint torque (N·m) from Present Current (signed raw units)."""
        return self.spec.direction * self.spec.kt * current * CURRENT_UNIT_A

    @property
    def raw_limits(self) -> tuple[int, int]:
        """The joint limits in counts, low first."""
        a, b = self.raw(self.spec.lower), self.raw(self.spec.upper)
        return min(a, b), max(a, b)


def servo_joints(robot: RobotDescription) -> list[ServoJoint]:
    """Every joint of `robot` as a ServoJoint, leg by leg, proximal first (the bus order)."""
    return [
        ServoJoint(j.servo_id, leg.name, j.name, li, ji, j)
        for li, leg in enumerate(robot.legs)
        for ji, j in enumerate(leg.joints)
    ]
