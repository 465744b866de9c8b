"""IsProbeLeg: a condition, true for a leg that probes before it steps.

XML: `<IsProbeLeg leg="{swing_leg}"/>`
"""

from __future__ import annotations

from py_trees.common import Status

from bt_probe.bt.ports import Port, PortedBehaviour
from bt_probe.walk import blackboard_schema as bb


class IsProbeLeg(PortedBehaviour):
    """SUCCESS when `leg` is one of the walk's probe legs (the front legs by default, every
    leg in a probe-all-legs walk), FAILURE otherwise. Never RUNNING."""

    PORTS = (
        Port("leg", "input", str, description="the leg to ask about"),
        Port(
            "legs",
            "input",
            str,
            "configured",
            "which legs probe: the robot's configured probe legs, or all legs",
            choices=("configured", "all"),
        ),
    )
    KIND = "Condition"
    READS = (bb.PROBE_LEGS,)

    def update(self) -> Status:
        if self.port("legs") == "all":
            return Status.SUCCESS
        legs = self.blackboard.get(bb.PROBE_LEGS)
        return Status.SUCCESS if self.port("leg") in legs else Status.FAILURE
