"""The compiled leg kernels give the numbers the Python code gives: the chain walk and the IK
iteration to the last bit (the oracle below is the plain-float solver they replaced), the
all-legs operations as LegKinematics gives them leg by leg."""

from __future__ import annotations

import math
import operator

import numpy as np
import pytest

from bt_probe.model import leg_kernels
from bt_probe.model.kinematics import (
    _DAMPING,
    _MAX_JOINT_STEP,
    _MAX_TASK_STEP,
    _NULL_GAIN,
    _NULL_STEP,
    _STALL_WINDOW,
    IK_SOLVE_TOLERANCE,
    LegKinematics,
)
from bt_probe.model.leg_set import LegSet
from bt_probe.model.robot_description import RobotDescription, load_robot

ROBOTS = ("hexapod", "hexapod3")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotDescription:
    return load_robot(request.param)


def _dot(u, v) -> float:
    return sum(map(operator.mul, u, v))


def python_solve(kin: LegKinematics, target: np.ndarray, angles: tuple, tol: float, max_iter: int):
    """The plain-float DLS attempt that leg_kernels.dls replaced (bt_probe f053c50), as the
    oracle: returns (q, error, iterations)."""
    lower, upper, rest = kin._lower, kin._upper, kin._rest
    tx, ty, tz = target.tolist()
    best_err, stall = math.inf, 0
    lam2 = _DAMPING * _DAMPING
    for it in range(max_iter + 1):
        chain = kin._walk(angles)
        px, py, pz = chain.foot
        ex, ey, ez = tx - px, ty - py, tz - pz
        err = math.sqrt(ex * ex + ey * ey + ez * ez)
        if err < tol or it == max_iter:
            return np.array(angles), err, it
        if err < 0.98 * best_err:
            best_err, stall = err, 0
        else:
            stall += 1
            if stall >= _STALL_WINDOW:
                return np.array(angles), err, it
        scale = _MAX_TASK_STEP / err if err > _MAX_TASK_STEP else 1.0
        ex, ey, ez = ex * scale, ey * scale, ez * scale
        pull = [
            min(max(_NULL_GAIN * (r - a), -_NULL_STEP), _NULL_STEP)
            for r, a in zip(rest, angles, strict=True)
        ]
        j0, j1, j2 = chain.rows
        a, b, c = _dot(j0, j0) + lam2, _dot(j0, j1), _dot(j0, j2)
        d, f = _dot(j1, j1) + lam2, _dot(j1, j2)
        g = _dot(j2, j2) + lam2
        r0, r1, r2 = ex - _dot(j0, pull), ey - _dot(j1, pull), ez - _dot(j2, pull)
        c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
        c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
        det = a * c00 + b * c01 + c * c02
        y0 = (c00 * r0 + c01 * r1 + c02 * r2) / det
        y1 = (c01 * r0 + c11 * r1 + c12 * r2) / det
        y2 = (c02 * r0 + c12 * r1 + c22 * r2) / det
        dq = [u * y0 + v * y1 + w * y2 + z for u, v, w, z in zip(j0, j1, j2, pull, strict=True)]
        moved = list(map(operator.add, angles, dq))
        if any(not lo <= m <= hi for m, lo, hi in zip(moved, lower, upper, strict=True)):
            J = chain.jacobian()
            dq = kin._limited_step(
                np.array(angles), J, np.array((ex, ey, ez)), np.array(pull), np.array(dq)
            ).tolist()
            moved = list(map(operator.add, angles, dq))
        big = max(map(abs, dq))
        if big > _MAX_JOINT_STEP:
            k = _MAX_JOINT_STEP / big
            dq = [s * k for s in dq]
            moved = list(map(operator.add, angles, dq))
        angles = tuple(min(max(m, lo), hi) for m, lo, hi in zip(moved, lower, upper, strict=True))
    raise AssertionError("unreachable")


def _postures(kin: LegKinematics, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return kin.lower + rng.random((n, kin.n)) * (kin.upper - kin.lower)


def test_the_compiled_chain_walk_is_the_python_one_to_the_bit(robot: RobotDescription) -> None:
    for i, leg in enumerate(robot.legs):
        kin = LegKinematics(leg)
        axes, offsets, links, mount, hip = kin._compiled[:5]
        foot, jac = np.empty(3), np.empty((3, kin.n))
        for q in _postures(kin, 200, seed=i):
            leg_kernels.walk(q, axes, offsets, links, mount, hip, foot, jac)
            chain = kin._walk(tuple(q.tolist()))
            assert tuple(foot.tolist()) == chain.foot
            assert tuple(map(tuple, jac.tolist())) == chain.rows


def test_the_compiled_ik_attempt_is_the_python_one_to_the_bit(robot: RobotDescription) -> None:
    """Near targets from warm starts (the tick's case), far ones and ones past the joint
    limits (the LIMITED hand-back), each from the same start in both."""
    rng = np.random.default_rng(3)
    limited = 0
    for i, leg in enumerate(robot.legs):
        kin = LegKinematics(leg)
        for q in _postures(kin, 60, seed=100 + i):
            start = tuple(q.tolist())
            near = kin.fk(q) + rng.normal(scale=0.01, size=3)
            far = kin.hip + rng.uniform(-0.5, 0.5, size=3)
            for target in (near, far):
                want_q, want_err, want_it = python_solve(
                    kin, target, start, IK_SOLVE_TOLERANCE, 100
                )
                got = kin._solve(target, start, IK_SOLVE_TOLERANCE, 100)
                assert got.q.tolist() == want_q.tolist()
                assert got.error == want_err and got.iterations == want_it
                limited += int(np.any(got.q <= kin.lower) or np.any(got.q >= kin.upper))
    assert limited > 0  # the joint-limit path was exercised


def _solved_postures(kin: LegKinematics, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A posture and a target a few mm from its foot: a warm-started tick."""
    q = kin.rest + 0.1 * rng.standard_normal(kin.n)
    q = np.clip(q, kin.lower, kin.upper)
    return q, kin.fk(q) + rng.normal(scale=0.005, size=3)


@pytest.mark.parametrize("mixed", [False, True], ids=["one-robot", "mixed-legs"])
def test_leg_set_ik_is_each_legs_ik(robot: RobotDescription, mixed: bool) -> None:
    legs = [LegKinematics(leg) for leg in robot.legs]
    if mixed:  # legs of different joint counts: the padded arrays
        other = load_robot("hexapod3" if robot.name != "hexapod3" else "hexapod")
        legs = legs[:3] + [LegKinematics(leg) for leg in other.legs[3:]]
    legs_set = LegSet(legs)
    rng = np.random.default_rng(5)
    for _ in range(30):
        pairs = [_solved_postures(k, rng) for k in legs]
        q0 = [p[0] for p in pairs]
        targets = np.array([p[1] for p in pairs])
        if rng.random() < 0.2:  # now and then a target out of reach: the fallback
            targets[0] = legs[0].hip + np.array([0.0, 0.0, -2.0])
        got_q, got_err = legs_set.ik(targets, q0, IK_SOLVE_TOLERANCE)
        for i, (k, t, q) in enumerate(zip(legs, targets, q0, strict=True)):
            want = k.ik(t, q, tol=IK_SOLVE_TOLERANCE)
            assert got_q[i].tolist() == want.q.tolist()
            assert got_err[i] == want.error
    _, cold_err = legs_set.ik(np.array([k.fk(k.rest) for k in legs]), None, IK_SOLVE_TOLERANCE)
    assert (cold_err < IK_SOLVE_TOLERANCE).all()


@pytest.mark.parametrize("gravity", [None, np.array([0.0, 0.0, -9.81])])
def test_leg_set_sensing_is_each_legs_fk_and_foot_force(
    robot: RobotDescription, gravity: np.ndarray | None
) -> None:
    legs = [LegKinematics(leg) for leg in robot.legs]
    legs_set = LegSet(legs)
    rng = np.random.default_rng(9)
    for _ in range(20):
        q = [np.clip(k.rest + 0.2 * rng.standard_normal(k.n), k.lower, k.upper) for k in legs]
        tau = [rng.normal(scale=2.0, size=k.n) for k in legs]
        feet, forces = legs_set.sense(q, tau, gravity)
        for i, k in enumerate(legs):
            np.testing.assert_array_equal(feet[i], k.fk(q[i]))
            want = k.foot_force(q[i], tau[i], gravity_body=gravity)
            np.testing.assert_allclose(forces[i], want, rtol=1e-12, atol=1e-12)
        applied = rng.normal(scale=20.0, size=(len(legs), 3))
        measured = legs_set.measured_torques(q, applied)
        for i, k in enumerate(legs):
            want_tau = k.measured_torques_for_force(q[i], applied[i])
            np.testing.assert_allclose(measured[i], want_tau, rtol=1e-12, atol=1e-12)
