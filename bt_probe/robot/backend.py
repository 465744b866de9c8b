"""The contract between the walk and a robot: what every backend provides, and may provide.

Behaviours never see a backend. They command the `Robot` facade in task space; the facade
solves IK and hands joint targets to the backend once per control period, then reads joint
positions and torques back (`Backend`). Beyond that, a backend may have capabilities, each
an optional protocol it declares in `CAPABILITIES`:

- `ground_truth` (`GroundTruth`): what only a simulator knows (falls, collapses, true foot
  loads), which the runner uses for the outcome and never feeds to the controller;
- `snapshot` (`Snapshots`): save the whole simulation and go back to it (probe datasets);
- `region_material` (`RegionMaterials`): give a testbed region another material in place;
- `limp_joints` (`LimpJoints`): let joints go limp, as servos without torque do (the servo
  emulator's physics);
- `survey` (`Survey`): check the hardware without moving it (`bt-probe run --dry-run`).

A backend also says which settings it takes (`OPTIONS`, as `BackendOption`s); backends are
found by name in `bt_probe.robot.backend_table`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from bt_probe.errors import RunError
from bt_probe.model.pose import Pose

if TYPE_CHECKING:
    from bt_probe.model.materials import Material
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


class Capability(StrEnum):
    """An optional part of the backend protocol, declared in a backend's `CAPABILITIES`."""

    GROUND_TRUTH = "ground_truth"
    SNAPSHOT = "snapshot"
    REGION_MATERIAL = "region_material"
    LIMP_JOINTS = "limp_joints"
    SURVEY = "survey"


#: The methods each capability promises (checked when a backend is loaded).
CAPABILITY_METHODS: dict[Capability, tuple[str, ...]] = {
    Capability.GROUND_TRUTH: ("truth",),
    Capability.SNAPSHOT: ("snapshot", "restore"),
    Capability.REGION_MATERIAL: ("set_region_material",),
    Capability.LIMP_JOINTS: ("set_limp", "body_pose"),
    Capability.SURVEY: ("survey",),
}

_OPTION_TYPES = (str, int, float, bool)


@dataclass(frozen=True)
class BackendOption:
    """One setting a backend takes: `--NAME` on the command line (underscores as dashes).

    Attributes:
        name: the keyword the backend is built with, e.g. "port".
        type: str, int, float or bool (a bool is a flag: given means True).
        default: the value when not given (ignored when `required`).
        help: one line for `--help`, with the unit.
        required: the backend cannot be built without it.
        minimum: the smallest allowed value of a number.
    """

    name: str
    type: type
    default: Any = None
    help: str = ""
    required: bool = False
    minimum: float | None = None

    def __post_init__(self) -> None:
        if self.type not in _OPTION_TYPES:
            raise TypeError(f"backend option {self.name!r}: type must be str, int, float or bool")

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def check(self, value: Any, backend: str) -> Any:
        """`value` converted to the option's type; a one-line RunError when it cannot be."""
        try:
            if self.type is bool and isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(value)
                out: Any = value.lower() in ("true", "1", "yes")
            else:
                out = self.type(value)
        except (TypeError, ValueError):
            raise RunError(
                f"{self.flag} ({backend} backend): expected {self.type.__name__}, got {value!r}"
            ) from None
        if self.minimum is not None and out < self.minimum:
            raise RunError(f"{self.flag} ({backend} backend): must be at least {self.minimum:g}")
        return out


class Backend(Protocol):
    """Where ticks meet a robot: kinematic, pybullet, servo, or a plugin's."""

    name: str
    #: Whether sensed joint torques include holding up the legs' own links (physical
    #: backends: the Robot then subtracts the gravity torques before estimating foot forces).
    #: (Optional, not declared here: `exact_forces = True` says the torques carry no sensing
    #: noise, as a simulator's; without it the robot file's `control.force_noise` holds.)
    link_weights: bool
    #: The settings this backend takes (become command-line flags).
    OPTIONS: ClassVar[tuple[BackendOption, ...]]
    #: The optional parts of this protocol this backend has.
    CAPABILITIES: ClassVar[frozenset[Capability]]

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

    def safe_stop(self) -> None:
        """Leave the robot safe: hold the present pose, then relax where that applies."""
        ...

    def close(self) -> None:
        """Release every resource (ports, physics clients)."""
        ...


@runtime_checkable
class GroundTruth(Protocol):
    """`ground_truth`: what only a simulator knows, for outcomes and checks."""

    def truth(self) -> Truth: ...


@runtime_checkable
class Snapshots(Protocol):
    """`snapshot`: the whole simulation saved, to go back to (the same commands after a
    restore give the same results, whatever ran in between)."""

    def snapshot(self) -> Any: ...

    def restore(self, snap: Any) -> None: ...


@runtime_checkable
class RegionMaterials(Protocol):
    """`region_material`: region `index` of the testbed takes another material of its kind."""

    def set_region_material(self, index: int, material: Material) -> None: ...


@runtime_checkable
class LimpJoints(Protocol):
    """`limp_joints`: joints without torque follow the body, as unpowered servos do."""

    @property
    def period(self) -> float: ...

    def set_limp(self, limp: list[bool]) -> None: ...

    def body_pose(self) -> Pose: ...


@runtime_checkable
class Survey(Protocol):
    """`survey`: the hardware checked without moving it; a report with `ok` and `text()`."""

    def survey(self, robot: RobotDescription) -> Any: ...


def capabilities(backend: object) -> frozenset[Capability]:
    """What `backend` (an instance or a class) declares it can do."""
    return frozenset(Capability(c) for c in getattr(backend, "CAPABILITIES", ()))


def has(backend: object, capability: Capability) -> bool:
    return capability in capabilities(backend)


def ground_truth(backend: object) -> Truth | None:
    """The backend's ground truth now, or None when it has none (hardware)."""
    if has(backend, Capability.GROUND_TRUTH):
        return backend.truth()  # type: ignore[attr-defined]
    return None


#: Settings a backend is built with, by option name.
BackendOptions = Mapping[str, Any]

__all__ = [
    "CAPABILITY_METHODS",
    "Backend",
    "BackendFault",
    "BackendOption",
    "BackendOptions",
    "Capability",
    "CollapseEvent",
    "GroundTruth",
    "LimpJoints",
    "RegionMaterials",
    "Sensing",
    "Snapshots",
    "Survey",
    "Truth",
    "capabilities",
    "ground_truth",
    "has",
]
