"""The PyBullet backend: the hexapod as a multibody on a testbed of panels and breakable tiles.

The robot is the URDF `bt_probe.model.urdf.robot_urdf` writes from the robot description (one model,
no second copy). The walk drives it exactly as it drives the ideal robot: joint targets once per
control period (`command`), physics for one period (`step`), joint positions and motor torques
back (`sense`). Ground truth (`truth`) comes from the simulator: the base pose, contact forces,
tile releases and falls; the runner uses it for outcomes and never feeds it to the controller.

Simulation (all choices are module constants below):

- Physics: its own client (DIRECT, or GUI on request; never the global default client),
  `PHYSICS_HZ` = 240 Hz, `SOLVER_ITERATIONS`, deterministic overlapping pairs, no real-time
  stepping, every body created in a fixed order: the same commands give bit-identical runs.
- Control period: `desc.control_period` rounded to a whole number of physics steps (at least
  one); 0.02 s is 4.8 steps, so 5 steps, and the clock (`time`) advances by the actual period,
  5 / 240 = 0.0208 s. Everything in the walk that takes time reads that clock.
- Joints: POSITION_CONTROL with the joint's `effort` as the force limit and its `velocity` as
  `maxVelocity` (PyBullet applies neither from the URDF). PyBullet's position motor is a
  velocity constraint that aims at `POSITION_GAIN * error / dt` (+ `VELOCITY_GAIN` times the
  velocity error): a first-order servo with time constant dt / POSITION_GAIN (about 14 ms) and
  no steady-state error while the torque stays under the effort limit.
- Leg compliance: a position servo in PyBullet is rigid, so the leg's standing compliance
  (`stance.leg_stiffness`, the same number the kinematic robot's contact model uses) is given to
  the foot as its contact stiffness, with `FOOT_DAMPING`. Bullet puts two contact stiffnesses
  in series (1 / (1 / k_foot + 1 / k_ground)) and adds the dampings, which is the kinematic
  backend's leg-and-ground spring. Friction multiplies: the foot's is 1, so a contact has the
  ground material's coefficient.
- Creep: the feet have a friction anchor (Bullet's positional friction correction). Without it
  a standing foot creeps under sideways load (most when a neighbour's probe unloads it), and
  the body drifted 25 mm behind where the walk believes it is over one experiment-a crossing,
  enough to move a foothold off the spot its probe tested; with it, about 5 mm.
- Start: the robot is placed standing at the commanded body pose with the commanded joint
  angles (the feet then touch z = 0), and the pose is held for `SETTLE_TIME` of physics before
  the clock starts at 0.

Testbed: the platform is one static box per panel (`panel_width` along x, across the whole
width, `PANEL_THICKNESS` thick, top at z = 0), with the area of every `[[region]]` cut out;
the pit floor is a static box whose top is at z = -height. Each region is a tile of its own
material (contact stiffness, damping and friction), top at z = 0, `TILE_GAP` smaller than the
hole on every side and not colliding with the panels. A collapsible region's tile is dynamic
(`TILE_MASS`) and held in place by a JOINT_FIXED constraint; a non-collapsible one (sand,
gravel) is static and never gives way.

Tile release rule: after every physics step the vertical reaction of each holding constraint
(`getConstraintState`), less the tile's own weight, is its load. When that load exceeds the
region's strength on `RELEASE_STEPS` consecutive physics steps (12.5 ms: longer than the
one-step spikes of a touchdown) while a leg touches the tile, the constraint is removed for
good (latched) and the tile falls into the pit. The CollapseEvent names the leg with the
largest contact force on the tile at that step; it is `probing` when that leg's foot command
went down by more than `PROBING_STEP` over the last control period (driven into the tile, as a
probe push does; also a swing foot still being lowered), and not when the command stood still
(weight shifted onto a foot standing on an untested patch). The actual body sags and tilts on
its legs by a few mm, so a command's height above or below z = 0 would not tell the two apart:
a probe foot touches while still commanded a few mm above the surface.

Falls (`Truth.fell`), checked after every period: the body tilted more than `FALL_TILT`, or its
origin more than `FALL_DROP` below its height when the clock started, or any part of the robot
carrying more than `PIT_LOAD` on something below z = -`PIT_DEPTH`, deeper than the panels and
tiles reach: the pit floor or a fallen tile.

Snapshots (probe dataset generation): `snapshot()` saves the simulation in memory (PyBullet's
`saveState` and the backend's Python-side state), `restore(snap)` goes back to it, a released
tile held again; `set_region_material(i, material)` swaps a region's contact numbers and
strength in place. One world posed once can then be probed again and again from the same state.

Readings: `sense()` returns the joint positions at the end of the period and the motor torques
(`getJointState` index 3) averaged over the period's physics steps (a servo's current reading
is filtered too; it also evens out PGS noise). `truth().foot_loads` is each leg's vertical
contact force, summed over its contact points and averaged the same way.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import importlib
import itertools
import math
import os
import sys
import tempfile
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, ClassVar

import numpy as np

from bt_probe.model.kinematics import leg_kinematics
from bt_probe.model.leg_set import leg_set
from bt_probe.model.materials import Material
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.model.testbed import Region, Testbed
from bt_probe.model.urdf import foot_name, joint_name, robot_urdf
from bt_probe.robot.backend import BackendOption, Capability, CollapseEvent, Sensing, Truth


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a printf to a pipe or file waits there)."""
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)


def _import_quietly(name: str, fds: tuple[int, ...] = (1, 2)) -> ModuleType:
    """Import `name` with the file descriptors `fds` sent to /dev/null around the import.

    pybullet's module init prints "pybullet build time: ..." from C, so `sys.stdout` and
    `sys.stderr` are no help: the descriptors themselves are redirected. pybullet 3.2.7
    writes it to fd 2 (strace: `write(2, "pybullet build time: ...")`), older builds with
    printf to fd 1; both are covered. Python's streams are flushed first and the C buffers
    before each descriptor is put back. A descriptor that cannot be duplicated (closed, or a
    process without one) is left alone, and a `sys.stdout` without a fileno (a StringIO) is
    no problem. An ImportError still propagates (and prints) after the descriptors are back;
    what other threads write to them during the import is lost.
    """
    if name in sys.modules:
        return sys.modules[name]
    for stream in (sys.stdout, sys.stderr):
        # no such stream, or a closed one: nothing of ours to lose
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    saved: dict[int, int] = {}
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        return importlib.import_module(name)
    try:
        for fd in fds:
            try:
                saved[fd] = os.dup(fd)
            except OSError:
                continue
            os.dup2(devnull, fd)
        return importlib.import_module(name)
    finally:
        _flush_c_stdio()
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


pb = _import_quietly("pybullet")

#: Physics rate (Hz); DESIGN.md §6.
PHYSICS_HZ = 240
PHYSICS_DT = 1.0 / PHYSICS_HZ
#: Constraint solver iterations per physics step (PyBullet's default, as measured in §6).
SOLVER_ITERATIONS = 50
#: PyBullet position-motor gains: the velocity target is POSITION_GAIN * error / dt plus
#: VELOCITY_GAIN * (0 - velocity); 0.3 gives a first-order servo of time constant 14 ms.
POSITION_GAIN = 0.3
VELOCITY_GAIN = 1.0
#: Contact damping of the foot (N·s/m), in parallel with the ground material's damping; it
#: damps the body's bounce on its six leg springs (about 13 Hz) without making contact sticky.
FOOT_DAMPING = 150.0
#: Physics time the start pose is held before the clock starts (s).
SETTLE_TIME = 0.5
#: Panel and tile thickness (m); the platform top is z = 0.
PANEL_THICKNESS = 0.02
#: Pit floor thickness (m), and how far it reaches beyond the platform on every side (m).
FLOOR_THICKNESS = 0.05
FLOOR_MARGIN = 1.0
#: A tile is this much smaller than its hole on every side (m), so it falls freely.
TILE_GAP = 5e-4
#: Mass of a collapsible tile (kg).
TILE_MASS = 0.05
#: Largest force (N) a tile's holding constraint may apply: never the limit in practice.
TILE_HOLD_FORCE = 1e4
#: Consecutive physics steps over strength that release a tile (3 steps = 12.5 ms).
RELEASE_STEPS = 3
#: A foot whose command went down by more than this over the last control period is being
#: pushed down (probing) when its tile gives way; one held still is standing on it (m).
PROBING_STEP = 1e-4
#: Fall thresholds: body tilt (rad), body drop below its start height (m), and a load (N) on
#: anything deeper than PIT_DEPTH (m) below the platform top.
FALL_TILT = math.radians(25.0)
FALL_DROP = 0.06
PIT_DEPTH = 0.03
PIT_LOAD = 1.0

# Collision groups: panels and tiles never touch each other (a released tile drops freely).
_ROBOT, _PANEL, _TILE, _FLOOR = 1, 2, 4, 8

#: The backend's Python-side state that changes as the simulation runs: what `snapshot`
#: keeps beside PyBullet's own state and `restore` puts back.
_SNAPSHOT_ATTRS = (
    "testbed",
    "_steps",
    "events",
    "fell",
    "collapsed",
    "_over",
    "_commanded_feet",
    "_previous_feet",
    "_q",
    "_tau_sum",
    "_load_sum",
    "_samples",
    "_pit_load",
)


@dataclass(frozen=True)
class SimSnapshot:
    """A saved simulation (`PyBulletBackend.snapshot`): PyBullet's in-memory state id and the
    backend's own state (`_SNAPSHOT_ATTRS`, copied)."""

    state_id: int
    state: dict[str, Any]


class PyBulletBackend:
    """A physics-simulated robot behind the Backend protocol (see the module docstring)."""

    name = "pybullet"
    #: The sensed torques include the legs' own weights: a physical backend.
    link_weights = True
    exact_forces = True  # the joint motors' torques, as the simulator computes them
    OPTIONS: ClassVar[tuple[BackendOption, ...]] = (
        BackendOption("gui", bool, False, "show the simulation in PyBullet's window"),
    )
    CAPABILITIES: ClassVar[frozenset[Capability]] = frozenset(
        {
            Capability.GROUND_TRUTH,
            Capability.SNAPSHOT,
            Capability.REGION_MATERIAL,
            Capability.LIMP_JOINTS,
        }
    )

    @classmethod
    def create(cls, testbed: Testbed, seed: int = 0, gui: bool = False) -> PyBulletBackend:
        """A physics world of `testbed` (the backend table builds it this way)."""
        return cls(testbed, seed=seed, gui=gui)

    def __init__(self, testbed: Testbed, seed: int = 0, gui: bool = False) -> None:
        self.testbed = testbed
        self.seed = seed
        self.gui = gui
        self.client: int | None = None
        self._steps = 0
        self.events: list[CollapseEvent] = []
        self.fell: str | None = None
        self._commanded_feet: np.ndarray | None = None

    # -- the clock ---------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time since the clock started (s): whole physics steps, no drift."""
        return self._steps * PHYSICS_DT

    @property
    def period(self) -> float:
        """The actual control period (s): `substeps` physics steps."""
        return self.substeps * PHYSICS_DT

    # -- set-up ------------------------------------------------------------------------------

    def start(self, robot: RobotDescription, body: Pose, q: list[np.ndarray]) -> None:
        if self.client is not None:
            raise RuntimeError("PyBulletBackend.start() called twice; make a new backend")
        self.desc = robot
        self.legs = [leg_kinematics(leg) for leg in robot.legs]
        self.leg_set = leg_set(robot)
        self.substeps = max(1, round(robot.control_period * PHYSICS_HZ))
        self.client = pb.connect(pb.GUI if self.gui else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("could not start a PyBullet physics client")
        c = self.client
        if self.gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=c)
            pb.resetDebugVisualizerCamera(
                1.2, 50.0, -35.0, [body.x, body.y, 0.0], physicsClientId=c
            )
        pb.setPhysicsEngineParameter(
            fixedTimeStep=PHYSICS_DT,
            numSolverIterations=SOLVER_ITERATIONS,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        pb.setGravity(0.0, 0.0, -robot.gravity, physicsClientId=c)
        self._build_testbed()
        self._spawn_robot(body, q)
        self.command(q, body)
        for _ in range(round(SETTLE_TIME * PHYSICS_HZ)):
            self._physics_step(count=False)
        self._steps = 0
        self._reset_period()
        self._physics_step(count=False, record=True)  # one reading for sense() at t = 0
        self._start_z = self._base()[0][2]

    def _static_box(
        self,
        centre: list[float],
        half: list[float],
        group: int,
        mask: int,
        rgba: tuple[float, float, float, float],
    ) -> int:
        c = self.client
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c)
        uid = pb.createMultiBody(0.0, col, vis, basePosition=centre, physicsClientId=c)
        pb.setCollisionFilterGroupMask(uid, -1, group, mask, physicsClientId=c)
        return uid

    def _material(self, uid: int, material: Material) -> None:
        pb.changeDynamics(
            uid,
            -1,
            lateralFriction=material.friction,
            restitution=0.0,
            contactStiffness=material.stiffness,
            contactDamping=material.damping,
            physicsClientId=self.client,
        )

    def _build_testbed(self) -> None:
        tb = self.testbed
        # The pit floor.
        half = [tb.length / 2 + FLOOR_MARGIN, tb.width / 2 + FLOOR_MARGIN, FLOOR_THICKNESS / 2]
        centre = [tb.length / 2, 0.0, -tb.height - FLOOR_THICKNESS / 2]
        self.floor = self._static_box(centre, half, _FLOOR, _ROBOT | _TILE, (0.3, 0.3, 0.3, 1))
        self._material(self.floor, tb.surface)
        # The panels, with the regions cut out.
        self.panels: list[int] = []
        for x0, y0, x1, y1 in platform_pieces(tb):
            centre = [(x0 + x1) / 2, (y0 + y1) / 2, -PANEL_THICKNESS / 2]
            half = [(x1 - x0) / 2, (y1 - y0) / 2, PANEL_THICKNESS / 2]
            uid = self._static_box(centre, half, _PANEL, _ROBOT, (0.85, 0.8, 0.7, 1))
            self._material(uid, tb.surface)
            self.panels.append(uid)
        # The region tiles, then their holding constraints, in file order.
        self.tiles: list[int] = [self._tile(r) for r in tb.regions]
        self.holds: list[int | None] = []
        for region, uid in zip(tb.regions, self.tiles, strict=True):
            self.holds.append(self._hold(region, uid) if region.collapsible else None)
        self.collapsed = np.zeros(len(tb.regions), dtype=bool)
        self._over = np.zeros(len(tb.regions), dtype=int)
        self._tile_weight = TILE_MASS * self.desc.gravity

    def _hold(self, region: Region, uid: int) -> int:
        """The JOINT_FIXED constraint holding tile `uid` in its hole; its id."""
        cid = pb.createConstraint(
            uid,
            -1,
            -1,
            -1,
            pb.JOINT_FIXED,
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [region.x, region.y, -PANEL_THICKNESS / 2],
            physicsClientId=self.client,
        )
        pb.changeConstraint(cid, maxForce=TILE_HOLD_FORCE, physicsClientId=self.client)
        return cid

    def _tile(self, region: Region) -> int:
        c = self.client
        half = [
            region.size_x / 2 - TILE_GAP,
            region.size_y / 2 - TILE_GAP,
            PANEL_THICKNESS / 2,
        ]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        rgba = (0.95, 0.95, 0.95, 1) if region.collapsible else (0.8, 0.7, 0.4, 1)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c)
        mass = TILE_MASS if region.collapsible else 0.0
        pos = [region.x, region.y, -PANEL_THICKNESS / 2]
        uid = pb.createMultiBody(mass, col, vis, basePosition=pos, physicsClientId=c)
        pb.setCollisionFilterGroupMask(uid, -1, _TILE, _ROBOT | _TILE | _FLOOR, physicsClientId=c)
        self._material(uid, region.material)
        if region.collapsible:
            pb.changeDynamics(
                uid, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c
            )
        return uid

    def _spawn_robot(self, body: Pose, q: list[np.ndarray]) -> None:
        c = self.client
        with tempfile.TemporaryDirectory(prefix="bt_probe_urdf_") as tmp:
            path = Path(tmp) / f"{self.desc.name}.urdf"
            path.write_text(robot_urdf(self.desc), encoding="utf-8")
            self.robot_id = pb.loadURDF(
                str(path),
                basePosition=[body.x, body.y, body.z],
                baseOrientation=pb.getQuaternionFromEuler([0.0, 0.0, body.yaw]),
                useFixedBase=False,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=c,
            )
        rid = self.robot_id
        index = {
            pb.getJointInfo(rid, j, physicsClientId=c)[1].decode(): j
            for j in range(pb.getNumJoints(rid, physicsClientId=c))
        }
        self.joint_ids = [[index[joint_name(leg, j)] for j in leg.joints] for leg in self.desc.legs]
        self.foot_ids = [index[foot_name(leg)] for leg in self.desc.legs]
        self._all_joints = [j for ids in self.joint_ids for j in ids]
        self._leg_of_link = {-1: -1}
        for i, ids in enumerate(self.joint_ids):
            for j in (*ids, self.foot_ids[i]):
                self._leg_of_link[j] = i
        self._effort = [j.effort for leg in self.desc.legs for j in leg.joints]
        self._limp = [False] * len(self._all_joints)
        self._velocity = [j.velocity for leg in self.desc.legs for j in leg.joints]
        self._velocity_caps_set = False
        self._zero_velocities = [0.0] * len(self._all_joints)
        self._position_gains = [POSITION_GAIN] * len(self._all_joints)
        self._velocity_gains = [VELOCITY_GAIN] * len(self._all_joints)
        for link in range(-1, pb.getNumJoints(rid, physicsClientId=c)):
            pb.setCollisionFilterGroupMask(
                rid, link, _ROBOT, _PANEL | _TILE | _FLOOR, physicsClientId=c
            )
        pb.changeDynamics(
            rid, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c
        )
        for foot in self.foot_ids:
            pb.changeDynamics(
                rid,
                foot,
                contactStiffness=self.desc.stance.leg_stiffness,
                contactDamping=FOOT_DAMPING,
                frictionAnchor=1,
                physicsClientId=c,
            )
        flat = np.concatenate([np.asarray(qi, dtype=float) for qi in q])
        for j, qj in zip(self._all_joints, flat.tolist(), strict=True):
            pb.resetJointState(rid, j, qj, 0.0, physicsClientId=c)

    # -- the control cycle -------------------------------------------------------------------

    def command(self, q: list[np.ndarray], body: Pose) -> None:
        c, rid = self.client, self.robot_id
        flat = np.concatenate([np.asarray(qi, dtype=float) for qi in q]).tolist()
        forces = [0.0 if limp else f for f, limp in zip(self._effort, self._limp, strict=True)]
        if not self._velocity_caps_set:
            # The array call cannot set a joint's velocity cap; the motor keeps the one set here.
            for j, vmax in zip(self._all_joints, self._velocity, strict=True):
                pb.setJointMotorControl2(
                    rid, j, pb.POSITION_CONTROL, maxVelocity=vmax, force=0.0, physicsClientId=c
                )
            self._velocity_caps_set = True
        pb.setJointMotorControlArray(
            rid,
            self._all_joints,
            pb.POSITION_CONTROL,
            targetPositions=flat,
            targetVelocities=self._zero_velocities,
            forces=forces,
            positionGains=self._position_gains,
            velocityGains=self._velocity_gains,
            physicsClientId=c,
        )
        # Where the feet are meant to be (world), now and one command ago: only for telling a
        # probing foot (driven down) from one standing still when a tile gives way.
        feet = body.to_world(self.leg_set.feet(q))
        previous = self._commanded_feet
        self._previous_feet = feet if previous is None else previous
        self._commanded_feet = feet

    def set_limp(self, limp: list[bool]) -> None:
        """Switch joint motors off (True) or on, flat in leg order, from the next `command` on.

        A limp joint's motor has force 0: the joint swings freely, as a servo with its torque
        off does (the servo emulator's physics mode uses it for torque off, shutdown and the
        bus watchdog). Every motor is on after `start`.
        """
        if len(limp) != len(self._all_joints):
            raise ValueError(f"set_limp: {len(self._all_joints)} joints, got {len(limp)} flags")
        self._limp = [bool(x) for x in limp]

    def step(self) -> None:
        self._reset_period()
        for _ in range(self.substeps):
            self._physics_step(count=True, record=True)
        self._check_fall()

    def _reset_period(self) -> None:
        n = len(self._all_joints)
        self._tau_sum = np.zeros(n)
        self._load_sum = np.zeros(len(self.legs))
        self._samples = 0
        self._pit_load = 0.0

    def _physics_step(self, count: bool, record: bool = False) -> None:
        c, rid = self.client, self.robot_id
        pb.stepSimulation(physicsClientId=c)
        if count:
            self._steps += 1
        contacts = pb.getContactPoints(bodyA=rid, physicsClientId=c)
        self._check_tiles(contacts)
        if not record:
            return
        states = pb.getJointStates(rid, self._all_joints, physicsClientId=c)
        self._q = np.array([s[0] for s in states])
        self._tau_sum += np.array([s[3] for s in states])
        loads = np.zeros(len(self.legs))
        for cp in contacts:
            fz = cp[9] * cp[7][2]  # normal force times the normal's z (normal on B, towards A)
            leg = self._leg_of_link.get(cp[3], -1)
            if leg >= 0:
                loads[leg] += fz
            if cp[6][2] < -PIT_DEPTH:
                self._pit_load = max(self._pit_load, fz)
        self._load_sum += loads
        self._samples += 1

    def _check_tiles(self, contacts: tuple) -> None:
        """Latch away every collapsible tile loaded past its strength (module docstring)."""
        for r, hold in enumerate(self.holds):
            if hold is None or self.collapsed[r]:
                continue
            reaction = pb.getConstraintState(hold, physicsClientId=self.client)
            load = abs(reaction[2]) - self._tile_weight
            region = self.testbed.regions[r]
            self._over[r] = self._over[r] + 1 if load > region.strength else 0
            if self._over[r] < RELEASE_STEPS:
                continue
            on_tile = np.zeros(len(self.legs))
            tile = self.tiles[r]
            for cp in contacts:
                leg = self._leg_of_link.get(cp[3], -1)
                if cp[2] == tile and leg >= 0:
                    on_tile[leg] += cp[9]
            if not on_tile.any():
                continue  # loaded by something other than the robot: not this rule's case
            leg = int(np.argmax(on_tile))
            assert self._previous_feet is not None and self._commanded_feet is not None
            descent = self._previous_feet[leg, 2] - self._commanded_feet[leg, 2]
            probing = bool(descent > PROBING_STEP)
            pb.removeConstraint(hold, physicsClientId=self.client)
            self.collapsed[r] = True
            self.events.append(
                CollapseEvent(self.time, r, self.desc.legs[leg].name, float(load), probing)
            )

    def _base(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return pb.getBasePositionAndOrientation(self.robot_id, physicsClientId=self.client)

    def _check_fall(self) -> None:
        if self.fell is not None:
            return
        pos, orn = self._base()
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        tilt = math.acos(min(1.0, max(-1.0, float(rot[2, 2]))))
        t = self.time
        if self._pit_load > PIT_LOAD:
            self.fell = f"the robot put weight on the pit ({self._pit_load:.1f} N, t={t:.2f} s)"
        elif tilt > FALL_TILT:
            self.fell = f"body tilted {math.degrees(tilt):.0f} degrees (t={t:.2f} s)"
        elif pos[2] < self._start_z - FALL_DROP:
            drop = self._start_z - pos[2]
            self.fell = f"body dropped {100 * drop:.1f} cm (t={t:.2f} s)"

    # -- snapshots and region materials (probe dataset generation) -----------------------------

    def snapshot(self) -> SimSnapshot:
        """The whole simulation as it is now, to go back to with `restore`.

        PyBullet's own state (`saveState`: every body's pose and velocity, joint states and
        the contact cache) and the backend's Python-side state: the clock, the tile latches
        and their over-strength counters, the collapse events, a fall, the commanded feet
        (the probing test) and the period's torque and load sums. Joint motor targets are not
        saved: the next `command` sets them all, as every control period does.
        """
        c = self._require_client()
        state = {k: deepcopy(getattr(self, k)) for k in _SNAPSHOT_ATTRS}
        return SimSnapshot(pb.saveState(physicsClientId=c), state)

    def restore(self, snap: SimSnapshot) -> None:
        """Go back to `snap` (taken by `snapshot` on this backend, same bodies since).

        Every collapsible tile is held by a new constraint: a released tile's was removed
        (constraints are not part of PyBullet's saved state), and a re-made one is solved
        after the joint motors where the original was solved before them, which moves a
        release by a physics step or so; remaking every hold on every restore makes the
        order the same each time, so the same commands after `restore(snap)` give
        bit-identical results whatever ran in between. (The first steps after a restore
        therefore differ slightly from the un-restored world's when a held tile is loaded;
        a non-collapsible tile has no constraint and no such difference.) The testbed (region
        materials) goes back to the snapshot's as well.
        """
        c = self._require_client()
        pb.restoreState(snap.state_id, physicsClientId=c)
        for k, v in snap.state.items():
            setattr(self, k, deepcopy(v))
        live = {
            pb.getConstraintUniqueId(k, physicsClientId=c)
            for k in range(pb.getNumConstraints(physicsClientId=c))
        }
        for r, region in enumerate(self.testbed.regions):
            hold = self.holds[r]
            if hold is not None:
                if hold in live:
                    pb.removeConstraint(hold, physicsClientId=c)
                self.holds[r] = self._hold(region, self.tiles[r])
            self._material(self.tiles[r], region.material)

    def set_region_material(self, index: int, material: Material) -> None:
        """Give region `index` another material: its tile's contact stiffness, damping and
        friction, and (for a collapsible one) the strength at which it is released.

        Used between probes of one posed world (dataset generation): only the material's
        numbers change, not the kind of tile, so a collapsible region takes only a collapsible
        material and a fixed one only a non-collapsible one (ValueError otherwise).
        """
        region = self.testbed.regions[index]
        if material.collapsible != region.collapsible:
            kind = "collapsible" if region.collapsible else "non-collapsible"
            raise ValueError(
                f"region {index} ({region.name}) is {kind}; {material.name!r} is not: "
                "a tile cannot change kind after the world is built"
            )
        new = dataclasses.replace(region, material=material, strength=material.strength)
        regions = list(self.testbed.regions)
        regions[index] = new
        self.testbed = dataclasses.replace(self.testbed, regions=tuple(regions))
        self._material(self.tiles[index], material)

    def _require_client(self) -> int:
        if self.client is None:
            raise RuntimeError("PyBulletBackend: not started, or already closed")
        return self.client

    # -- readings ----------------------------------------------------------------------------

    def sense(self) -> Sensing:
        n = max(self._samples, 1)
        tau = self._tau_sum / n
        qs, taus, k = [], [], 0
        for leg in self.legs:
            qs.append(self._q[k : k + leg.n].copy())
            taus.append(tau[k : k + leg.n].copy())
            k += leg.n
        return Sensing(self.time, qs, taus)

    def body_pose(self) -> Pose:
        """The simulated body pose (position and heading); after `close`, the last one."""
        if self.client is None:
            return self._last_body
        pos, orn = self._base()
        yaw = pb.getEulerFromQuaternion(orn)[2]
        self._last_body: Pose = Pose(float(pos[0]), float(pos[1]), float(pos[2]), float(yaw))
        return self._last_body

    def truth(self) -> Truth:
        """Ground truth; still answers after `close` (the runner reads it last)."""
        loads = self._load_sum / max(self._samples, 1)
        return Truth(self.body_pose(), self.fell, list(self.events), loads)

    def safe_stop(self) -> None:
        """Hold the pose the joints are in now."""
        if self.client is None:
            return
        states = pb.getJointStates(self.robot_id, self._all_joints, physicsClientId=self.client)
        q = np.array([s[0] for s in states])
        split, k = [], 0
        for leg in self.legs:
            split.append(q[k : k + leg.n])
            k += leg.n
        self.command(split, self.body_pose())

    def close(self) -> None:
        if self.client is not None:
            self.body_pose()  # kept for truth() after the client is gone
            if pb.isConnected(physicsClientId=self.client):
                pb.disconnect(physicsClientId=self.client)
            self.client = None


def platform_pieces(testbed: Testbed) -> list[tuple[float, float, float, float]]:
    """The platform's static boxes (x0, y0, x1, y1): one per panel, less the regions.

    Panels run across the platform, `panel_width` apart along x from the start edge (the last
    may be shorter). A panel that a region overlaps is cut on a grid of the region edges and
    the cells outside every region are merged along y into as few boxes as that grid allows.
    """
    eps = 1e-9
    half = testbed.width / 2.0
    edges = [0.0, *testbed.panel_edges().tolist(), testbed.length]
    bounds = testbed.region_bounds
    out: list[tuple[float, float, float, float]] = []
    for x0, x1 in itertools.pairwise(edges):
        hit = [b for b in bounds if b[0] < x1 - eps and b[2] > x0 + eps]
        if not hit:
            out.append((x0, -half, x1, half))
            continue
        xs = sorted({x0, x1, *(min(max(v, x0), x1) for b in hit for v in (b[0], b[2]))})
        ys = sorted({-half, half, *(min(max(v, -half), half) for b in hit for v in (b[1], b[3]))})
        for xa, xb in itertools.pairwise(xs):
            if xb - xa <= eps:
                continue
            xm = (xa + xb) / 2.0
            run_start: float | None = None
            for ya, yb in itertools.pairwise(ys):
                ym = (ya + yb) / 2.0
                covered = any(b[0] <= xm <= b[2] and b[1] <= ym <= b[3] for b in hit)
                if covered or yb - ya <= eps:
                    if run_start is not None and covered:
                        out.append((xa, run_start, xb, ya))
                        run_start = None
                    continue
                if run_start is None:
                    run_start = ya
            if run_start is not None:
                out.append((xa, run_start, xb, ys[-1]))
    return out
