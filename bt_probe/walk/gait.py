"""Follow-the-leader crawl gaits: leg order, leg roles, and the stance a walk starts from.

The walk moves one leg at a time in a fixed sequence (Sec. V): forward BR-MR-FR-BL-ML-FL or
backward FR-MR-BR-FL-ML-BL. On each side the legs line up on one track; the front leg leads,
the middle and back legs follow onto footholds the leader tested. `start_pose` is the whole
start of a walk (body, feet and joint angles), for anything that must stand the robot where the
walk will assume it stands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_probe.errors import RunError
from bt_probe.model.kinematics import IK_SOLVE_TOLERANCE, leg_kinematics
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.model.testbed import Testbed
from bt_probe.model.urdf import FOOT_RADIUS


@dataclass(frozen=True)
class LegRole:
    """Where a leg sits on its side: side (+1 left, -1 right) and rank from the front (0..)."""

    name: str
    side: int
    rank: int


def leg_roles(robot: RobotDescription) -> dict[str, LegRole]:
    """Side and rank of every leg, from the hip positions (no leg names are assumed)."""
    roles: dict[str, LegRole] = {}
    for side in (1, -1):
        legs = [leg for leg in robot.legs if np.sign(leg.track_y) == side]
        legs.sort(key=lambda leg: -leg.hip[0])
        for rank, leg in enumerate(legs):
            roles[leg.name] = LegRole(leg.name, side, rank)
    return roles


def leaders(robot: RobotDescription) -> dict[int, str]:
    """The front (rank 0) leg of each side: side -> leg name."""
    return {r.side: r.name for r in leg_roles(robot).values() if r.rank == 0}


def lead_distances(robot: RobotDescription, direction: str, stance: str) -> dict[str, float]:
    """How far ahead of the other front foot each front leg's primary foothold is (Sec. VI-C).

    Asymmetric: half a stride for both, so the sides stay half a stride apart. Symmetric: the
    first front leg in the sequence steps a stride past the other, the second catches up.
    """
    stride = robot.gait.stride(direction)
    lead = leaders(robot)
    if stance == "asymmetric":
        return {name: stride / 2.0 for name in lead.values()}
    order = [n for n in robot.gait.sequence(direction) if n in lead.values()]
    return {order[0]: stride, order[1]: 0.0}


def initial_stance(
    robot: RobotDescription, body_xy: np.ndarray, yaw: float, direction: str, stance: str
) -> np.ndarray:
    """World xy (n x 2) of the feet at the start of a gait cycle, centred on the body.

    On each side the feet are a stride apart along the track (front, middle, back), so that
    every follower's next foothold is the one its leader stands on. For the asymmetric stance
    the side whose front leg moves second leads by half a stride.
    """
    stride = robot.gait.stride(direction)
    roles = leg_roles(robot)
    lead = leaders(robot)
    first_front = next(n for n in robot.gait.sequence(direction) if n in lead.values())
    trailing_side = roles[first_front].side
    along = np.zeros(len(robot.legs))
    for i, leg in enumerate(robot.legs):
        role = roles[leg.name]
        along[i] = -role.rank * stride
        if stance == "asymmetric" and role.side != trailing_side:
            along[i] += stride / 2.0
    along -= along.mean()
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    normal = np.array([-np.sin(yaw), np.cos(yaw)])
    track = np.array([leg.track_y for leg in robot.legs])
    return body_xy + along[:, None] * heading + track[:, None] * normal


@dataclass(frozen=True)
class StartPose:
    """Where a walk starts: the body pose, the feet (world, n x 3, on z = 0) and the joints."""

    body: Pose
    feet: np.ndarray
    q: list[np.ndarray]


def start_pose(
    desc: RobotDescription,
    testbed: Testbed,
    gait: str | None = None,
    stance: str | None = None,
    start_offset: tuple[float, float] = (0.0, 0.0),
) -> StartPose:
    """The pose a walk on `testbed` starts from, as `runner.prepare` and `Robot.start` make it.

    Body at the testbed's start (shifted by `start_offset`, m) at the stance height; feet in
    `gait.initial_stance` for the direction `gait` and the stance `stance` (the robot's
    defaults when None); joints by IK started cold, as `Robot.start` solves them. A process
    that simulates the robot outside the walk (the servo emulator's physics mode) spawns it
    here, so the walk's first command holds the pose the robot already stands in. Raises
    RunError when a foot would stand off the platform (the runner's own check).
    """

    direction = gait or desc.gait.default
    kind = stance or desc.gait.stance
    dx, dy = start_offset
    body = Pose(
        testbed.start_x + dx, testbed.start_y + dy, desc.stance.body_height, testbed.start_yaw
    )
    feet_xy = initial_stance(desc, body.xy, body.yaw, direction, kind)
    off = ~testbed.on_platform(feet_xy)
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise RunError(
            f"{testbed.source}: start: the robot's {desc.legs[i].name} foot would stand off the "
            f"platform at x={feet_xy[i, 0]:.3f} y={feet_xy[i, 1]:.3f}; move start"
        )
    _refuse_collapsible_under(desc, testbed, feet_xy)
    feet = np.column_stack([feet_xy, np.zeros(len(desc.legs))])
    targets = body.to_body(feet)
    # Exactly Robot.start's cold solve (no levelling yet at the start): same guess, same tolerance.
    q = [
        leg_kinematics(leg).ik(targets[i], None, tol=IK_SOLVE_TOLERANCE).q
        for i, leg in enumerate(desc.legs)
    ]
    return StartPose(body, feet, q)


def _refuse_collapsible_under(
    desc: RobotDescription, testbed: Testbed, feet_xy: np.ndarray
) -> None:
    """A walk starts on sound ground: a collapsible region that a start foot's disc touches
    is refused with one line naming the region and the foot."""
    for i, foot in enumerate(feet_xy):
        for r in testbed.regions_near(foot, FOOT_RADIUS):
            region = testbed.regions[r]
            if region.collapsible:
                raise RunError(
                    f"{testbed.source}: region[{r}] ({region.name!r}, {region.material.name}) "
                    f"lies under the start foot {desc.legs[i].name} at x={foot[0]:.3f} "
                    f"y={foot[1]:.3f}: a walk starts on sound ground; move the region or start"
                )


def start_joint_angles(
    desc: RobotDescription,
    testbed: Testbed,
    gait: str | None = None,
    stance: str | None = None,
    start_offset: tuple[float, float] = (0.0, 0.0),
) -> list[np.ndarray]:
    """The joint angles (rad, one array per leg) a walk starts from: `start_pose(...).q`."""
    return start_pose(desc, testbed, gait, stance, start_offset).q
