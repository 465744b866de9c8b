"""A URDF generated from the robot description: the one robot model, written for simulators.

Nothing here is a second copy of the robot: every length, axis, limit and mass comes from the
`RobotDescription` (its TOML file); this module only decides the shapes a simulator collides
with. The chain is built exactly as `bt_probe.model.kinematics` defines it:

- the base link is the body box (`body.length` x `body.width` x `body.thickness`, `body.mass`),
  its frame the body frame (x forward, y left, z up);
- per leg, joint 0 sits at `hip`, its frame turned by `mount_yaw` about body z; each joint
  turns about its own axis (yaw = z, roll = x, pitch = y, all right-handed, so a positive
  pitch turns x towards -z and the foot goes down) and the next joint sits `link` further
  along the turned x; a joint's `offset` is baked into its origin, so the simulator's joint
  angle is the description's `q`;
- after the last link a fixed joint carries the foot link, whose frame origin is the foot
  point of `LegKinematics.fk`.

Collision shapes: every link is a capsule of radius `LINK_RADIUS` along its x axis; the
foot is a sphere of radius `FOOT_RADIUS` whose far end along the last link's x is the foot
point (a vertical last link touches the ground exactly at the foot point; tilted by an angle
a, it touches `FOOT_RADIUS * (1 - cos a)` lower: 0.9 mm at 20 degrees). The last link's
capsule stops at the sphere's centre and is thinner, so nothing of the leg reaches below its
foot. Self-collision is left to the simulator's default (off in PyBullet).

Masses: each link carries its joint's `mass` with its centre of mass at the middle of the
link, the model `LegKinematics.gravity_torques` assumes. The foot link takes `FOOT_MASS` of
the last link's mass and the last link's own centre is moved so that the two together still
centre at the link's middle: the masses sum to the description's `mass` exactly. Inertias are
those of a solid rod (links) or box (body) of that mass; load the URDF with
`URDF_USE_INERTIA_FROM_FILE` so PyBullet keeps them.

Friction: the foot's lateral friction is `FOOT_FRICTION` = 1; PyBullet multiplies the two
coefficients of a contact, so foot on ground gives the ground material's coefficient.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from bt_probe.model.robot_description import JointSpec, LegSpec, RobotDescription

#: Radius of the sphere foot (m): a rubber tip about 3 cm across.
FOOT_RADIUS = 0.015
#: Mass (kg) of the foot link, taken out of the last link's mass (at most half of it).
FOOT_MASS = 0.01
#: Lateral friction coefficient of the foot; the contact's is this times the ground's.
FOOT_FRICTION = 1.0
#: Radius of the capsule around every link (m); below FOOT_RADIUS, so the foot is lowest.
LINK_RADIUS = 0.012
#: Name of the base (body) link.
BASE_LINK = "body"

_AXIS_VECTOR = {"roll": (1.0, 0.0, 0.0), "pitch": (0.0, 1.0, 0.0), "yaw": (0.0, 0.0, 1.0)}
# Which URDF rpy slot an axis rotation lands in: rpy = (roll about x, pitch about y, yaw about z).
_RPY_SLOT = {"roll": 0, "pitch": 1, "yaw": 2}


def joint_name(leg: LegSpec, joint: JointSpec) -> str:
    """URDF name of a leg joint (also the name of the link after it): `FL_coxa`."""
    return f"{leg.name}_{joint.name}"


def foot_name(leg: LegSpec) -> str:
    """URDF name of a leg's foot link (and of the fixed joint that carries it): `FL_foot`."""
    return f"{leg.name}_foot"


def foot_mass(leg: LegSpec) -> float:
    """Mass (kg) the foot link takes out of the leg's last link."""
    return min(FOOT_MASS, 0.5 * leg.joints[-1].mass)


def robot_urdf(desc: RobotDescription) -> str:
    """The URDF text of `desc` (see the module docstring for every modelling choice)."""
    out = [
        '<?xml version="1.0"?>',
        f"<robot name={quoteattr(desc.name)}>",
        '  <material name="body"><color rgba="0.25 0.3 0.4 1"/></material>',
        '  <material name="leg"><color rgba="0.7 0.7 0.72 1"/></material>',
        '  <material name="foot"><color rgba="0.1 0.1 0.1 1"/></material>',
    ]
    out += _base_link(desc)
    for leg in desc.legs:
        out += _leg(leg)
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _f(v: float) -> str:
    """A float with every significant digit (the URDF must reproduce the kinematics exactly)."""
    return format(float(v), ".17g")


def _v(*vs: float) -> str:
    return " ".join(_f(v) for v in vs)


def _inertial(
    mass: float, xyz: tuple[float, float, float], ixx: float, iyy: float, izz: float
) -> list[str]:
    return [
        "    <inertial>",
        f'      <origin xyz="{_v(*xyz)}" rpy="0 0 0"/>',
        f'      <mass value="{_f(mass)}"/>',
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>',
        "    </inertial>",
    ]


def _base_link(desc: RobotDescription) -> list[str]:
    b = desc.body
    m = b.mass
    box = f'<box size="{_v(b.length, b.width, b.thickness)}"/>'
    return [
        f'  <link name="{BASE_LINK}">',
        *_inertial(
            m,
            (0.0, 0.0, 0.0),
            m * (b.width**2 + b.thickness**2) / 12.0,
            m * (b.length**2 + b.thickness**2) / 12.0,
            m * (b.length**2 + b.width**2) / 12.0,
        ),
        f'    <visual><geometry>{box}</geometry><material name="body"/></visual>',
        f"    <collision><geometry>{box}</geometry></collision>",
        "  </link>",
    ]


def _joint_origin(leg: LegSpec, index: int) -> tuple[tuple[float, ...], list[float]]:
    """Origin (xyz, rpy) of joint `index` in its parent's frame, the offset folded in."""
    joint = leg.joints[index]
    rpy = [0.0, 0.0, 0.0]
    if index == 0:
        xyz: tuple[float, ...] = tuple(leg.hip)
        rpy[2] = leg.mount_yaw
    else:
        xyz = (leg.joints[index - 1].link, 0.0, 0.0)
    # Rz(mount_yaw) then a turn by `offset` about the joint's own axis: for a yaw axis the two
    # add; for roll or pitch, URDF's rpy (R = Rz(y) Ry(p) Rx(r)) is exactly Rz(yaw) R_axis(off).
    rpy[_RPY_SLOT[joint.axis]] += joint.offset
    return xyz, rpy


def _capsule_x(a: float, b: float, radius: float) -> str:
    """A capsule whose cap centres lie at x = a and x = b of the link frame."""
    return (
        f'<origin xyz="{_v((a + b) / 2.0, 0.0, 0.0)}" rpy="0 {_f(math.pi / 2.0)} 0"/>'
        f'<geometry><capsule radius="{_f(radius)}" length="{_f(b - a)}"/></geometry>'
    )


def _leg(leg: LegSpec) -> list[str]:
    out: list[str] = []
    parent = BASE_LINK
    last = leg.n_joints - 1
    for i, joint in enumerate(leg.joints):
        name = joint_name(leg, joint)
        xyz, rpy = _joint_origin(leg, i)
        out += [
            f'  <joint name="{name}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{name}"/>',
            f'    <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>',
            f'    <axis xyz="{_v(*_AXIS_VECTOR[joint.axis])}"/>',
            f'    <limit lower="{_f(joint.lower)}" upper="{_f(joint.upper)}" '
            f'effort="{_f(joint.effort)}" velocity="{_f(joint.velocity)}"/>',
            '    <dynamics damping="0" friction="0"/>',
            "  </joint>",
        ]
        length, mass = joint.link, joint.mass
        r = LINK_RADIUS
        if i < last:
            com, m_link, end = length / 2.0, mass, length
        else:
            # The foot's mass sits at its sphere centre; the link's own centre moves so that
            # the two together centre at the link's middle.
            mf = foot_mass(leg)
            m_link = mass - mf
            com = (mass * length / 2.0 - mf * (length - FOOT_RADIUS)) / m_link
            end = length - FOOT_RADIUS
        ixx = m_link * r * r / 2.0
        iyy = m_link * (3.0 * r * r + length * length) / 12.0
        out += [
            f'  <link name="{name}">',
            *_inertial(m_link, (com, 0.0, 0.0), ixx, iyy, iyy),
        ]
        if end > 0.0:
            shape = _capsule_x(0.0, end, r)
            out += [
                f'    <visual>{shape}<material name="leg"/></visual>',
                f"    <collision>{shape}</collision>",
            ]
        out.append("  </link>")
        parent = name
    foot = foot_name(leg)
    mf = foot_mass(leg)
    inertia = 0.4 * mf * FOOT_RADIUS**2
    sphere = (
        f'<origin xyz="{_v(-FOOT_RADIUS, 0.0, 0.0)}" rpy="0 0 0"/>'
        f'<geometry><sphere radius="{_f(FOOT_RADIUS)}"/></geometry>'
    )
    out += [
        f'  <joint name="{foot}" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{foot}"/>',
        f'    <origin xyz="{_v(leg.joints[-1].link, 0.0, 0.0)}" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{foot}">',
        f'    <contact><lateral_friction value="{_f(FOOT_FRICTION)}"/></contact>',
        *_inertial(mf, (-FOOT_RADIUS, 0.0, 0.0), inertia, inertia, inertia),
        f'    <visual>{sphere}<material name="foot"/></visual>',
        f"    <collision>{sphere}</collision>",
        "  </link>",
    ]
    return out


__all__ = [
    "BASE_LINK",
    "FOOT_FRICTION",
    "FOOT_MASS",
    "FOOT_RADIUS",
    "LINK_RADIUS",
    "foot_mass",
    "foot_name",
    "joint_name",
    "robot_urdf",
]
