"""Leg kinematics: forward kinematics, analytic Jacobian, damped-least-squares IK, foot forces.

Convention (all results in the BODY frame: x forward, y left, z up):
    The leg frame sits at `hip`, rotated by `mount_yaw` about body z. Walking the chain, each
    joint rotates the current frame about its own axis (yaw = z, roll = x, pitch = y of the
    current frame) by q + offset, then translates by `link` along the current x. Rotations are
    right-handed, so a positive pitch turns x towards -z (the foot goes down). The foot is the
    frame origin after the last link.

Force sign: `foot_force` returns the force the foot APPLIES TO THE GROUND, so a loaded standing
foot has F_z < 0, and the true joint torques holding it are tau = J^T F. Link weights are left
out unless asked for: `gravity_torques` gives the torques that hold the leg's own links (each
joint's `mass` at the middle of its link), and `foot_force(..., gravity_body=g)` subtracts them
first, for a physical robot whose motors carry the legs' weight as well as the foot's load.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bt_probe.model.robot_description import LegSpec

FloatArray = NDArray[np.float64]

_AXIS_INDEX = {"roll": 0, "pitch": 1, "yaw": 2}
# For a rotation about axis k, the plane (u, v) it turns, positive from u towards v.
_PLANE = ((1, 2), (2, 0), (0, 1))

# Solver settings: internal numerics, not robot facts, so they live here rather than in the file.
_DAMPING = 1e-3  # m: DLS damping lambda (Buss); small against the leg's singular values (~0.1 m).
_MAX_TASK_STEP = 0.05  # m: a far target is approached in steps no longer than this.
_MAX_JOINT_STEP = 0.5  # rad: the largest joint change one iteration may make.
_NULL_GAIN = 0.2  # fraction of (rest - q) pulled back per iteration, in the task null space.
_NULL_STEP = 0.02  # rad: cap on that pull per joint and iteration (keeps its side effect small).
_STALL_WINDOW = 8  # iterations without a 2 % improvement end an attempt early.
_SEED_TABLE_SIZE = 4096  # postures sampled once per leg; restarts start from the nearest feet.
_SEED_TABLE_SEED = 20240611  # fixed: restarts, like everything else, are deterministic.
_N_RESTARTS = 8  # restart attempts after a failed warm start.
_RECENT_CHAINS = 8  # chains remembered per leg (see LegKinematics._chain)

#: An IK solution further than this from its target counts as a workspace violation (m).
IK_TOLERANCE = 2e-3
#: How closely IK solves each foot target (m): well under the backends' contact tolerances.
IK_SOLVE_TOLERANCE = 1e-5


@dataclass(frozen=True)
class IKResult:
    """The outcome of one inverse-kinematics solve.

    Attributes:
        q: joint angles (rad), always within the joint limits.
        error: distance (m) between the reached foot position and the target.
        converged: whether `error` is below the requested tolerance.
        iterations: total solver iterations spent, restarts included.
    """

    q: FloatArray
    error: float
    converged: bool
    iterations: int = 0


def _dls_step(J: FloatArray, e: FloatArray, z: FloatArray) -> FloatArray:
    """Damped least-squares step for task error `e`, plus `z` projected into the null space.

    dq = J^T (J J^T + lambda^2 I)^-1 (e - J z) + z, with the 3x3 solve done in closed form
    (it is the hot path of every control tick).
    """
    A = (J @ J.T).tolist()
    lam2 = _DAMPING * _DAMPING
    a, b, c = A[0][0] + lam2, A[0][1], A[0][2]
    d, f = A[1][1] + lam2, A[1][2]
    g = A[2][2] + lam2
    r0, r1, r2 = (e - J @ z).tolist()
    # Inverse of the symmetric matrix [[a, b, c], [b, d, f], [c, f, g]] by cofactors.
    c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
    c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    y = np.array(
        (
            (c00 * r0 + c01 * r1 + c02 * r2) / det,
            (c01 * r0 + c11 * r1 + c12 * r2) / det,
            (c02 * r0 + c12 * r1 + c22 * r2) / det,
        )
    )
    return J.T @ y + z


def _least_squares_force(J: FloatArray, tau: FloatArray) -> FloatArray | None:
    """F minimising |J^T F - tau| for a 3 x n Jacobian of full row rank: (J J^T)^-1 J tau,
    the 3 x 3 solve in closed form (the hot path of sensing); None when J J^T is singular."""
    A = (J @ J.T).tolist()
    r0, r1, r2 = (J @ tau).tolist()
    a, b, c = A[0]
    d, f = A[1][1], A[1][2]
    g = A[2][2]
    c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
    c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    if not abs(det) > 1e-12 * max(a * d * g, 1e-300):
        return None
    return np.array(
        (
            (c00 * r0 + c01 * r1 + c02 * r2) / det,
            (c01 * r0 + c11 * r1 + c12 * r2) / det,
            (c02 * r0 + c12 * r1 + c22 * r2) / det,
        )
    )


def workspace_radius(leg: LegSpec, dz: float, margin: float) -> float:
    """Radius (m) of the leg's workspace circle on a plane `dz` below/above the hip.

    The reach sphere cut by the support plane, shrunk by `margin`; 0 when the plane is out of
    reach. Used for the W_ci circles of the allowable region (paper Eq. 1).
    """
    s = leg.reach * leg.reach - dz * dz
    if s <= 0.0:
        return 0.0
    return max(0.0, math.sqrt(s) - margin)


@functools.lru_cache(maxsize=64)
def leg_kinematics(leg: LegSpec) -> LegKinematics:
    """The one LegKinematics of a leg description, shared by the Robot and the backends so that
    a posture's chain is walked once per tick, whoever asks."""
    return LegKinematics(leg)


class _Chain:
    """One posture's foot position (body frame) and Jacobian rows, as plain floats; the
    Jacobian as a read-only array on first request."""

    __slots__ = ("_array", "foot", "rows")

    def __init__(
        self, foot: tuple[float, float, float], rows: tuple[tuple[float, ...], ...]
    ) -> None:
        self.foot = foot
        self.rows = rows
        self._array: FloatArray | None = None

    def jacobian(self) -> FloatArray:
        if self._array is None:
            J = np.array(self.rows)
            J.flags.writeable = False
            self._array = J
        return self._array


class LegKinematics:
    """Kinematics of one serial leg, generic in the number and kind of joints.

    Attributes:
        leg: the leg description.
        n: number of joints.
        hip: position of the first joint in the body frame (3,).
        lower, upper: joint limits (n,).
        rest: rest posture (n,), the IK start guess and null-space bias.
    """

    def __init__(self, leg: LegSpec) -> None:
        self.leg = leg
        self.n = leg.n_joints
        self.hip: FloatArray = np.array(leg.hip, dtype=float)
        self.lower: FloatArray = np.array([j.lower for j in leg.joints], dtype=float)
        self.upper: FloatArray = np.array([j.upper for j in leg.joints], dtype=float)
        self.rest: FloatArray = np.array([j.rest for j in leg.joints], dtype=float)
        self.offset: FloatArray = np.array([j.offset for j in leg.joints], dtype=float)
        self.links: FloatArray = np.array([j.link for j in leg.joints], dtype=float)
        self.torque_gain: FloatArray = np.array([j.torque_gain for j in leg.joints], dtype=float)
        self.torque_offset: FloatArray = np.array(
            [j.torque_offset for j in leg.joints], dtype=float
        )
        self._axes = tuple(_AXIS_INDEX[j.axis] for j in leg.joints)
        self._joint_data = tuple(
            zip(self._axes, self.offset.tolist(), self.links.tolist(), strict=True)
        )
        c, s = math.cos(leg.mount_yaw), math.sin(leg.mount_yaw)
        # Columns of the mount rotation (leg frame axes in the body frame).
        self._mount = ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))
        self._hip = tuple(self.hip.tolist())
        self._table: tuple[FloatArray, FloatArray] | None = None
        self._masses = tuple(float(j.mass) for j in leg.joints)
        #: The last few chains walked, by joint angles: within a tick IK's last iterate, the
        #: backend's FK and torques and the Robot's sensing all ask for the same posture.
        self._recent: dict[tuple[float, ...], _Chain] = {}
        self._lower, self._upper = tuple(self.lower.tolist()), tuple(self.upper.tolist())
        self._rest = tuple(self.rest.tolist())
        #: The chain and limits as leg_kernels.dls takes them (after `target, angles, state, tol,
        #: max_iter`).
        self._compiled = (
            np.array(self._axes, dtype=np.int64),
            self.offset,
            self.links,
            np.array(self._mount, dtype=float),
            self.hip,
            self.lower,
            self.upper,
            self.rest,
        )

    # ------------------------------------------------------------------ forward kinematics

    def _walk(self, angles: tuple[float, ...]) -> _Chain:
        """Foot position and Jacobian rows for `angles`, walking the chain once in plain
        floats, or recalled when the same angles were asked for lately."""
        recent = self._recent.get(angles)
        if recent is not None:
            return recent
        x, y, z = self._mount
        px, py, pz = self._hip
        joints: list[tuple[float, float, float, tuple[float, float, float]]] = []
        for (axis, off, link), qi in zip(self._joint_data, angles, strict=True):
            a = qi + off
            c, s = math.cos(a), math.sin(a)
            if axis == 2:  # yaw about z: x' = c x + s y, y' = -s x + c y
                x, y = (
                    (c * x[0] + s * y[0], c * x[1] + s * y[1], c * x[2] + s * y[2]),
                    (c * y[0] - s * x[0], c * y[1] - s * x[1], c * y[2] - s * x[2]),
                )
                w = z
            elif axis == 1:  # pitch about y: x' = c x - s z, z' = s x + c z
                x, z = (
                    (c * x[0] - s * z[0], c * x[1] - s * z[1], c * x[2] - s * z[2]),
                    (s * x[0] + c * z[0], s * x[1] + c * z[1], s * x[2] + c * z[2]),
                )
                w = y
            else:  # roll about x: y' = c y + s z, z' = -s y + c z
                y, z = (
                    (c * y[0] + s * z[0], c * y[1] + s * z[1], c * y[2] + s * z[2]),
                    (c * z[0] - s * y[0], c * z[1] - s * y[1], c * z[2] - s * y[2]),
                )
                w = x
            joints.append((px, py, pz, w))
            px, py, pz = px + link * x[0], py + link * x[1], pz + link * x[2]
        j0, j1, j2 = [], [], []
        for jx, jy, jz, w in joints:
            rx, ry, rz = px - jx, py - jy, pz - jz
            j0.append(w[1] * rz - w[2] * ry)
            j1.append(w[2] * rx - w[0] * rz)
            j2.append(w[0] * ry - w[1] * rx)
        chain = _Chain((px, py, pz), (tuple(j0), tuple(j1), tuple(j2)))
        if len(self._recent) >= _RECENT_CHAINS:
            del self._recent[next(iter(self._recent))]
        self._recent[angles] = chain
        return chain

    def _chain(self, q: FloatArray) -> tuple[tuple[float, float, float], FloatArray]:
        """Foot position and the analytic Jacobian (read-only array) for joint angles `q`."""
        chain = self._walk(tuple(q.tolist()))
        return chain.foot, chain.jacobian()

    def fk(self, q: ArrayLike) -> FloatArray:
        """Foot position (3,) in the body frame for joint angles `q` (n,)."""
        return np.array(self._chain(np.asarray(q, dtype=float))[0])

    def fk_many(self, Q: ArrayLike) -> FloatArray:
        """Foot positions (m, 3) for many joint vectors `Q` (m, n), vectorised over rows."""
        Q = np.asarray(Q, dtype=float)
        m = Q.shape[0]
        R = np.broadcast_to(np.array(self._mount).T, (m, 3, 3)).copy()
        p = np.broadcast_to(self.hip, (m, 3)).copy()
        for i, (axis, off, link) in enumerate(self._joint_data):
            a = Q[:, i] + off
            c, s = np.cos(a), np.sin(a)
            rot = np.zeros((m, 3, 3))
            u, v = _PLANE[axis]
            rot[:, axis, axis] = 1.0
            rot[:, u, u] = c
            rot[:, v, v] = c
            rot[:, v, u] = s
            rot[:, u, v] = -s
            R = R @ rot
            p = p + link * R[:, :, 0]
        return p

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Analytic position Jacobian d(foot)/dq (3, n) in the body frame."""
        return self._chain(np.asarray(q, dtype=float))[1]

    def fk_jacobian(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Foot position (3,) and Jacobian (3, n) from one walk of the chain."""
        p, J = self._chain(np.asarray(q, dtype=float))
        return np.array(p), J

    # ------------------------------------------------------------------ inverse kinematics

    def ik(
        self,
        target: ArrayLike,
        q0: ArrayLike | None = None,
        *,
        tol: float = 1e-4,
        max_iter: int = 100,
    ) -> IKResult:
        """Joint angles that put the foot at `target` (body frame), within the joint limits.

        Damped least squares (Buss) with joint-limit clamping, warm-started from `q0` (default
        `rest`); redundant legs are pulled towards `rest` in the task null space so the answer
        is deterministic and the posture stays sane. When the warm start fails (a local minimum
        at a limit) for a target within `reach` of the hip, deterministic restarts from stored
        postures whose feet lie nearest the target are tried, and the best result is returned.

        Args:
            target: foot position (3,) in the body frame (m).
            q0: start guess (n,); clipped to the limits. Default: `rest`.
            tol: position tolerance (m) for convergence.
            max_iter: iteration budget of each attempt.

        Returns:
            The IKResult; `converged` is False when no attempt reached `tol` (then `q` is the
            best found).
        """
        t = np.asarray(target, dtype=float)
        start = self._rest if q0 is None else np.asarray(q0, dtype=float).tolist()
        bounds = zip(start, self._lower, self._upper, strict=True)
        best = self._solve(t, tuple(min(max(a, lo), hi) for a, lo, hi in bounds), tol, max_iter)
        if best.converged or float(np.linalg.norm(t - self.hip)) > self.leg.reach:
            # Beyond `reach` nothing is promised: no restarts, so a target past the workspace
            # edge costs one attempt per tick, not many.
            return best
        total = best.iterations
        for seed in self._restart_seeds(t):
            result = self._solve(t, tuple(seed.tolist()), tol, max_iter)
            total += result.iterations
            if result.error < best.error:
                best = result
            if best.converged:
                break
        return IKResult(best.q, best.error, best.converged, total)

    def _solve(
        self, target: FloatArray, angles: tuple[float, ...], tol: float, max_iter: int
    ) -> IKResult:
        """One DLS attempt from `angles` (already within limits), compiled (`leg_kernels`): a
        few iterations per leg and tick, the hot path of every control period. A step that
        meets a joint limit comes back here for the active-set re-solve."""
        from bt_probe.model import leg_kernels as k  # numba loads on the first solve, not on import

        q = np.array(angles, dtype=float)
        state = np.array([0.0, 0.0, math.inf, 0.0])
        foot, jac = np.empty(3), np.empty((3, self.n))
        err3, pull, dq = np.empty(3), np.empty(self.n), np.empty(self.n)
        t = np.ascontiguousarray(target, dtype=float)
        lower, upper = self.lower, self.upper
        while True:
            code = k.dls(t, q, state, tol, max_iter, *self._compiled, foot, jac, err3, pull, dq)
            if code != k.LIMITED:
                break
            step = self._limited_step(q.copy(), jac.copy(), err3.copy(), pull.copy(), dq.copy())
            k.finish_step(q, step, lower, upper)
            state[0] += 1.0
        self._remember(tuple(q.tolist()), foot, jac)
        err = float(state[1])
        return IKResult(q, err, code == k.DONE and err < tol, int(state[0]))

    def _remember(self, angles: tuple[float, ...], foot: FloatArray, jac: FloatArray) -> None:
        """Keep a chain the compiled solver walked, as `_walk` keeps its own."""
        if angles in self._recent:
            return
        if len(self._recent) >= _RECENT_CHAINS:
            del self._recent[next(iter(self._recent))]
        rows = jac.tolist()
        self._recent[angles] = _Chain(
            tuple(foot.tolist()), (tuple(rows[0]), tuple(rows[1]), tuple(rows[2]))
        )

    def _limited_step(
        self, q: FloatArray, J: FloatArray, e: FloatArray, pull: FloatArray, dq: FloatArray
    ) -> FloatArray:
        """Re-solve a step without the joints that sit at a limit and would be pushed past it.

        A small active set: the task is redistributed over the joints that can still move,
        instead of being clamped away (the clamp after the step handles the rest).
        """
        lower, upper = self.lower, self.upper
        free = np.ones(self.n, dtype=bool)
        at_lower = q <= lower + 1e-12
        at_upper = q >= upper - 1e-12
        for _ in range(self.n):
            stuck = free & ((at_lower & (dq < 0.0)) | (at_upper & (dq > 0.0)))
            if not stuck.any() or stuck.sum() >= free.sum():
                break
            free &= ~stuck
            dq = np.zeros(self.n)
            dq[free] = _dls_step(J[:, free], e, pull[free])
        return dq

    def _seed_table(self) -> tuple[FloatArray, FloatArray]:
        """Deterministic postures spread over the joint box and their feet, built on first use."""
        if self._table is None:
            rng = np.random.default_rng(_SEED_TABLE_SEED)
            Q = self.lower + rng.random((_SEED_TABLE_SIZE, self.n)) * (self.upper - self.lower)
            self._table = (Q, self.fk_many(Q))
        return self._table

    def _heading(self, q: FloatArray, target: FloatArray) -> FloatArray:
        """`q` with its first joint turned so the foot points at `target` around that axis."""
        u, v = _PLANE[self._axes[0]]
        R = np.array(self._mount).T
        local_f = R.T @ (self.fk(q) - self.hip)
        local_t = R.T @ (target - self.hip)
        if min(math.hypot(local_t[u], local_t[v]), math.hypot(local_f[u], local_f[v])) < 1e-6:
            return q
        turn = math.atan2(local_t[v], local_t[u]) - math.atan2(local_f[v], local_f[u])
        turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
        out = q.copy()
        out[0] = min(max(q[0] + turn, self.lower[0]), self.upper[0])
        return out

    def _restart_seeds(self, target: FloatArray) -> list[FloatArray]:
        """Restart postures for `target`: rest turned towards it, then the table's nearest feet."""
        Q, P = self._seed_table()
        d2 = np.sum((P - target) ** 2, axis=1)
        nearest = np.argpartition(d2, _N_RESTARTS)[:_N_RESTARTS]
        nearest = nearest[np.argsort(d2[nearest])]
        return [self._heading(self.rest, target), *(Q[i] for i in nearest)]

    # ------------------------------------------------------------------ statics

    def calibrate(self, tau_measured: ArrayLike) -> FloatArray:
        """True joint torques from measured ones: gain * tau_measured + offset, per joint."""
        return self.torque_gain * np.asarray(tau_measured, dtype=float) + self.torque_offset

    def foot_force(
        self, q: ArrayLike, tau_measured: ArrayLike, *, gravity_body: ArrayLike | None = None
    ) -> FloatArray:
        """Force (3,) the foot applies to the ground, from measured joint torques (N).

        Calibrates the torques, then solves tau = J^T F in the least-squares sense,
        F = pinv(J^T) tau (the paper's inverse Jacobian by least squares; for a redundant leg
        the torque components J^T cannot produce are ignored). A loaded standing foot pushes
        down, so its F_z < 0.

        Args:
            q: joint angles (n,).
            tau_measured: joint torques as the sensors report them (n,).
            gravity_body: the gravity acceleration (3,) in the body frame (m/s^2, e.g.
                (0, 0, -9.81) for a level body). When given, the torques that hold the leg's
                own links (`gravity_torques`) are subtracted before the solve; when None
                (the default) link weights are ignored.
        """
        tau = self.calibrate(tau_measured)
        if gravity_body is not None:
            tau = tau - self.gravity_torques(q, gravity_body)
        J = self.jacobian(q)
        force = _least_squares_force(J, tau)
        if force is None:  # a singular leg (J J^T not invertible): the general solver
            return np.asarray(np.linalg.lstsq(J.T, tau, rcond=None)[0], np.float64)
        return force

    def gravity_torques(self, q: ArrayLike, gravity_body: ArrayLike) -> FloatArray:
        """Static joint torques (n,) that hold the leg's own links still against gravity.

        Each joint's `mass` is the link after it, with its centre at the middle of that link
        (joint to next joint, or to the foot). The torque the motor of joint i applies is
        tau_i = -w_i . ((sum_j>=i m_j c_j - M_i p_i) x g), with w_i, p_i the joint's axis and
        position, c_j the link centres, M_i the mass beyond joint i and g = `gravity_body`,
        all in the body frame: the same sign as `torques_for_force`, so a physical leg's
        torques are tau = J^T F + gravity_torques.

        Args:
            q: joint angles (n,).
            gravity_body: the gravity acceleration (3,) in the body frame (m/s^2).
        """
        gx, gy, gz = (float(v) for v in np.asarray(gravity_body, dtype=float))
        x, y, z = self._mount
        px, py, pz = self._hip
        joints: list[tuple[float, float, float, tuple[float, float, float]]] = []
        centres: list[tuple[float, float, float]] = []
        qs = np.asarray(q, dtype=float).tolist()
        for (axis, off, link), qi in zip(self._joint_data, qs, strict=True):
            a = qi + off
            c, s = math.cos(a), math.sin(a)
            if axis == 2:  # yaw, as in _chain
                x, y = (
                    (c * x[0] + s * y[0], c * x[1] + s * y[1], c * x[2] + s * y[2]),
                    (c * y[0] - s * x[0], c * y[1] - s * x[1], c * y[2] - s * x[2]),
                )
                w = z
            elif axis == 1:  # pitch
                x, z = (
                    (c * x[0] - s * z[0], c * x[1] - s * z[1], c * x[2] - s * z[2]),
                    (s * x[0] + c * z[0], s * x[1] + c * z[1], s * x[2] + c * z[2]),
                )
                w = y
            else:  # roll
                y, z = (
                    (c * y[0] + s * z[0], c * y[1] + s * z[1], c * y[2] + s * z[2]),
                    (c * z[0] - s * y[0], c * z[1] - s * y[1], c * z[2] - s * y[2]),
                )
                w = x
            joints.append((px, py, pz, w))
            h = 0.5 * link
            centres.append((px + h * x[0], py + h * x[1], pz + h * x[2]))
            px, py, pz = px + link * x[0], py + link * x[1], pz + link * x[2]
        tau = np.empty(self.n)
        # Walk back from the foot: the mass and first moment of everything beyond joint i.
        m_sum = mx = my = mz = 0.0
        for i in range(self.n - 1, -1, -1):
            m = self._masses[i]
            cx, cy, cz = centres[i]
            m_sum += m
            mx, my, mz = mx + m * cx, my + m * cy, mz + m * cz
            jx, jy, jz, w = joints[i]
            rx, ry, rz = mx - m_sum * jx, my - m_sum * jy, mz - m_sum * jz
            # -(w . (r x g))
            tau[i] = -(
                w[0] * (ry * gz - rz * gy) + w[1] * (rz * gx - rx * gz) + w[2] * (rx * gy - ry * gx)
            )
        return tau

    def torques_for_force(self, q: ArrayLike, force: ArrayLike) -> FloatArray:
        """True joint torques (n,) that make the foot apply `force` (3,) to the ground: J^T F."""
        return self.jacobian(q).T @ np.asarray(force, dtype=float)

    def measured_torques_for_force(self, q: ArrayLike, force: ArrayLike) -> FloatArray:
        """What an uncalibrated torque sensor reports for foot force `force`: inverse calibration.

        The kinematic backend uses it so that `foot_force` (which calibrates) recovers `force`.
        """
        tau = self.torques_for_force(q, force)
        return (tau - self.torque_offset) / self.torque_gain
