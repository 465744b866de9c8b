"""NonProbeStep: the step of a leg that does not probe (Sec. III, Fig. 3 bottom).

XML: `<NonProbeStep leg="{swing_leg}"/>`
"""

from __future__ import annotations

from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.walk import blackboard_schema as bb

from .base import Task, WalkBehaviour


class NonProbeStep(WalkBehaviour):
    """Move the CoM to the support-polygon centroid (within the allowable region), then swing
    the leg to its follow-the-leader foothold.

    A follower leg steps onto the next foothold its leader tested, offset so feet never touch;
    a front leg in a walk without probing steps onto its primary foothold untested.
    RUNNING while moving; SUCCESS once the foot stands there; FAILURE when there is no
    foothold ahead or the robot cannot stand stably without the leg.
    """

    PORTS = (Port("leg", "input", str, description="the leg that steps"),)
    WRITES = (bb.FOOTHOLDS, bb.STEPS)

    def run(self) -> Task:
        from .manoeuvres import on_ground

        w, leg = self.walker, self.port("leg")
        i, ledger = w.robot.index(leg), self.ledger
        if ledger.is_leader(leg):
            target_xy = ledger.primary_target(leg, w.robot.feet_xy())
            foothold = None
        else:
            found = ledger.follower_target(leg)
            if found is None:
                self.feedback_message = f"{leg}: no foothold ahead to follow onto"
                return Status.FAILURE
            target_xy, foothold = found
        if (yield from w.step_to(i, on_ground(target_xy))) != Status.SUCCESS:
            self.feedback_message = f"{leg}: the other legs cannot hold the robot"
            return Status.FAILURE
        if foothold is None:
            foothold = ledger.record_untested(leg, target_xy).id
        ledger.move(leg, foothold, target_xy)
        self.count_step()
        return Status.SUCCESS
