"""All legs of a robot as one set, for the per-tick work done on every leg at once (IK, foot
positions, foot forces, sensor torques) in one compiled call instead of six Python ones.

Each operation gives what LegKinematics gives leg by leg (`ik`, `fk`, `foot_force`,
`measured_torques_for_force`); a leg the compiled path cannot finish (an IK attempt that meets
a joint limit or fails, a singular leg's force) is handed to its LegKinematics.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from bt_probe.model.kinematics import LegKinematics, leg_kinematics
from bt_probe.model.robot_description import LegSpec, RobotDescription

FloatArray = np.ndarray


class LegSet:
    """The legs' chains and limits as padded (legs x joints) arrays; `nj` joints per leg."""

    def __init__(self, legs: Sequence[LegKinematics]) -> None:
        self.legs = list(legs)
        self.n = len(self.legs)
        self.nj = np.array([k.n for k in self.legs], dtype=np.int64)
        width = int(self.nj.max()) if self.n else 0
        self._uniform = bool(self.n) and bool((self.nj == width).all())

        def padded(get: str, fill: float = 0.0) -> np.ndarray:
            out = np.full((self.n, width), fill)
            for i, k in enumerate(self.legs):
                out[i, : k.n] = getattr(k, get)
            return out

        self.axes = np.zeros((self.n, width), dtype=np.int64)
        for i, k in enumerate(self.legs):
            self.axes[i, : k.n] = k._compiled[0]
        self.offsets, self.links = padded("offset"), padded("links")
        self.lower, self.upper, self.rest = padded("lower"), padded("upper"), padded("rest")
        self.gain, self.offset = padded("torque_gain", 1.0), padded("torque_offset")
        self.effort = np.full((self.n, width), np.inf)  # padding is never over its limit
        for i, k in enumerate(self.legs):
            self.effort[i, : k.n] = [j.effort for j in k.leg.joints]
        self.masses = np.zeros((self.n, width))
        for i, k in enumerate(self.legs):
            self.masses[i, : k.n] = k._masses
        self.mounts = np.array([k._compiled[3] for k in self.legs], dtype=float).reshape(-1, 3, 3)
        self.hips = np.array([k.hip for k in self.legs], dtype=float).reshape(-1, 3)
        self._width = width

    def _stack(self, rows: Sequence[np.ndarray]) -> np.ndarray:
        """Per-leg vectors as one C-contiguous float (legs x joints) array."""
        if self._uniform:
            return np.array(rows, dtype=float)
        out = np.zeros((self.n, self._width))
        for i, r in enumerate(rows):
            out[i, : len(r)] = r
        return out

    def _chain(self) -> tuple[np.ndarray, ...]:
        return self.axes, self.offsets, self.links, self.mounts, self.hips

    def ik(
        self, targets: np.ndarray, q0: Sequence[np.ndarray] | None, tol: float, max_iter: int = 100
    ) -> tuple[list[FloatArray], FloatArray]:
        """`LegKinematics.ik` of every leg (targets: legs x 3, body frame; q0: warm starts, or
        None for each leg's rest posture): the joint angles of each leg and the distance of
        each foot from its target (m)."""
        from bt_probe.model import leg_kernels as k  # numba loads on first use, not on import

        Q = self.rest.copy() if q0 is None else self._stack(q0)
        t = np.ascontiguousarray(targets, dtype=float)
        errors, iterations = np.empty(self.n), np.empty(self.n, dtype=np.int64)
        ok = k.ik_all(
            t, Q, self.nj, tol, max_iter, *self._chain(), self.lower, self.upper, self.rest,
            errors, iterations,
        )  # fmt: skip
        q = [Q[i, :n] for i, n in enumerate(self.nj.tolist())]
        for i in np.flatnonzero(~ok).tolist():
            res = self.legs[i].ik(t[i], None if q0 is None else q0[i], tol=tol, max_iter=max_iter)
            q[i], errors[i] = res.q, res.error
        return q, errors

    def feet(self, q: Sequence[np.ndarray]) -> np.ndarray:
        """Foot positions (legs x 3, body frame), as `LegKinematics.fk` gives them."""
        from bt_probe.model import leg_kernels as k

        feet = np.empty((self.n, 3))
        k.feet_all(self._stack(q), self.nj, *self._chain(), feet)
        return feet

    def worst_torques(self, tau: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Per leg, the calibrated joint torque (gain * tau + offset, N·m) of largest magnitude
        against its joint's effort limit, and that limit: measured `tau` checked for the
        over-torque alert."""
        torque = self.calibrated_torques(tau)
        worst = np.argmax(torque / self.effort, axis=1)
        rows = np.arange(self.n)
        return torque[rows, worst], self.effort[rows, worst]

    def stacked(self, rows: Sequence[np.ndarray]) -> np.ndarray:
        """Per-leg vectors (joint angles, torques) as one legs x joints array, padded with 0."""
        return self._stack(rows)

    def calibrated_torques(self, tau: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
        """|gain * tau + offset| (N·m, legs x joints): measured torques as the joints' effort
        limits are stated. `tau` may also be stacked rows (... x legs x joints)."""
        if isinstance(tau, np.ndarray) and tau.ndim >= 2:
            return np.abs(self.gain * tau + self.offset)
        return np.abs(self.gain * self._stack(list(tau)) + self.offset)

    def centres_of_mass(self, q: np.ndarray, body_mass: float) -> np.ndarray:
        """`centre_of_mass` of every configuration of `q` (rows x legs x joints), (rows x 3)."""
        from bt_probe.model import leg_kernels as k

        out = np.empty((len(q), 3))
        moment = np.empty(3)
        total = body_mass + float(self.masses.sum())
        chain = self._chain()
        for i in range(len(q)):
            k.moment_all(np.ascontiguousarray(q[i]), self.nj, self.masses, *chain, moment)
            out[i] = moment / total
        return out

    def centre_of_mass(self, q: Sequence[np.ndarray], body_mass: float) -> np.ndarray:
        """The whole robot's centre of mass (3, body frame): the body's mass at the body
        origin, each link's at its middle (the URDF's masses, `moment_all`)."""
        from bt_probe.model import leg_kernels as k

        moment = np.empty(3)
        k.moment_all(self._stack(q), self.nj, self.masses, *self._chain(), moment)
        return moment / (body_mass + float(self.masses.sum()))

    def sense(
        self, q: Sequence[np.ndarray], tau: Sequence[np.ndarray], gravity_body: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Foot positions and the forces the feet apply to the ground (both legs x 3, body
        frame) from joint angles and measured torques, as `fk` and `foot_force` give them."""
        from bt_probe.model import leg_kernels as k

        feet, forces = np.empty((self.n, 3)), np.empty((self.n, 3))
        g = np.zeros(3) if gravity_body is None else np.asarray(gravity_body, dtype=float)
        singular = k.sense_all(
            self._stack(q), self._stack(tau), self.nj, self.gain, self.offset, self.masses, g,
            gravity_body is not None, *self._chain(), feet, forces,
        )  # fmt: skip
        for i in np.flatnonzero(singular).tolist():
            forces[i] = self.legs[i].foot_force(q[i], tau[i], gravity_body=gravity_body)
        return feet, forces

    def measured_torques(self, q: Sequence[np.ndarray], forces: np.ndarray) -> list[np.ndarray]:
        """What uncalibrated torque sensors report when the feet apply `forces` (legs x 3),
        as `measured_torques_for_force` gives them leg by leg."""
        from bt_probe.model import leg_kernels as k

        tau = np.empty((self.n, self._width))
        k.torques_all(
            self._stack(q), self.nj, np.ascontiguousarray(forces, dtype=float), self.gain,
            self.offset, *self._chain(), tau,
        )  # fmt: skip
        return [tau[i, : leg.n].copy() for i, leg in enumerate(self.legs)]


@functools.lru_cache(maxsize=16)
def _leg_set(legs: tuple[LegSpec, ...]) -> LegSet:
    return LegSet([leg_kinematics(leg) for leg in legs])


def leg_set(desc: RobotDescription) -> LegSet:
    """The one LegSet of a robot description's legs (shared, like `leg_kinematics`)."""
    return _leg_set(tuple(desc.legs))
