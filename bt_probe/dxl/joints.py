"""The hook between the emulated bus and a joint model behind it (physics mode).

The bus hands a `Joints` model every servo's goal once per goal-position sync/bulk write
(`JointGoal`s) and reads present values back; `bt_probe.dxl.physics_link` is the model that
puts a simulated robot there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class JointGoal:
    """What one servo asks of its joint for the next period.

    position: target (raw counts); speed: the profile's speed limit (counts/s, 0: none);
    torque: whether the motor holds (False: the joint goes limp).
    """

    position: int
    speed: float
    torque: bool


class Joints(Protocol):
    """An external joint model behind the servos; it owns the clock the servos report."""

    @property
    def time(self) -> float:
        """Simulated time (s) since the model started."""
        ...

    def apply_goals(self, goals: dict[int, JointGoal]) -> None:
        """Take the goals as joint targets and advance one control period."""
        ...

    def present(self, servo_id: int) -> tuple[float, float, float]:
        """(position in raw counts, speed in counts/s, current in mA) of a servo's joint now."""
        ...
