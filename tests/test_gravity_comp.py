"""Gravity compensation of the foot-force estimate: the torques that hold a leg's own links."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bt_probe.model.kinematics import LegKinematics
from bt_probe.model.robot_description import LegSpec, RobotDescription, load_robot

ROBOTS = ("hexapod", "hexapod3")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotDescription:
    return load_robot(request.param)


def _samples(kin: LegKinematics, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return kin.lower + rng.random((n, kin.n)) * (kin.upper - kin.lower)


def _link_centres(leg: LegSpec, q: np.ndarray) -> np.ndarray:
    """Centre of every link (n x 3, body frame), by FK of the leg cut after that link and with
    the link halved: an independent route to the mass model gravity_torques assumes."""
    out = []
    for j in range(leg.n_joints):
        joints = list(leg.joints[: j + 1])
        joints[-1] = dataclasses.replace(joints[-1], link=joints[-1].link / 2.0)
        cut = dataclasses.replace(leg, joints=tuple(joints), reach=sum(x.link for x in joints))
        out.append(LegKinematics(cut).fk(q[: j + 1]))
    return np.array(out)


def _potential(leg: LegSpec, q: np.ndarray, g: np.ndarray) -> float:
    """Potential energy of the leg's links, V = -sum m_j g . c_j (J)."""
    masses = np.array([j.mass for j in leg.joints])
    return float(-(masses * (_link_centres(leg, q) @ g)).sum())


def test_gravity_torques_are_the_gradient_of_the_links_potential(robot) -> None:
    # Holding still, a motor supplies dV/dq: the static torques are the potential's gradient.
    rng = np.random.default_rng(3)
    h = 1e-6
    for leg in robot.legs:
        kin = LegKinematics(leg)
        for q in _samples(kin, 10, seed=11):
            g = rng.normal(size=3)
            g *= 9.81 / np.linalg.norm(g)
            grad = np.array(
                [
                    (_potential(leg, q + h * e, g) - _potential(leg, q - h * e, g)) / (2 * h)
                    for e in np.eye(kin.n)
                ]
            )
            np.testing.assert_allclose(kin.gravity_torques(q, g), grad, atol=1e-7)


def test_gravity_torques_are_linear_in_gravity_and_zero_without_it(robot) -> None:
    kin = LegKinematics(robot.legs[0])
    q = kin.rest
    g = np.array([0.3, -0.2, -9.81])
    np.testing.assert_allclose(kin.gravity_torques(q, 2.0 * g), 2.0 * kin.gravity_torques(q, g))
    np.testing.assert_array_equal(kin.gravity_torques(q, np.zeros(3)), np.zeros(kin.n))


def test_a_horizontal_leg_holds_the_moment_of_its_links() -> None:
    # All links stretched along the leg's x, level: the first pitch joint holds sum m_j x_j g.
    desc = load_robot("hexapod")
    leg = desc.legs[0]
    kin = LegKinematics(leg)
    q = np.zeros(kin.n)  # yaw 0, roll 0, pitches 0: a straight, horizontal leg
    g = np.array([0.0, 0.0, -9.81])
    links = np.array([j.link for j in leg.joints])
    masses = np.array([j.mass for j in leg.joints])
    starts = np.concatenate([[0.0], np.cumsum(links)[:-1]])
    centres = starts + links / 2.0
    femur = 2  # yaw, roll, then the first pitch joint
    expected = -9.81 * float((masses[femur:] * (centres[femur:] - starts[femur])).sum())
    # A positive pitch lowers the foot, so holding the leg up takes a negative torque.
    assert kin.gravity_torques(q, g)[femur] == pytest.approx(expected, rel=1e-12)


def test_foot_force_subtracts_the_links_weight_when_asked(robot) -> None:
    rng = np.random.default_rng(5)
    g = np.array([0.0, 0.0, -robot.gravity])
    for leg in robot.legs:
        kin = LegKinematics(leg)
        for q in _samples(kin, 5, seed=2):
            J = kin.jacobian(q)
            if np.linalg.svd(J, compute_uv=False)[-1] < 1e-3:
                continue  # near a singularity the force is not observable from torques
            force = rng.normal(scale=20.0, size=3)
            tau_true = kin.torques_for_force(q, force) + kin.gravity_torques(q, g)
            measured = (tau_true - kin.torque_offset) / kin.torque_gain
            np.testing.assert_allclose(
                kin.foot_force(q, measured, gravity_body=g), force, atol=1e-8
            )


def test_foot_force_ignores_link_weights_by_default(robot) -> None:
    kin = LegKinematics(robot.legs[0])
    q = kin.rest
    tau = kin.torques_for_force(q, [1.0, -2.0, -30.0])
    np.testing.assert_array_equal(kin.foot_force(q, tau), kin.foot_force(q, tau, gravity_body=None))
    np.testing.assert_allclose(kin.foot_force(q, tau), [1.0, -2.0, -30.0], atol=1e-9)
