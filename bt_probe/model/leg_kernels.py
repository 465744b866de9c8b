"""The leg chain and the damped-least-squares iteration, compiled (numba): the hot path of
every control period, six legs a tick.

The arithmetic is LegKinematics' plain-float chain walk and DLS step, operation for
operation (no fast-math, so no reassociation or fused multiply-add), so a compiled solve gives
the same floats as the Python one: walks stay identical to the last digit, not merely close.
A step that would push a joint past its limit leaves the kernel (`LIMITED`), for
LegKinematics' active-set re-solve; such steps are rare.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bt_probe.model import kinematics as _settings
from bt_probe.model.sym3_kernel import solve_sym3

# The solver settings, read once: numba takes globals as compile-time constants.
DAMPING = _settings._DAMPING
MAX_TASK_STEP = _settings._MAX_TASK_STEP
MAX_JOINT_STEP = _settings._MAX_JOINT_STEP
NULL_GAIN = _settings._NULL_GAIN
NULL_STEP = _settings._NULL_STEP
STALL_WINDOW = _settings._STALL_WINDOW

#: `dls` return codes: the attempt ended (converged, or out of iterations) ...
DONE = 0
#: ... stopped improving ...
STALLED = 1
#: ... or needs the active-set step LegKinematics takes at a joint limit.
LIMITED = 2


@numba.njit(cache=True, nogil=True)
def _frames(
    angles: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mount: np.ndarray,
    hip: np.ndarray,
    jp: np.ndarray,
    jw: np.ndarray,
    centres: np.ndarray,
    foot: np.ndarray,
) -> None:
    """Walk the chain at `angles` as LegKinematics._walk does: each joint's position and axis
    (into `jp`, `jw`, n x 3), the middle of each link (`centres`) and the foot (`foot`), in
    the body frame. `mount` rows are the leg frame's axes."""
    x0, x1, x2 = mount[0, 0], mount[0, 1], mount[0, 2]
    y0, y1, y2 = mount[1, 0], mount[1, 1], mount[1, 2]
    z0, z1, z2 = mount[2, 0], mount[2, 1], mount[2, 2]
    px, py, pz = hip[0], hip[1], hip[2]
    for i in range(angles.shape[0]):
        a = angles[i] + offsets[i]
        c, s = math.cos(a), math.sin(a)
        axis = axes[i]
        if axis == 2:  # yaw about z: x' = c x + s y, y' = c y - s x
            nx0, nx1, nx2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2
            y0, y1, y2 = c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
            x0, x1, x2 = nx0, nx1, nx2
            w0, w1, w2 = z0, z1, z2
        elif axis == 1:  # pitch about y: x' = c x - s z, z' = s x + c z
            nx0, nx1, nx2 = c * x0 - s * z0, c * x1 - s * z1, c * x2 - s * z2
            z0, z1, z2 = s * x0 + c * z0, s * x1 + c * z1, s * x2 + c * z2
            x0, x1, x2 = nx0, nx1, nx2
            w0, w1, w2 = y0, y1, y2
        else:  # roll about x: y' = c y + s z, z' = c z - s y
            ny0, ny1, ny2 = c * y0 + s * z0, c * y1 + s * z1, c * y2 + s * z2
            z0, z1, z2 = c * z0 - s * y0, c * z1 - s * y1, c * z2 - s * y2
            y0, y1, y2 = ny0, ny1, ny2
            w0, w1, w2 = x0, x1, x2
        jp[i, 0], jp[i, 1], jp[i, 2] = px, py, pz
        jw[i, 0], jw[i, 1], jw[i, 2] = w0, w1, w2
        h = 0.5 * links[i]
        centres[i, 0], centres[i, 1], centres[i, 2] = px + h * x0, py + h * x1, pz + h * x2
        link = links[i]
        px, py, pz = px + link * x0, py + link * x1, pz + link * x2
    foot[0], foot[1], foot[2] = px, py, pz


@numba.njit(cache=True, nogil=True)
def walk(
    angles: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mount: np.ndarray,
    hip: np.ndarray,
    foot: np.ndarray,
    jac: np.ndarray,
) -> None:
    """Foot position (into `foot`, 3) and Jacobian (into `jac`, 3 x n) of the chain at `angles`,
    as LegKinematics._walk computes them."""
    n = angles.shape[0]
    jp, jw, centres = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    _frames(angles, axes, offsets, links, mount, hip, jp, jw, centres, foot)
    px, py, pz = foot[0], foot[1], foot[2]
    for i in range(n):
        rx, ry, rz = px - jp[i, 0], py - jp[i, 1], pz - jp[i, 2]
        w0, w1, w2 = jw[i, 0], jw[i, 1], jw[i, 2]
        jac[0, i] = w1 * rz - w2 * ry
        jac[1, i] = w2 * rx - w0 * rz
        jac[2, i] = w0 * ry - w1 * rx


@numba.njit(cache=True, nogil=True)
def _dot(u: np.ndarray, v: np.ndarray) -> float:
    s = 0.0
    for i in range(u.shape[0]):
        s = s + u[i] * v[i]
    return s


@numba.njit(cache=True, nogil=True)
def dls(
    target: np.ndarray,
    angles: np.ndarray,
    state: np.ndarray,
    tol: float,
    max_iter: int,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mount: np.ndarray,
    hip: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rest: np.ndarray,
    foot: np.ndarray,
    jac: np.ndarray,
    err3: np.ndarray,
    pull: np.ndarray,
    dq: np.ndarray,
) -> int:
    """Iterate DLS on `angles` (in place) towards `target` until an attempt ends or a step hits
    a joint limit; returns DONE, STALLED or LIMITED.

    `state` is (iteration, error, best error, stall count), read and written, so a LIMITED
    attempt resumes where it left off. On return `foot` and `jac` hold the chain at `angles`;
    on LIMITED, `err3`, `pull` and `dq` hold the task error (capped), the null-space pull and
    the unlimited step, for the active-set re-solve.
    """
    n = angles.shape[0]
    tx, ty, tz = target[0], target[1], target[2]
    it = int(state[0])
    best_err = state[2]
    stall = int(state[3])
    lam2 = DAMPING * DAMPING
    moved = np.empty(n)
    y = np.empty(3)
    while True:
        walk(angles, axes, offsets, links, mount, hip, foot, jac)
        ex, ey, ez = tx - foot[0], ty - foot[1], tz - foot[2]
        err = math.sqrt(ex * ex + ey * ey + ez * ez)
        state[0], state[1] = it, err
        if err < tol or it == max_iter:
            return DONE
        if err < 0.98 * best_err:
            best_err, stall = err, 0
        else:
            stall += 1
            if stall >= STALL_WINDOW:
                state[2], state[3] = best_err, stall
                return STALLED
        scale = MAX_TASK_STEP / err if err > MAX_TASK_STEP else 1.0
        ex, ey, ez = ex * scale, ey * scale, ez * scale
        for i in range(n):
            pull[i] = min(max(NULL_GAIN * (rest[i] - angles[i]), -NULL_STEP), NULL_STEP)
        j0, j1, j2 = jac[0], jac[1], jac[2]
        a, b, c = _dot(j0, j0) + lam2, _dot(j0, j1), _dot(j0, j2)
        d, f = _dot(j1, j1) + lam2, _dot(j1, j2)
        g = _dot(j2, j2) + lam2
        r0, r1, r2 = ex - _dot(j0, pull), ey - _dot(j1, pull), ez - _dot(j2, pull)
        # J J^T + lambda^2 I is positive definite: its determinant is at least lambda^6
        if not solve_sym3(a, b, c, d, f, g, r0, r1, r2, 0.0, y):
            state[2], state[3] = best_err, stall
            return STALLED
        y0, y1, y2 = y[0], y[1], y[2]
        outside = False
        for i in range(n):
            dq[i] = j0[i] * y0 + j1[i] * y1 + j2[i] * y2 + pull[i]
            moved[i] = angles[i] + dq[i]
            if not lower[i] <= moved[i] <= upper[i]:
                outside = True
        if outside:
            err3[0], err3[1], err3[2] = ex, ey, ez
            state[2], state[3] = best_err, stall
            return LIMITED
        finish_step(angles, dq, lower, upper)
        it += 1


@numba.njit(cache=True, nogil=True)
def finish_step(angles: np.ndarray, dq: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    """angles += dq, the step scaled down to MAX_JOINT_STEP and the result clamped to the limits
    (in place), as LegKinematics finishes every step."""
    n = angles.shape[0]
    big = 0.0
    for i in range(n):
        big = max(big, abs(dq[i]))
    k = MAX_JOINT_STEP / big if big > MAX_JOINT_STEP else 1.0
    for i in range(n):
        step = dq[i] * k if big > MAX_JOINT_STEP else dq[i]
        angles[i] = min(max(angles[i] + step, lower[i]), upper[i])


# -- all legs at once (LegSet): one call a tick instead of one per leg ------------------------


@numba.njit(cache=True, nogil=True)
def ik_all(
    targets: np.ndarray,
    Q: np.ndarray,
    nj: np.ndarray,
    tol: float,
    max_iter: int,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rest: np.ndarray,
    errors: np.ndarray,
    iterations: np.ndarray,
) -> np.ndarray:
    """The warm-started attempt of every leg: `Q` (legs x joints, padded) is clamped to the
    limits and iterated in place towards `targets` (legs x 3). Returns per leg whether that
    attempt converged without meeting a limit; the others go to LegKinematics.ik."""
    legs = targets.shape[0]
    ok = np.zeros(legs, dtype=np.bool_)
    state = np.empty(4)
    foot = np.empty(3)
    err3 = np.empty(3)
    for i in range(legs):
        n = nj[i]
        q = Q[i, :n]
        lo, hi = lower[i, :n], upper[i, :n]
        for j in range(n):
            q[j] = min(max(q[j], lo[j]), hi[j])
        jac = np.empty((3, n))
        pull, dq = np.empty(n), np.empty(n)
        state[0], state[1], state[2], state[3] = 0.0, 0.0, math.inf, 0.0
        code = dls(
            targets[i], q, state, tol, max_iter, axes[i, :n], offsets[i, :n], links[i, :n],
            mounts[i], hips[i], lo, hi, rest[i, :n], foot, jac, err3, pull, dq,
        )  # fmt: skip
        errors[i] = state[1]
        iterations[i] = int(state[0])
        ok[i] = code == DONE and state[1] < tol
    return ok


@numba.njit(cache=True, nogil=True)
def feet_all(
    Q: np.ndarray,
    nj: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    feet: np.ndarray,
) -> None:
    """Every leg's foot position (into `feet`, legs x 3, body frame) at `Q`."""
    for i in range(Q.shape[0]):
        n = nj[i]
        jac = np.empty((3, n))
        walk(Q[i, :n], axes[i, :n], offsets[i, :n], links[i, :n], mounts[i], hips[i], feet[i], jac)


@numba.njit(cache=True, nogil=True)
def moment_all(
    Q: np.ndarray,
    nj: np.ndarray,
    masses: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    out: np.ndarray,
) -> None:
    """The legs' first moment of mass, sum of m_j c_j over every link (kg m, body frame,
    into `out`, 3), each link's mass at its middle as the URDF and gravity_torques have it."""
    out[0] = out[1] = out[2] = 0.0
    foot = np.empty(3)
    for i in range(Q.shape[0]):
        n = nj[i]
        jp, jw, cen = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        _frames(
            Q[i, :n],
            axes[i, :n],
            offsets[i, :n],
            links[i, :n],
            mounts[i],
            hips[i],
            jp,
            jw,
            cen,
            foot,
        )
        for j in range(n):
            m = masses[i, j]
            out[0] += m * cen[j, 0]
            out[1] += m * cen[j, 1]
            out[2] += m * cen[j, 2]


@numba.njit(cache=True, nogil=True)
def _gravity_torques(
    angles: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    masses: np.ndarray,
    mount: np.ndarray,
    hip: np.ndarray,
    g: np.ndarray,
    tau: np.ndarray,
) -> None:
    """LegKinematics.gravity_torques, into `tau`."""
    n = angles.shape[0]
    jp, jw, cen = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    foot = np.empty(3)
    _frames(angles, axes, offsets, links, mount, hip, jp, jw, cen, foot)
    gx, gy, gz = g[0], g[1], g[2]
    m_sum = mx = my = mz = 0.0
    for i in range(n - 1, -1, -1):
        m = masses[i]
        m_sum += m
        mx, my, mz = mx + m * cen[i, 0], my + m * cen[i, 1], mz + m * cen[i, 2]
        rx, ry, rz = mx - m_sum * jp[i, 0], my - m_sum * jp[i, 1], mz - m_sum * jp[i, 2]
        w0, w1, w2 = jw[i, 0], jw[i, 1], jw[i, 2]
        tau[i] = -(w0 * (ry * gz - rz * gy) + w1 * (rz * gx - rx * gz) + w2 * (rx * gy - ry * gx))


@numba.njit(cache=True, nogil=True)
def sense_all(
    Q: np.ndarray,
    TAU: np.ndarray,
    nj: np.ndarray,
    gain: np.ndarray,
    offset: np.ndarray,
    masses: np.ndarray,
    gravity: np.ndarray,
    use_gravity: bool,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    feet: np.ndarray,
    forces: np.ndarray,
) -> np.ndarray:
    """Every leg's foot position and the force its foot applies to the ground (into `feet`,
    `forces`, legs x 3, body frame) from joint angles `Q` and measured torques `TAU`, as
    LegKinematics.fk and foot_force give them. Returns per leg whether J J^T was singular
    (then that leg's force is for LegKinematics.foot_force's general solver)."""
    legs = Q.shape[0]
    singular = np.zeros(legs, dtype=np.bool_)
    for i in range(legs):
        n = nj[i]
        jac = np.empty((3, n))
        walk(Q[i, :n], axes[i, :n], offsets[i, :n], links[i, :n], mounts[i], hips[i], feet[i], jac)
        tau = np.empty(n)
        for j in range(n):
            tau[j] = gain[i, j] * TAU[i, j] + offset[i, j]
        if use_gravity:
            gt = np.empty(n)
            _gravity_torques(
                Q[i, :n], axes[i, :n], offsets[i, :n], links[i, :n], masses[i, :n], mounts[i],
                hips[i], gravity, gt,
            )  # fmt: skip
            for j in range(n):
                tau[j] = tau[j] - gt[j]
        j0, j1, j2 = jac[0], jac[1], jac[2]
        a, b, c = _dot(j0, j0), _dot(j0, j1), _dot(j0, j2)
        d, f = _dot(j1, j1), _dot(j1, j2)
        g = _dot(j2, j2)
        r0, r1, r2 = _dot(j0, tau), _dot(j1, tau), _dot(j2, tau)
        tiny = 1e-12 * max(a * d * g, 1e-300)
        singular[i] = not solve_sym3(a, b, c, d, f, g, r0, r1, r2, tiny, forces[i])
    return singular


@numba.njit(cache=True, nogil=True)
def torques_all(
    Q: np.ndarray,
    nj: np.ndarray,
    forces: np.ndarray,
    gain: np.ndarray,
    offset: np.ndarray,
    axes: np.ndarray,
    offsets: np.ndarray,
    links: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    TAU: np.ndarray,
) -> None:
    """What uncalibrated torque sensors report (into `TAU`, legs x joints) when each foot
    applies `forces` (legs x 3): LegKinematics.measured_torques_for_force for every leg."""
    foot = np.empty(3)
    for i in range(Q.shape[0]):
        n = nj[i]
        jac = np.empty((3, n))
        walk(Q[i, :n], axes[i, :n], offsets[i, :n], links[i, :n], mounts[i], hips[i], foot, jac)
        fx, fy, fz = forces[i, 0], forces[i, 1], forces[i, 2]
        for j in range(n):
            t = jac[0, j] * fx + jac[1, j] * fy + jac[2, j] * fz
            TAU[i, j] = (t - offset[i, j]) / gain[i, j]
