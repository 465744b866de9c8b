"""StopOnSecondCollapse: the alternative foothold collapsed too, so the walk stops safely.

XML: `<StopOnSecondCollapse leg="{swing_leg}"/>`
"""

from __future__ import annotations

from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.walk import blackboard_schema as bb

from .base import Task, WalkBehaviour


class StopOnSecondCollapse(WalkBehaviour):
    """Put the probing foot back where it stood, centre the CoM on all legs, record the
    outcome `stopped`, and return FAILURE so that the walk ends (Sec. VI-C).

    RUNNING while moving; then always FAILURE: stopping is the walk failing safely.
    """

    PORTS = (Port("leg", "input", str, description="the leg whose two footholds collapsed"),)
    WRITES = (bb.OUTCOME,)

    def run(self) -> Task:
        w, leg = self.walker, self.port("leg")
        yield from w.return_foot(w.robot.index(leg), leg)
        self.blackboard.set(bb.OUTCOME, "stopped", overwrite=True)
        self.feedback_message = f"{leg}: primary and alternative footholds collapsed; stopped"
        return Status.FAILURE
