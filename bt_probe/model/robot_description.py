"""The robot description: legs, joints, masses, stance, gait and motion defaults from one TOML file.

Every number the walk uses about a robot lives in its description file (`data/robots/*.toml`),
none in code. `load_robot` validates the whole file and turns any mistake into one ConfigError
naming the file and the dotted key, so a typo never surfaces later as a wrong walk.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

from bt_probe.files import resources
from bt_probe.files.toml_check import Table, load_toml

AXES: tuple[str, ...] = ("yaw", "roll", "pitch")
"""Joint axis names: yaw about the current frame's z, roll about x, pitch about y."""

DIRECTIONS: tuple[str, ...] = ("forward", "backward")
STANCES: tuple[str, ...] = ("symmetric", "asymmetric")

_MASS_TOL = 1e-6

_TOP_KEYS = ("name", "mass", "gravity", "body", "control", "stance", "gait", "motion", "leg")
_CONTROL_KEYS = ("period", "force_noise")
_LEG_KEYS = ("name", "hip", "mount_yaw", "track_y", "probe", "reach", "joint")


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint and the link after it, with its servo and torque calibration.

    Attributes:
        name: joint name, unique within its leg.
        axis: "yaw", "roll" or "pitch" (z, x or y of the current frame).
        link: length (m) from this joint to the next joint (or the foot) along the joint x axis.
        offset: rad added to the joint angle in the kinematics.
        rest: nominal posture angle (rad): the IK start guess and null-space bias.
        lower: lower joint limit (rad).
        upper: upper joint limit (rad).
        effort: maximum torque (N·m).
        velocity: maximum speed (rad/s).
        mass: mass (kg) of the link after this joint.
        servo_id: bus ID of the servo, unique across the robot.
        direction: +1 or -1, the servo's sense relative to the joint's.
        zero: raw servo position count that means 0 rad.
        kt: current to torque constant (N·m/A).
        torque_gain: calibration gain, tau_true = torque_gain * tau_measured + torque_offset.
        torque_offset: calibration offset (N·m).
    """

    name: str
    axis: str
    link: float
    offset: float
    rest: float
    lower: float
    upper: float
    effort: float
    velocity: float
    mass: float
    servo_id: int
    direction: int
    zero: int
    kt: float
    torque_gain: float
    torque_offset: float


@dataclass(frozen=True)
class LegSpec:
    """One leg: where it is mounted on the body, its foot track and its joints (proximal first).

    Attributes:
        name: leg name, e.g. "FL".
        hip: position (m) of the first joint in the body frame.
        mount_yaw: direction (rad) of the leg frame's x axis in the body frame.
        track_y: body-frame lateral position (m) of the leg's foot track, sign included.
        probe: whether this leg probes the terrain.
        reach: 3D distance (m) from the hip the foot reliably reaches within joint limits.
        joints: the joints, proximal to distal.
    """

    name: str
    hip: tuple[float, float, float]
    mount_yaw: float
    track_y: float
    probe: bool
    reach: float
    joints: tuple[JointSpec, ...]

    @property
    def n_joints(self) -> int:
        """Number of joints in the leg."""
        return len(self.joints)


@dataclass(frozen=True)
class BodySpec:
    """The body box (m) and the body's own mass (kg), legs excluded."""

    length: float
    width: float
    thickness: float
    mass: float


@dataclass(frozen=True)
class StanceSpec:
    """Standing posture: body height above the support plane and the workspace margin (m)."""

    body_height: float
    workspace_margin: float
    leg_stiffness: float


@dataclass(frozen=True)
class GaitSpec:
    """Follow-the-leader gait defaults: sequences, strides, foothold offsets (m)."""

    default: str
    stance: str
    forward_sequence: tuple[str, ...]
    backward_sequence: tuple[str, ...]
    forward_stride: float
    backward_stride: float
    alternative_offset: float
    ftl_offset: float
    foothold_radius: float
    swing_height: float
    probe_legs: tuple[str, ...]
    #: how far ahead of a foothold's point a region-aware probe also pushes (m): the foot's
    #: radius, so that a patch whose edge lies under the front of the foot is pushed on fully
    lead_offset: float = 0.015

    def sequence(self, direction: str) -> tuple[str, ...]:
        """The stepping sequence for "forward" or "backward"."""
        if direction == "forward":
            return self.forward_sequence
        if direction == "backward":
            return self.backward_sequence
        raise ValueError(f"direction must be forward or backward, got {direction!r}")

    def stride(self, direction: str) -> float:
        """The stride length (m) for "forward" or "backward"."""
        if direction == "forward":
            return self.forward_stride
        if direction == "backward":
            return self.backward_stride
        raise ValueError(f"direction must be forward or backward, got {direction!r}")


@dataclass(frozen=True)
class MotionSpec:
    """Speeds, probing parameters and posing settings (SI units)."""

    body_speed: float
    foot_speed: float
    probe_speed: float
    probe_depth: float
    probe_hold: float
    probe_force: float
    probe_load_fraction: float
    posing_step: float
    force_limit_margin: float
    stability_margin: float
    probe_clearance: float
    contact_force: float
    reposition_gain: float
    probe_plateau_time: float = 0.3
    probe_plateau_rise: float = 0.02
    probe_min_fraction: float = 0.5
    load_levelling_gain: float = 0.0
    load_levelling_limit: float = 0.01
    unload_speed: float = 0.05
    respot_clearance: float = 0.003
    #: m/s, push speed on the spots of a region-aware probe other than the point itself
    #: (None: `probe_speed`, as every push of the paper's walk)
    spot_speed: float | None = None
    #: Raise a foot at `unload_speed` until it carries less than `contact_force` before it
    #: swings (every step, the probing foot's lift-off too); False: swung up at once
    unload_before_swing: bool = False

    @property
    def spot_push_speed(self) -> float:
        """The push speed on a region-aware probe's lead and follower spots."""
        return self.probe_speed if self.spot_speed is None else self.spot_speed


@dataclass(frozen=True)
class RobotDescription:
    """A whole robot as loaded and validated from its description file."""

    name: str
    mass: float
    gravity: float
    body: BodySpec
    control_period: float
    stance: StanceSpec
    gait: GaitSpec
    motion: MotionSpec
    legs: tuple[LegSpec, ...]
    source: Path
    #: N, the standard deviation of one sensed foot-force sample on the real robot (its
    #: servos' current); backends that sense exactly (the simulators) ignore it
    force_noise: float = 0.0

    @property
    def leg_names(self) -> tuple[str, ...]:
        """Leg names in file order."""
        return tuple(leg.name for leg in self.legs)

    def leg_index(self, name: str) -> int:
        """Index of leg `name` in `legs`; KeyError naming the legs if there is none."""
        for i, leg in enumerate(self.legs):
            if leg.name == name:
                return i
        raise KeyError(
            f"robot {self.name!r} has no leg {name!r} (legs: {', '.join(self.leg_names)})"
        )

    def leg(self, name: str) -> LegSpec:
        """The leg called `name`; KeyError naming the legs if there is none."""
        return self.legs[self.leg_index(name)]

    @property
    def weight(self) -> float:
        """Weight (N) = mass * gravity."""
        return self.mass * self.gravity


def load_robot(name_or_path: str | Path = "hexapod") -> RobotDescription:
    """Load and validate a robot description: a shipped name ("hexapod") or a file path.

    Raises:
        ConfigError: for any mistake in the file, naming the file and the dotted key.
    """
    path = resources.resolve("robots", name_or_path)
    return _parse(load_toml(path), path)


def _known_keys(t: Table, known: tuple[str, ...]) -> None:
    """Report a misspelt key as unknown before its right spelling is reported as missing.

    `reject_unknown()` after the reads stays the final word; this only orders the errors.
    """
    for name in t.data:
        if name not in known:
            raise t.error(name, "unknown key")


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls))


def _parse(root: Table, path: Path) -> RobotDescription:
    _known_keys(root, _TOP_KEYS)
    name = root.string("name")
    if not name:
        raise root.error("name", "must not be empty")
    mass = root.number("mass", positive=True)
    gravity = root.number("gravity", 9.81, positive=True)

    body = _parse_body(root.table("body"))
    control = root.table("control", {})
    _known_keys(control, _CONTROL_KEYS)
    control_period = control.number("period", 0.02, positive=True)
    force_noise = control.number("force_noise", 0.0, min=0.0)
    control.reject_unknown()
    stance = _parse_stance(root.table("stance"))

    leg_tables = root.tables("leg")
    if len(leg_tables) < 3:
        raise root.error("leg", f"a walking robot needs at least 3 legs, got {len(leg_tables)}")
    legs = _parse_legs(leg_tables)

    gait = _parse_gait(root.table("gait"), legs)
    motion = _parse_motion(root.table("motion"))
    root.reject_unknown()

    total = body.mass + sum(j.mass for leg in legs for j in leg.joints)
    if abs(total - mass) > _MASS_TOL:
        raise root.error(
            "mass",
            f"must equal body.mass + all link masses = {total:.6f} kg, got {mass:.6f} kg",
        )
    return RobotDescription(
        name=name,
        mass=mass,
        gravity=gravity,
        body=body,
        control_period=control_period,
        stance=stance,
        gait=gait,
        motion=motion,
        legs=legs,
        source=path,
        force_noise=force_noise,
    )


def _parse_body(t: Table) -> BodySpec:
    _known_keys(t, _field_names(BodySpec))
    body = BodySpec(
        length=t.number("length", positive=True),
        width=t.number("width", positive=True),
        thickness=t.number("thickness", positive=True),
        mass=t.number("mass", positive=True),
    )
    t.reject_unknown()
    return body


def _parse_stance(t: Table) -> StanceSpec:
    _known_keys(t, _field_names(StanceSpec))
    stance = StanceSpec(
        body_height=t.number("body_height", positive=True),
        workspace_margin=t.number("workspace_margin", min=0.0),
        leg_stiffness=t.number("leg_stiffness", positive=True),
    )
    t.reject_unknown()
    return stance


def _parse_legs(tables: list[Table]) -> tuple[LegSpec, ...]:
    legs: list[LegSpec] = []
    leg_names: set[str] = set()
    servo_ids: dict[int, str] = {}
    for t in tables:
        _known_keys(t, _LEG_KEYS)
        name = t.string("name")
        if not name:
            raise t.error("name", "must not be empty")
        if name in leg_names:
            raise t.error("name", f"duplicate leg name {name!r}")
        leg_names.add(name)
        hip = t.vector("hip", 3)
        mount_yaw = t.number("mount_yaw")
        track_y = t.number("track_y")
        probe = t.boolean("probe")
        reach = t.number("reach", positive=True)
        joint_tables = t.tables("joint")
        if not joint_tables:
            raise t.error("joint", "a leg needs at least one joint")
        joints: list[JointSpec] = []
        joint_names: set[str] = set()
        for jt in joint_tables:
            joint = _parse_joint(jt)
            if joint.name in joint_names:
                raise jt.error("name", f"duplicate joint name {joint.name!r} in leg {name!r}")
            joint_names.add(joint.name)
            if joint.servo_id in servo_ids:
                raise jt.error(
                    "servo_id",
                    f"servo ID {joint.servo_id} is already used by {servo_ids[joint.servo_id]}",
                )
            servo_ids[joint.servo_id] = f"{name}.{joint.name}"
            joints.append(joint)
        chain = sum(j.link for j in joints)
        if reach > chain + 1e-12:
            raise t.error("reach", f"must be <= the sum of link lengths {chain:g}, got {reach:g}")
        t.reject_unknown()
        legs.append(
            LegSpec(
                name=name,
                hip=(hip[0], hip[1], hip[2]),
                mount_yaw=mount_yaw,
                track_y=track_y,
                probe=probe,
                reach=reach,
                joints=tuple(joints),
            )
        )
    return tuple(legs)


def _parse_joint(t: Table) -> JointSpec:
    _known_keys(t, _field_names(JointSpec))
    name = t.string("name")
    if not name:
        raise t.error("name", "must not be empty")
    axis = t.string("axis", choices=AXES)
    link = t.number("link", positive=True)
    offset = t.number("offset", 0.0)
    rest = t.number("rest")
    lower = t.number("lower")
    upper = t.number("upper")
    if lower > upper:
        raise t.error("lower", f"must be <= upper ({upper:g}), got {lower:g}")
    if not lower <= rest <= upper:
        raise t.error(
            "rest", f"must lie within [lower, upper] = [{lower:g}, {upper:g}], got {rest:g}"
        )
    effort = t.number("effort", positive=True)
    velocity = t.number("velocity", positive=True)
    mass = t.number("mass", positive=True)
    servo_id = t.integer("servo_id", min=1, max=252)
    direction = t.integer("direction")
    if direction not in (1, -1):
        raise t.error("direction", f"must be 1 or -1, got {direction}")
    zero = t.integer("zero", 2048, min=0, max=4095)
    kt = t.number("kt", 1.6, positive=True)
    torque_gain = t.number("torque_gain", 1.0, positive=True)
    torque_offset = t.number("torque_offset", 0.0)
    t.reject_unknown()
    return JointSpec(
        name=name,
        axis=axis,
        link=link,
        offset=offset,
        rest=rest,
        lower=lower,
        upper=upper,
        effort=effort,
        velocity=velocity,
        mass=mass,
        servo_id=servo_id,
        direction=direction,
        zero=zero,
        kt=kt,
        torque_gain=torque_gain,
        torque_offset=torque_offset,
    )


def _leg_sequence(t: Table, key: str, names: tuple[str, ...]) -> tuple[str, ...]:
    seq = t.strings(key)
    if sorted(seq) != sorted(names):
        raise t.error(
            key,
            f"must be a permutation of the leg names ({', '.join(names)}), got [{', '.join(seq)}]",
        )
    return seq


def _parse_gait(t: Table, legs: tuple[LegSpec, ...]) -> GaitSpec:
    _known_keys(t, _field_names(GaitSpec))
    names = tuple(leg.name for leg in legs)
    default = t.string("default", choices=DIRECTIONS)
    stance = t.string("stance", choices=STANCES)
    forward_sequence = _leg_sequence(t, "forward_sequence", names)
    backward_sequence = _leg_sequence(t, "backward_sequence", names)
    if t.has("probe_legs"):
        probe_legs = t.strings("probe_legs")
        for leg_name in probe_legs:
            if leg_name not in names:
                raise t.error("probe_legs", f"unknown leg {leg_name!r} (legs: {', '.join(names)})")
        if len(set(probe_legs)) != len(probe_legs):
            raise t.error("probe_legs", "lists a leg more than once")
    else:
        probe_legs = tuple(leg.name for leg in legs if leg.probe)
    gait = GaitSpec(
        default=default,
        stance=stance,
        forward_sequence=forward_sequence,
        backward_sequence=backward_sequence,
        forward_stride=t.number("forward_stride", positive=True),
        backward_stride=t.number("backward_stride", positive=True),
        alternative_offset=t.number("alternative_offset", positive=True),
        ftl_offset=t.number("ftl_offset", min=0.0),
        foothold_radius=t.number("foothold_radius", positive=True),
        swing_height=t.number("swing_height", positive=True),
        probe_legs=probe_legs,
        lead_offset=t.number("lead_offset", 0.015, min=0.0),
    )
    t.reject_unknown()
    return gait


def _parse_motion(t: Table) -> MotionSpec:
    _known_keys(t, _field_names(MotionSpec))
    motion = MotionSpec(
        body_speed=t.number("body_speed", positive=True),
        foot_speed=t.number("foot_speed", positive=True),
        probe_speed=t.number("probe_speed", positive=True),
        probe_depth=t.number("probe_depth", positive=True),
        probe_hold=t.number("probe_hold", min=0.0),
        probe_force=t.number("probe_force", positive=True),
        probe_load_fraction=t.number("probe_load_fraction", positive=True, max=1.0),
        posing_step=t.number("posing_step", positive=True),
        force_limit_margin=t.number("force_limit_margin", min=0.0, max=0.99),
        stability_margin=t.number("stability_margin", min=0.0),
        probe_clearance=t.number("probe_clearance", positive=True),
        contact_force=t.number("contact_force", positive=True),
        reposition_gain=t.number("reposition_gain", min=0.0, max=1.0),
        probe_plateau_time=t.number("probe_plateau_time", 0.3, positive=True),
        probe_plateau_rise=t.number("probe_plateau_rise", 0.02, min=0.0, max=0.5),
        probe_min_fraction=t.number("probe_min_fraction", 0.5, min=0.0, max=1.0),
        load_levelling_gain=t.number("load_levelling_gain", 0.0, min=0.0, max=1.0),
        load_levelling_limit=t.number("load_levelling_limit", 0.01, min=0.0, max=0.05),
        unload_speed=t.number("unload_speed", 0.05, positive=True),
        respot_clearance=t.number("respot_clearance", 0.003, positive=True, max=0.05),
        spot_speed=t.number("spot_speed", positive=True) if t.has("spot_speed") else None,
        unload_before_swing=t.boolean("unload_before_swing", False),
    )
    t.reject_unknown()
    return motion
