"""The URDF generated from the robot description: structure, masses, and PyBullet's FK and
statics against bt_probe.model.kinematics."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from bt_probe.model.kinematics import LegKinematics
from bt_probe.model.robot_description import RobotDescription, load_robot
from bt_probe.model.urdf import FOOT_RADIUS, LINK_RADIUS, foot_name, joint_name, robot_urdf

ROBOTS = ("hexapod", "hexapod3")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotDescription:
    return load_robot(request.param)


@pytest.fixture(scope="module")
def urdf_file(robot: RobotDescription, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("urdf") / f"{robot.name}.urdf"
    path.write_text(robot_urdf(robot), encoding="utf-8")
    return path


def _load(path: Path, fixed: bool) -> Iterator[tuple[int, int, dict[str, int]]]:
    client = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(
            str(path),
            useFixedBase=fixed,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        index = {
            pb.getJointInfo(rid, j, physicsClientId=client)[1].decode(): j
            for j in range(pb.getNumJoints(rid, physicsClientId=client))
        }
        yield client, rid, index
    finally:
        pb.disconnect(physicsClientId=client)


@pytest.fixture
def fixed_robot(urdf_file: Path) -> Iterator[tuple[int, int, dict[str, int]]]:
    yield from _load(urdf_file, fixed=True)


def test_urdf_structure_follows_the_description(robot: RobotDescription) -> None:
    root = ET.fromstring(robot_urdf(robot))
    assert root.tag == "robot"
    links = [e.get("name") for e in root.iter("link")]
    assert len(links) == len(set(links)) == 1 + sum(leg.n_joints + 1 for leg in robot.legs)
    joints = {e.get("name"): e for e in root.iter("joint")}
    for leg in robot.legs:
        assert joints[foot_name(leg)].get("type") == "fixed"
        for j in leg.joints:
            e = joints[joint_name(leg, j)]
            assert e.get("type") == "revolute"
            limit = e.find("limit")
            assert limit is not None
            for key in ("lower", "upper", "effort", "velocity"):
                assert float(limit.get(key)) == getattr(j, key)
    masses = [float(m.get("value")) for m in root.iter("mass")]
    assert sum(masses) == pytest.approx(robot.mass, abs=1e-12)
    assert min(masses) > 0.0
    assert LINK_RADIUS < FOOT_RADIUS


def test_pybullet_fk_matches_the_core_fk(
    robot: RobotDescription, fixed_robot: tuple[int, int, dict[str, int]]
) -> None:
    client, rid, index = fixed_robot
    rng = np.random.default_rng(7)
    worst = 0.0
    for leg in robot.legs:
        kin = LegKinematics(leg)
        ids = [index[joint_name(leg, j)] for j in leg.joints]
        foot = index[foot_name(leg)]
        for _ in range(40):
            q = kin.lower + rng.random(kin.n) * (kin.upper - kin.lower)
            for j, qj in zip(ids, q, strict=True):
                pb.resetJointState(rid, j, float(qj), physicsClientId=client)
            state = pb.getLinkState(
                rid, foot, computeForwardKinematics=True, physicsClientId=client
            )
            got = np.array(state[4])  # the link frame (index 0 is its centre of mass)
            worst = max(worst, float(np.abs(got - kin.fk(q)).max()))
    assert worst < 1e-6


def test_pybullet_joint_axes_and_signs_match(
    robot: RobotDescription, fixed_robot: tuple[int, int, dict[str, int]]
) -> None:
    # A small positive pitch step lowers the foot in both models (positive pitch = foot down).
    client, rid, index = fixed_robot
    leg = robot.legs[0]
    kin = LegKinematics(leg)
    q = kin.rest.copy()
    pitch = next(i for i, j in enumerate(leg.joints) if j.axis == "pitch")
    feet = []
    for dq in (0.0, 0.05):
        qq = q.copy()
        qq[pitch] += dq
        for j, qj in zip(leg.joints, qq, strict=True):
            pb.resetJointState(rid, index[joint_name(leg, j)], float(qj), physicsClientId=client)
        state = pb.getLinkState(
            rid, index[foot_name(leg)], computeForwardKinematics=True, physicsClientId=client
        )
        feet.append(state[4])
    assert feet[1][2] < feet[0][2]


def test_pybullet_statics_match_gravity_torques(
    robot: RobotDescription, fixed_robot: tuple[int, int, dict[str, int]]
) -> None:
    # Inverse dynamics at rest = the torques that hold the links: checks the URDF's masses and
    # centres against the mass model of LegKinematics.gravity_torques (and the torque sign).
    client, rid, index = fixed_robot
    g = np.array([0.0, 0.0, -robot.gravity])
    pb.setGravity(*g, physicsClientId=client)
    movable = [
        j
        for j in range(pb.getNumJoints(rid, physicsClientId=client))
        if pb.getJointInfo(rid, j, physicsClientId=client)[2] != pb.JOINT_FIXED
    ]
    rng = np.random.default_rng(9)
    kins = [LegKinematics(leg) for leg in robot.legs]
    for _ in range(5):
        qs = [k.lower + rng.random(k.n) * (k.upper - k.lower) for k in kins]
        by_joint = {
            index[joint_name(leg, j)]: float(qj)
            for leg, q in zip(robot.legs, qs, strict=True)
            for j, qj in zip(leg.joints, q, strict=True)
        }
        positions = [by_joint[j] for j in movable]
        zeros = [0.0] * len(movable)
        tau = pb.calculateInverseDynamics(rid, positions, zeros, zeros, physicsClientId=client)
        tau_of = dict(zip(movable, tau, strict=True))
        for leg, kin, q in zip(robot.legs, kins, qs, strict=True):
            got = np.array([tau_of[index[joint_name(leg, j)]] for j in leg.joints])
            np.testing.assert_allclose(got, kin.gravity_torques(q, g), atol=1e-9)


def test_floating_robot_weighs_the_description_mass(
    robot: RobotDescription, urdf_file: Path
) -> None:
    for client, rid, _ in _load(urdf_file, fixed=False):
        total = sum(
            pb.getDynamicsInfo(rid, link, physicsClientId=client)[0]
            for link in range(-1, pb.getNumJoints(rid, physicsClientId=client))
        )
        assert total == pytest.approx(robot.mass, abs=1e-9)


def test_offsets_are_folded_into_the_joint_origins(tmp_path: Path) -> None:
    # The shipped robots have zero offsets: give one of every axis kind an offset and check FK.
    desc = load_robot("hexapod")
    leg = desc.legs[0]
    offsets = [0.3, -0.2, 0.4, 0.1, -0.5]
    joints = tuple(
        dataclasses.replace(j, offset=o) for j, o in zip(leg.joints, offsets, strict=True)
    )
    legs = (dataclasses.replace(leg, joints=joints), *desc.legs[1:])
    desc = dataclasses.replace(desc, legs=legs)
    path = tmp_path / "offset.urdf"
    path.write_text(robot_urdf(desc), encoding="utf-8")
    kin = LegKinematics(desc.legs[0])
    for client, rid, index in _load(path, fixed=True):
        rng = np.random.default_rng(1)
        for _ in range(20):
            q = kin.lower + rng.random(kin.n) * (kin.upper - kin.lower)
            for j, qj in zip(desc.legs[0].joints, q, strict=True):
                pb.resetJointState(
                    rid, index[joint_name(desc.legs[0], j)], float(qj), physicsClientId=client
                )
            got = pb.getLinkState(
                rid,
                index[foot_name(desc.legs[0])],
                computeForwardKinematics=True,
                physicsClientId=client,
            )[4]
            np.testing.assert_allclose(got, kin.fk(q), atol=1e-6)


def test_centre_of_mass_is_pybullets(
    robot: RobotDescription, fixed_robot: tuple[int, int, dict[str, int]]
) -> None:
    """LegSet.centre_of_mass against the mass-weighted link centres PyBullet computes from
    the URDF, at random joint angles (the body at the origin)."""
    from bt_probe.model.leg_set import leg_set

    client, rid, index = fixed_robot
    legs = leg_set(robot)
    rng = np.random.default_rng(11)
    links = range(-1, pb.getNumJoints(rid, physicsClientId=client))
    mass = {k: pb.getDynamicsInfo(rid, k, physicsClientId=client)[0] for k in links}
    for _ in range(20):
        q = [k.lower + rng.random(k.n) * (k.upper - k.lower) for k in legs.legs]
        for leg, qs in zip(robot.legs, q, strict=True):
            for j, qj in zip(leg.joints, qs, strict=True):
                pb.resetJointState(
                    rid, index[joint_name(leg, j)], float(qj), physicsClientId=client
                )
        moment = np.zeros(3)
        for k in links:
            if k < 0:
                centre = np.array(pb.getBasePositionAndOrientation(rid, physicsClientId=client)[0])
            else:
                state = pb.getLinkState(
                    rid, k, computeForwardKinematics=True, physicsClientId=client
                )
                centre = np.array(state[0])
            moment += mass[k] * centre
        np.testing.assert_allclose(
            legs.centre_of_mass(q, robot.body.mass), moment / robot.mass, atol=1e-9
        )
