"""NextSwingLeg: pick the next leg of the crawl gait sequence.

XML: `<NextSwingLeg gait="forward" leg="{swing_leg}"/>`
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status

from bt_probe.bt.ports import Port, PortedBehaviour
from bt_probe.walk import blackboard_schema as bb


class NextSwingLeg(PortedBehaviour):
    """Writes the next leg of the gait sequence to `leg` and succeeds in one tick.

    Lifecycle: `update` reads the step counter, writes the leg, advances the counter.
    """

    PORTS = (
        Port(
            "gait",
            "input",
            str,
            "",
            "gait sequence: forward, backward, or empty for the walk's configured one",
            choices=("", "forward", "backward"),
        ),
        Port("leg", "output", str, description="the leg that moves next"),
    )
    READS = (bb.FOOTHOLDS,)
    WRITES = (bb.GAIT_STEP,)

    def setup(self, **kwargs: Any) -> None:
        self.robot = self.need_robot(kwargs)

    def update(self) -> Status:
        direction = self.port("gait") or self.blackboard.get(bb.FOOTHOLDS).direction
        sequence = self.robot.desc.gait.sequence(direction)
        step = self.blackboard.get(bb.GAIT_STEP)
        self.set_port("leg", sequence[step % len(sequence)])
        self.blackboard.set(bb.GAIT_STEP, step + 1, overwrite=True)
        return Status.SUCCESS
