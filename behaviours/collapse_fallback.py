"""CollapseFallback: after a probe found a collapse, put the leg back and stand again.

XML: `<CollapseFallback leg="{swing_leg}"/>`
"""

from __future__ import annotations

from py_trees.common import Status

from bt_probe.bt.ports import Port

from .base import Task, WalkBehaviour


class CollapseFallback(WalkBehaviour):
    """Return the probing foot to the spot it stood on before the probe (Sec. VI-B), then
    re-pose the CoM to the centroid of the full support polygon.

    RUNNING while moving; SUCCESS when the robot stands stable on all its legs again;
    FAILURE if it does not (margin not positive).
    """

    PORTS = (Port("leg", "input", str, description="the leg whose probe collapsed"),)

    def run(self) -> Task:
        w, leg = self.walker, self.port("leg")
        yield from w.return_foot(w.robot.index(leg), leg)
        return Status.SUCCESS if w.margin() > 0.0 else Status.FAILURE
