"""GoalReached: a condition, true once the body has passed the testbed's goal line.

XML: `<GoalReached/>`
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status

from bt_probe.bt.ports import PortedBehaviour
from bt_probe.walk import blackboard_schema as bb


class GoalReached(PortedBehaviour):
    """SUCCESS when the body origin is at or past `goal_x` along the walk's heading."""

    KIND = "Condition"
    READS = (bb.GOAL_X, bb.FOOTHOLDS)

    def setup(self, **kwargs: Any) -> None:
        self.robot = self.need_robot(kwargs)

    def update(self) -> Status:
        along = self.blackboard.get(bb.FOOTHOLDS).along(self.robot.body.xy)
        return Status.SUCCESS if along >= self.blackboard.get(bb.GOAL_X) else Status.FAILURE
