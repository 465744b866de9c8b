"""The contract between the walk and a robot: what every backend provides.

Behaviours never see a backend. They command the `Robot` facade in task space; the facade
solves IK and hands joint targets to the backend once per control period, then reads joint
positions and torques back. Only simulated backends can also report ground truth (falls,
collapses), which the runner uses for the outcome and never feeds to the controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from bt_probe.errors import RunError
from bt_probe.model.pose import Pose

if TYPE_CHECKING:
    from bt_probe.model.robot_description import RobotDescription


@dataclass
class Sensing:
    """One reading of the robot: time (s), joint positions (rad) and torques (N·m) per leg."""

    time: float
    q: list[np.ndarray]
    tau: list[np.ndarray]


@dataclass(frozen=True)
class CollapseEvent:
    """A collapsible patch gave way: when, which region, under which leg, at what load."""

    time: float
    region: int
    leg: str
    load: float
    probing: bool


@dataclass
class Truth:
    """What only a simulator knows: used for outcomes and checks, never by the controller."""

    body: Pose
    fell: str | None = None
    collapses: list[CollapseEvent] = field(default_factory=list)
    foot_loads: np.ndarray | None = None


class BackendFault(RunError):  # noqa: N818 - a fault of the robot, named in the issue
    """The robot stopped being safe to drive: a servo fault, a lost port, a missing servo.

    Raised by a hardware backend from `start` or `step`; the runner then calls `safe_stop`,
    ends the run with outcome "fault" and keeps the record. Its text is one line naming the
    servo, e.g. "servo 23 (ML femur): hardware error: overload" (or "servo bus: ..." for a
    fault of the bus itself), so a person can go straight to the joint.

    Attributes:
        fault: what went wrong, without the servo prefix.
        servo_id: the servo's bus ID, None for a fault of the whole bus.
        leg: the servo's leg name (None when unknown).
        joint: the servo's joint name (None when unknown).
        time: the backend clock (s) when the fault was found, None before the clock started.
        cycle: the bus cycle (0-based count of `step` calls) that found it, None at start-up.
    """

    def __init__(
        self,
        fault: str,
        servo_id: int | None = None,
        leg: str | None = None,
        joint: str | None = None,
        time: float | None = None,
        cycle: int | None = None,
    ) -> None:
        self.fault = fault
        self.servo_id = servo_id
        self.leg = leg
        self.joint = joint
        self.time = time
        self.cycle = cycle
        super().__init__(self.__str__())

    def __str__(self) -> str:
        if self.servo_id is None:
            return f"servo bus: {self.fault}"
        where = " ".join(x for x in (self.leg, self.joint) if x)
        label = f"servo {self.servo_id} ({where})" if where else f"servo {self.servo_id}"
        return f"{label}: {self.fault}"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields, for a run's record."""
        return {
            "servo_id": self.servo_id,
            "leg": self.leg,
            "joint": self.joint,
            "fault": self.fault,
            "time_s": None if self.time is None else round(self.time, 4),
            "cycle": self.cycle,
        }


class Backend(Protocol):
    """Where ticks meet a robot: kinematic, pybullet or servo."""

    name: str
    #: Whether sensed joint torques include holding up the legs' own links (physical
    #: backends: the Robot then subtracts the gravity torques before estimating foot forces).
    link_weights: bool

    @property
    def time(self) -> float:
        """The backend's clock (s): simulated time, or time since start on hardware."""
        ...

    def start(self, robot: RobotDescription, body: Pose, q: list[np.ndarray]) -> None:
        """Place (simulation) or bring up (hardware) the robot standing at `body` with `q`."""
        ...

    def command(self, q: list[np.ndarray], body: Pose) -> None:
        """Joint targets for the next period; `body` is the intended body pose (a hint that
        only the ideal kinematic robot follows exactly)."""
        ...

    def step(self) -> None:
        """Advance one control period (sim: physics steps; servo: one bus cycle)."""
        ...

    def sense(self) -> Sensing:
        """The latest joint positions and torques."""
        ...

    def truth(self) -> Truth | None:
        """Ground truth where the backend has one (simulators), else None."""
        ...

    def safe_stop(self) -> None:
        """Leave the robot safe: hold the present pose, then relax where that applies."""
        ...

    def close(self) -> None:
        """Release every resource (ports, physics clients)."""
        ...
