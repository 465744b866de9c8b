"""CollapseFallback: after a probe found a collapse, put the leg back and stand again.

XML: `<CollapseFallback leg="{swing_leg}"/>`
"""

from __future__ import annotations

from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.walk.geometry import stability_margin

from .base import Task, WalkBehaviour


class CollapseFallback(WalkBehaviour):
    """Return the probing foot to the spot it stood on before the probe (Sec. VI-B), then
    re-pose the CoM to the centroid of the full support polygon.

    RUNNING while moving; SUCCESS when the robot stands stable on all its legs again;
    FAILURE if it does not (margin not positive).
    """

    PORTS = (Port("leg", "input", str, description="the leg whose probe collapsed"),)

    def run(self) -> Task:
        r = self._r()
        leg = self.port("leg")
        yield from self.return_foot(r.index(leg), leg)
        stable = stability_margin(r.body.xy, r.feet[self.support(), :2]) > 0.0
        return Status.SUCCESS if stable else Status.FAILURE
