"""The servo emulator's joints as a simulated robot's: servo goals in, simulated readings out.

`PhysicsJoints` owns a physics backend (PyBullet, built by the emulator's entry point) with the
robot standing where a walk on the same testbed starts (`gait.start_pose`), and gives the
`ServoBus` what its `Joints` hook asks for:

- `apply_goals`: every servo's goal becomes its joint's target, q = direction * (raw - zero) *
  2π / 4096 (rad), rate-limited by the servo's profile speed as a servo's trajectory generator
  does; a servo without torque is limp (motor force 0, `set_limp`) and its target follows the
  joint, so torque coming back holds it where it is. Then one control period of physics
  (`backend.step()`): the lock-step clock of a hardware-in-the-loop walk.
- `present`: after each period, position = zero + direction * q * 4096 / 2π (counts), speed =
  the position change over the period (counts/s, a servo's velocity reading is filtered
  too) and current = direction * tau / kt (mA), with tau the backend's sensed torque, which
  includes holding up the legs' own links (`link_weights`), as a real servo's current does.
- `truth_record`: ground truth for tests (fall, collapses, body pose, sim time), JSON-ready.

This module is core: it never imports a backend. The backend is handed in, built by the
emulator's `main()` (the runner-layer program), which imports PyBullet lazily.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from bt_probe.dxl.joints import JointGoal
from bt_probe.dxl.units import RAD_PER_COUNT
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.robot.backend import Sensing, Truth
from bt_probe.walk.gait import StartPose


class PhysicsBackend(Protocol):
    """What `PhysicsJoints` needs of a simulator (PyBulletBackend has all of it)."""

    @property
    def time(self) -> float: ...

    @property
    def period(self) -> float: ...

    def start(self, robot: RobotDescription, body: Pose, q: list[np.ndarray]) -> None: ...

    def command(self, q: list[np.ndarray], body: Pose) -> None: ...

    def set_limp(self, limp: list[bool]) -> None: ...

    def step(self) -> None: ...

    def sense(self) -> Sensing: ...

    def body_pose(self) -> Pose: ...

    def truth(self) -> Truth: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class ServoJoint:
    """Where a servo sits in the robot and how its counts map to the joint's angle."""

    servo_id: int
    leg: int
    joint: int
    flat: int
    direction: int
    zero: int
    kt: float


class PhysicsJoints:
    """A simulated robot behind the emulated servos (the `Joints` hook of `ServoBus`)."""

    def __init__(self, desc: RobotDescription, backend: PhysicsBackend, start: StartPose) -> None:
        """Start `backend` with the robot standing at `start`; nothing moves until a goal write."""
        self.desc = desc
        self.backend = backend
        self.start_pose = start
        self.joints: dict[int, ServoJoint] = {}
        self._sizes = [len(leg.joints) for leg in desc.legs]
        k = 0
        for i, leg in enumerate(desc.legs):
            for j, spec in enumerate(leg.joints):
                self.joints[spec.servo_id] = ServoJoint(
                    spec.servo_id, i, j, k, spec.direction, spec.zero, spec.kt
                )
                k += 1
        backend.start(desc, start.body, [np.asarray(q, dtype=float).copy() for q in start.q])
        self.period = float(backend.period)
        self.periods = 0
        self._target = np.concatenate([np.asarray(q, dtype=float) for q in start.q])
        self._q = self._target.copy()
        self._qdot = np.zeros_like(self._q)
        self._tau = np.zeros_like(self._q)
        self._read(first=True)

    # -- the Joints hook ---------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time (s) since the start pose was settled."""
        return float(self.backend.time)

    def apply_goals(self, goals: dict[int, JointGoal]) -> None:
        """Set every servo's goal as its joint's target and simulate one control period."""
        limp = [False] * len(self._target)
        for sid, goal in goals.items():
            sj = self.joints.get(sid)
            if sj is None:
                continue
            k = sj.flat
            if not goal.torque:
                limp[k] = True
                self._target[k] = self._q[k]  # torque back on: the servo holds where it is
                continue
            want = sj.direction * (goal.position - sj.zero) * RAD_PER_COUNT
            err = want - self._target[k]
            if goal.speed > 0.0:
                reach = goal.speed * RAD_PER_COUNT * self.period
                err = max(-reach, min(reach, err))
            self._target[k] += err
        self.backend.set_limp(limp)
        self.backend.command(self._split(self._target), self.backend.body_pose())
        self.backend.step()
        self.periods += 1
        self._read()

    def present(self, servo_id: int) -> tuple[float, float, float]:
        """(position counts, speed counts/s, current mA) of `servo_id`'s joint, last period."""
        sj = self.joints[servo_id]
        k = sj.flat
        position = sj.zero + sj.direction * self._q[k] / RAD_PER_COUNT
        speed = sj.direction * self._qdot[k] / RAD_PER_COUNT
        current_ma = 1000.0 * sj.direction * self._tau[k] / sj.kt
        return float(position), float(speed), float(current_ma)

    # -- helpers -----------------------------------------------------------------------------

    def initial_positions(self) -> dict[int, int]:
        """{servo ID: Present Position count} of the robot as it stands before any goal."""
        return {sid: round(self.present(sid)[0]) for sid in self.joints}

    def _split(self, flat: np.ndarray) -> list[np.ndarray]:
        out, k = [], 0
        for n in self._sizes:
            out.append(flat[k : k + n].copy())
            k += n
        return out

    def _read(self, first: bool = False) -> None:
        s = self.backend.sense()
        q = np.concatenate([np.asarray(x, dtype=float) for x in s.q])
        self._qdot = np.zeros_like(q) if first else (q - self._q) / self.period
        self._q = q
        self._tau = np.concatenate([np.asarray(x, dtype=float) for x in s.tau])
        if first:
            self._target = q.copy()

    def truth_record(self) -> dict[str, Any]:
        """Ground truth for tests, JSON-ready: fall, collapses, body pose, time, periods."""
        truth = self.backend.truth()
        body = truth.body
        return {
            "fell": truth.fell,
            "collapses": [
                {
                    "time": e.time,
                    "region": e.region,
                    "leg": e.leg,
                    "load": e.load,
                    "probing": e.probing,
                }
                for e in truth.collapses
            ],
            "body": {"x": body.x, "y": body.y, "z": body.z, "yaw": body.yaw},
            "start_body": {
                "x": self.start_pose.body.x,
                "y": self.start_pose.body.y,
                "z": self.start_pose.body.z,
                "yaw": self.start_pose.body.yaw,
            },
            "sim_time": self.time,
            "periods": self.periods,
            "period": self.period,
        }

    def close(self) -> None:
        """Release the simulator (truth_record still answers afterwards)."""
        self.backend.close()
