"""Leg kinematics: frame convention, Jacobian, IK over the workspace, stance reach, foot forces."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bt_probe.model.kinematics import IKResult, LegKinematics, workspace_radius
from bt_probe.model.robot_description import JointSpec, LegSpec, RobotDescription, load_robot

ROBOTS = ("hexapod", "hexapod3")


def _joint(axis: str, link: float, lower: float = -3.0, upper: float = 3.0) -> JointSpec:
    return JointSpec(
        name=f"j{axis}",
        axis=axis,
        link=link,
        offset=0.0,
        rest=0.0,
        lower=lower,
        upper=upper,
        effort=8.4,
        velocity=4.7,
        mass=0.1,
        servo_id=1,
        direction=1,
        zero=2048,
        kt=1.6,
        torque_gain=1.0,
        torque_offset=0.0,
    )


def _leg(*joints: JointSpec, mount_yaw: float = 0.0, hip=(0.0, 0.0, 0.0)) -> LegSpec:
    return LegSpec(
        name="T",
        hip=hip,
        mount_yaw=mount_yaw,
        track_y=0.0,
        probe=False,
        reach=sum(j.link for j in joints),
        joints=tuple(joints),
    )


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotDescription:
    return load_robot(request.param)


def _samples(kin: LegKinematics, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return kin.lower + rng.random((n, kin.n)) * (kin.upper - kin.lower)


# ---------------------------------------------------------------- convention


def test_positive_pitch_moves_the_foot_down() -> None:
    kin = LegKinematics(_leg(_joint("pitch", 1.0)))
    assert kin.fk([0.0]) == pytest.approx([1.0, 0.0, 0.0])
    assert kin.fk([math.pi / 2]) == pytest.approx([0.0, 0.0, -1.0], abs=1e-12)
    assert kin.fk([0.3])[2] < 0.0


def test_yaw_and_roll_axes() -> None:
    yaw = LegKinematics(_leg(_joint("yaw", 1.0)))
    assert yaw.fk([math.pi / 2]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    # Roll about x, then a pitch about the rolled y (= body z): x turns towards +y.
    roll_pitch = LegKinematics(_leg(_joint("roll", 0.5), _joint("pitch", 1.0)))
    assert roll_pitch.fk([math.pi / 2, math.pi / 2]) == pytest.approx([0.5, 1.0, 0.0], abs=1e-12)


def test_mount_yaw_hip_and_offset() -> None:
    leg = _leg(_joint("pitch", 1.0), mount_yaw=math.pi / 2, hip=(0.1, 0.2, 0.3))
    kin = LegKinematics(leg)
    assert kin.fk([0.0]) == pytest.approx([0.1, 1.2, 0.3], abs=1e-12)
    shifted = dataclasses.replace(leg.joints[0], offset=math.pi / 2)
    kin2 = LegKinematics(dataclasses.replace(leg, joints=(shifted,)))
    assert kin2.fk([0.0]) == pytest.approx([0.1, 0.2, -0.7], abs=1e-12)


def test_shipped_legs_point_outwards_and_down(robot: RobotDescription) -> None:
    for leg in robot.legs:
        kin = LegKinematics(leg)
        foot = kin.fk(kin.rest) - kin.hip
        assert foot[2] < -0.05, leg.name
        assert np.sign(foot[1]) == np.sign(leg.track_y), leg.name


# ---------------------------------------------------------------- FK and Jacobian


def test_fk_many_matches_fk(robot: RobotDescription) -> None:
    for i, leg in enumerate(robot.legs):
        kin = LegKinematics(leg)
        Q = _samples(kin, 50, seed=i)
        batch = kin.fk_many(Q)
        single = np.array([kin.fk(q) for q in Q])
        np.testing.assert_allclose(batch, single, atol=1e-12)
        p, _ = kin.fk_jacobian(Q[0])
        np.testing.assert_allclose(p, single[0], atol=1e-12)


def test_jacobian_matches_finite_differences(robot: RobotDescription) -> None:
    h = 1e-6
    for i, leg in enumerate(robot.legs):
        kin = LegKinematics(leg)
        for q in _samples(kin, 30, seed=100 + i):
            J = kin.jacobian(q)
            assert J.shape == (3, kin.n)
            num = np.empty_like(J)
            for k in range(kin.n):
                dq = np.zeros(kin.n)
                dq[k] = h
                num[:, k] = (kin.fk(q + dq) - kin.fk(q - dq)) / (2 * h)
            np.testing.assert_allclose(J, num, atol=1e-8)


def test_jacobian_fd_catches_a_wrong_axis() -> None:
    """The finite-difference check is sharp: a wrong column would be seen."""
    kin = LegKinematics(_leg(_joint("yaw", 0.1), _joint("roll", 0.1), _joint("pitch", 0.2)))
    q = np.array([0.3, -0.4, 0.5])
    J = kin.jacobian(q)
    h = 1e-6
    num = np.stack([(kin.fk(q + h * e) - kin.fk(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-8)
    assert np.abs(J[:, [1, 0, 2]] - num).max() > 1e-3


# ---------------------------------------------------------------- inverse kinematics


def test_fk_of_ik_over_the_workspace_from_rest(robot: RobotDescription) -> None:
    """Every reachable sample within `reach` of the hip is solved from rest to 1 mm."""
    solved = 0
    worst = 0.0
    for i, leg in enumerate(robot.legs):
        kin = LegKinematics(leg)
        Q = _samples(kin, 300, seed=1000 + i)
        P = kin.fk_many(Q)
        inside = np.linalg.norm(P - kin.hip, axis=1) <= leg.reach
        for p in P[inside]:
            result = kin.ik(p)
            err = float(np.linalg.norm(kin.fk(result.q) - p))
            assert err < 1e-3, (leg.name, p, result)
            assert err == pytest.approx(result.error, abs=1e-12)
            worst = max(worst, err)
            solved += 1
    print(f"{robot.name}: {solved} IK samples from rest, worst |FK(IK(p)) - p| = {worst:.2e} m")
    assert solved >= 1000


def test_ik_respects_joint_limits(robot: RobotDescription) -> None:
    rng = np.random.default_rng(7)
    for leg in robot.legs:
        kin = LegKinematics(leg)
        # Reachable, unreachable and far-away targets, from rest and from odd warm starts.
        targets = kin.hip + rng.uniform(-0.6, 0.6, size=(40, 3))
        for t in targets:
            for q0 in (None, kin.upper + 1.0, kin.lower - 1.0):
                result = kin.ik(t, q0, max_iter=30)
                assert np.all(result.q >= kin.lower) and np.all(result.q <= kin.upper)


def test_ik_unreachable_target_reports_failure(robot: RobotDescription) -> None:
    kin = LegKinematics(robot.legs[0])
    far = kin.hip + np.array([0.0, 0.0, -2.0])
    result = kin.ik(far)
    assert isinstance(result, IKResult)
    assert not result.converged
    assert result.error > 1.0
    assert np.all(result.q >= kin.lower) and np.all(result.q <= kin.upper)


def test_ik_is_deterministic(robot: RobotDescription) -> None:
    kin = LegKinematics(robot.legs[1])
    t = kin.fk(kin.rest) + np.array([0.05, -0.03, 0.02])
    a, b = kin.ik(t), LegKinematics(robot.legs[1]).ik(t)
    np.testing.assert_array_equal(a.q, b.q)


def test_warm_started_ik_takes_few_iterations(robot: RobotDescription) -> None:
    """Tick cost: a 1 cm move from a solved posture needs about 1-3 iterations."""
    rng = np.random.default_rng(11)
    h = robot.stance.body_height
    iterations = []
    box_low, box_high = np.array([0.15, 0.03, 0.02]), np.array([0.15, 0.03, 0.05])
    for leg in robot.legs:
        kin = LegKinematics(leg)
        home = np.array([leg.hip[0], leg.track_y, -h])
        result = kin.ik(home)
        assert result.converged
        q, target = result.q, home
        for _ in range(100):
            step = rng.normal(size=3)
            target = target + 0.01 * step / np.linalg.norm(step)
            target = np.clip(target, home - box_low, home + box_high)
            result = kin.ik(target, q)
            assert result.converged
            q = result.q
            iterations.append(result.iterations)
    assert np.mean(iterations) <= 3.0
    assert max(iterations) <= 6


def test_stance_reach_along_the_track(robot: RobotDescription) -> None:
    """Standing at body_height, each foot reaches +/-0.20 m fore-aft of its hip on its track.

    A 30 cm follow-the-leader stride needs it; the workspace circle must contain those feet too.
    """
    h = robot.stance.body_height
    for leg in robot.legs:
        kin = LegKinematics(leg)
        dz = leg.hip[2] + h
        radius = workspace_radius(leg, dz, robot.stance.workspace_margin)
        q = None
        for dx in np.linspace(-0.20, 0.20, 41):
            target = np.array([leg.hip[0] + dx, leg.track_y, -h])
            assert np.hypot(dx, leg.track_y - leg.hip[1]) <= radius, (leg.name, dx)
            cold = kin.ik(target)
            assert cold.converged, (leg.name, dx, cold)
            assert np.linalg.norm(kin.fk(cold.q) - target) < 1e-3
            if q is not None:
                warm = kin.ik(target, q)
                assert warm.converged, (leg.name, dx, warm)
            q = cold.q


# ---------------------------------------------------------------- statics


def _calibrated(leg: LegSpec, rng: np.random.Generator) -> LegSpec:
    joints = tuple(
        dataclasses.replace(
            j, torque_gain=float(rng.uniform(0.7, 1.4)), torque_offset=float(rng.uniform(-0.4, 0.4))
        )
        for j in leg.joints
    )
    return dataclasses.replace(leg, joints=joints)


def test_foot_force_recovers_a_known_force(robot: RobotDescription) -> None:
    rng = np.random.default_rng(5)
    for leg in robot.legs:
        for kin in (LegKinematics(leg), LegKinematics(_calibrated(leg, rng))):
            for q in _samples(kin, 200, seed=int(rng.integers(1 << 30))):
                F = rng.normal(size=3)
                F *= rng.uniform(1.0, 100.0) / np.linalg.norm(F)
                tau = kin.torques_for_force(q, F)
                np.testing.assert_allclose(tau, kin.jacobian(q).T @ F, atol=1e-12)
                measured = kin.measured_torques_for_force(q, F)
                np.testing.assert_allclose(kin.calibrate(measured), tau, atol=1e-9)
                estimate = kin.foot_force(q, measured)
                assert np.linalg.norm(estimate - F) <= 0.01 * np.linalg.norm(F)


def test_calibration_matters() -> None:
    """Ignoring a non-identity calibration gives a wrong force: the test above can fail."""
    rng = np.random.default_rng(6)
    leg = load_robot("hexapod").legs[0]
    kin = LegKinematics(_calibrated(leg, rng))
    plain = LegKinematics(leg)
    q = kin.rest
    F = np.array([5.0, -10.0, -40.0])
    measured = kin.measured_torques_for_force(q, F)
    assert np.linalg.norm(plain.foot_force(q, measured) - F) > 0.01 * np.linalg.norm(F)


def test_standing_foot_pushes_down() -> None:
    """Sign convention: the force the foot applies to the ground; a loaded foot has F_z < 0."""
    robot = load_robot("hexapod")
    for leg in robot.legs:
        kin = LegKinematics(leg)
        q = kin.ik([leg.hip[0], leg.track_y, -robot.stance.body_height]).q
        load = np.array([0.0, 0.0, -robot.weight / 6])
        tau = kin.torques_for_force(q, load)
        assert kin.foot_force(q, tau)[2] < 0.0
        assert kin.foot_force(q, tau) == pytest.approx(load, abs=1e-9)


def test_workspace_radius() -> None:
    leg = load_robot("hexapod").legs[0]
    assert workspace_radius(leg, 0.14, 0.02) == pytest.approx(
        math.sqrt(leg.reach**2 - 0.14**2) - 0.02
    )
    assert workspace_radius(leg, -0.14, 0.0) == pytest.approx(math.sqrt(leg.reach**2 - 0.14**2))
    assert workspace_radius(leg, leg.reach, 0.0) == 0.0
    assert workspace_radius(leg, 2.0 * leg.reach, 0.0) == 0.0
    assert workspace_radius(leg, 0.0, 2.0 * leg.reach) == 0.0
