"""The Robot facade: task-space commands in, joint targets out, foot forces back.

Behaviours command where the body and each foot should be (world frame). Once per control
period the facade solves IK for every leg, hands the joint targets to the backend, and after
the backend steps it turns the sensed joint torques into foot forces, F = (J^T)^+ tau. Its
body pose is the commanded one: a position-controlled crawl has no better estimate.
"""

from __future__ import annotations

import numpy as np

from bt_probe.model.kinematics import (
    IK_SOLVE_TOLERANCE,
    IK_TOLERANCE,
    leg_kinematics,
    workspace_radius,
)
from bt_probe.model.leg_set import leg_set
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.robot.backend import Backend, Sensing
from bt_probe.walk.force_model import plane_fit, predicted_forces


class Robot:
    """A legged robot as the behaviours see it, over any backend."""

    def __init__(self, desc: RobotDescription, backend: Backend) -> None:
        self.desc = desc
        self.backend = backend
        self.legs = [leg_kinematics(leg) for leg in desc.legs]
        self.leg_set = leg_set(desc)
        self.names = desc.leg_names
        self.n = len(self.legs)
        self.hips = np.array([k.hip for k in self.legs])
        self.body = Pose(0.0, 0.0, desc.stance.body_height)
        self.feet = np.zeros((self.n, 3))
        self.stance = np.ones(self.n, dtype=bool)
        self.q = [k.rest.copy() for k in self.legs]
        self.ik_error = np.zeros(self.n)
        self.sensed: Sensing | None = None
        self.loads = np.zeros(self.n)
        self.feet_measured = np.zeros((self.n, 3))
        self._planned = self.feet.copy()
        #: Height corrections (m, world z) of the stance feet from load levelling.
        self.level = np.zeros(self.n)
        # A physical backend's joint torques also hold up the legs' own links.
        self._link_weights = bool(getattr(backend, "link_weights", False))
        #: N, the noise of one sensed foot force: none where the backend senses exactly (a
        #: simulator's `exact_forces`), else the robot file's `control.force_noise`
        self.force_noise = 0.0 if getattr(backend, "exact_forces", False) else desc.force_noise

    # -- set-up and the control cycle -------------------------------------------------------

    @property
    def weight(self) -> float:
        return self.desc.weight

    @property
    def time(self) -> float:
        return self.backend.time

    def index(self, leg: str) -> int:
        return self.desc.leg_index(leg)

    def start(self, body: Pose, feet_xy: np.ndarray) -> None:
        """Stand at `body` with the feet on the support plane (z = 0) at `feet_xy`."""
        self.body = body
        self.feet = np.column_stack([feet_xy, np.zeros(self.n)])
        self._planned = self.feet.copy()
        self._solve_ik(cold=True)
        self.backend.start(self.desc, body, [q.copy() for q in self.q])
        self.sense()

    def _solve_ik(self, cold: bool = False) -> None:
        feet = self.feet.copy()
        feet[:, 2] += self.level
        targets = self.body.to_body(feet)
        self.q, self.ik_error = self.leg_set.ik(
            targets, None if cold else self.q, IK_SOLVE_TOLERANCE
        )

    def apply(self) -> None:
        """Solve IK for the present commands and send the joint targets to the backend."""
        self._level_loads()
        self._solve_ik()
        self.backend.command([q.copy() for q in self.q], self.body)

    def _level_loads(self) -> None:
        """Move stance feet up or down so the measured loads follow the force model.

        Four or more feet on the ground share the weight in a way the geometry does not fix:
        with stiff position-controlled legs it follows millimetres of foot height, not the
        minimum-norm split that posing plans with, so a foot can carry far more than predicted.
        Each period, the part of the load error that only redistributes load (its projection
        onto the null space of the equilibrium equations: no change of total force or moment,
        so a CoM estimate that is off cannot make this fight gravity) is taken back by
        `load_levelling_gain`, through the leg stiffness, within `load_levelling_limit`; an
        unloaded stance foot is never lowered.
        """
        m = self.desc.motion
        st = np.flatnonzero(self.stance)
        self.level[~self.stance] = 0.0
        if m.load_levelling_gain <= 0.0 or st.size < 4:
            return
        from bt_probe.robot.levelling_kernel import level_step  # numba loads on first use

        cx, cy = self.body.x, self.body.y
        feet_xy = np.ascontiguousarray(self.feet[:, :2])
        if level_step(
            feet_xy, self.stance, self.loads, cx, cy, self.weight, m.contact_force,
            m.load_levelling_gain, self.desc.stance.leg_stiffness, m.load_levelling_limit,
            self.level,
        ):  # fmt: skip
            return
        # the general solvers: feet in a line, or a split that is not the first guess
        touching = np.flatnonzero(~self.stance & (self.loads >= m.contact_force))
        feet = np.vstack([self.feet[st, :2], self.feet[touching, :2]])
        fixed = {st.size + k: float(self.loads[j]) for k, j in enumerate(touching)}
        predicted = predicted_forces(self.body.xy, feet, self.weight, fixed)[: st.size]
        error = (self.loads[st] - predicted).tolist()
        xs, ys = self.feet[st, 0].tolist(), self.feet[st, 1].tolist()
        # take away the part of the error that changes total force or moment
        lam = plane_fit(xs, ys, error)
        if lam is None:  # feet in a line: the general solver
            rows = np.vstack([np.ones(st.size), self.feet[st, 0], self.feet[st, 1]])
            err = np.asarray(error)
            lam = tuple(np.linalg.lstsq(rows @ rows.T, rows @ err, rcond=None)[0].tolist())
        l0, l1, l2 = lam
        redistributing = [e - (l0 + l1 * x + l2 * y) for e, x, y in zip(error, xs, ys, strict=True)]
        step = m.load_levelling_gain * np.array(redistributing) / self.desc.stance.leg_stiffness
        # A stance foot that carries nothing may stand over a hole: never lower it to look
        # for ground (that would hide the hole from the fall check and from the walk).
        unloaded = self.loads[st] < m.contact_force
        step[unloaded] = np.maximum(step[unloaded], 0.0)
        lim = m.load_levelling_limit
        self.level[st] = np.clip(self.level[st] + step, -lim, lim)

    def step(self) -> None:
        """Advance the backend one control period and read the robot back."""
        self.backend.step()
        self.sense()

    def sense(self) -> Sensing:
        """Read joints; estimate each foot's vertical load and measured position."""
        s = self.backend.sense()
        self.sensed = s
        rot = self.body.rotation()
        gravity = rot.T @ np.array([0.0, 0.0, -self.desc.gravity]) if self._link_weights else None
        feet, forces = self.leg_set.sense(s.q, s.tau, gravity)
        # A foot pushes down on the ground; the load it carries is the reaction's z (the body
        # is level: its z is the world's).
        self.loads[:] = -forces[:, 2]
        self.feet_measured = self.body.to_world(feet)
        return s

    # -- commands ---------------------------------------------------------------------------

    def set_body_xy(self, xy: np.ndarray) -> None:
        self.body = self.body.with_xy(xy)

    def set_foot(self, index: int, p_world: np.ndarray) -> None:
        self.feet[index] = p_world

    def plan_foot(self, index: int, p_world: np.ndarray) -> None:
        """Record where a foot is meant to be, for the re-positioning after posing."""
        self._planned[index] = p_world

    def reposition_feet(self, gain: float) -> None:
        """Sec. VI-B: after posing, move each stance foot's command towards where the foot
        actually is, along the line to its intended position, by `gain` times the error."""
        for i in np.flatnonzero(self.stance):
            error = self._planned[i] - self.feet_measured[i]
            error[2] = 0.0  # never lift a stance foot
            self.feet[i] = self._planned[i] - gain * error

    # -- geometry the behaviours need -------------------------------------------------------

    def feet_xy(self) -> np.ndarray:
        return self.feet[:, :2].copy()

    def shoulders_xy(self) -> np.ndarray:
        """Body-origin-to-shoulder vectors in the world frame (n x 2)."""
        return (self.hips @ self.body.rotation().T)[:, :2]

    def workspace_radii(self, feet: np.ndarray | None = None) -> np.ndarray:
        """Projected reach of each leg on the support plane, less the margin (n,)."""
        f = self.feet if feet is None else feet
        dz = self.body.z + self.hips[:, 2] - f[:, 2]
        margin = self.desc.stance.workspace_margin
        return np.array(
            [workspace_radius(leg.leg, float(dz[i]), margin) for i, leg in enumerate(self.legs)]
        )

    def reachable(self, index: int, p_world: np.ndarray) -> bool:
        """Whether leg `index` can put its foot at `p_world` with the body where it is now."""
        target = self.body.to_body(np.asarray(p_world, dtype=float).reshape(1, 3))[0]
        res = self.legs[index].ik(target, self.q[index], tol=IK_SOLVE_TOLERANCE)
        return bool(res.error <= IK_TOLERANCE)

    def workspace_violations(self) -> list[int]:
        """Legs whose last IK solution missed its target (unreachable or at a joint limit)."""
        return [int(i) for i in np.flatnonzero(self.ik_error > IK_TOLERANCE)]
