"""The ideal kinematic robot: feet and body go exactly where commanded; forces from a model.

Loads come from a rigid body on compliant legs standing on the testbed's materials: each foot
in contact is a spring (leg and ground in series) compressed by how far it is commanded below
the surface plus the body's small settling plane, solved for static equilibrium about the
robot's real centre of mass (the body's and every link's mass: reaching legs move it off the
body origin, which is all the controller's force model assumes). Standing feet on uniform
ground share the load as that model predicts for the real CoM; a probing foot, commanded
below the surface, pushes with the spring force and unloads the others.

A collapsible patch gives way, latched, once its foot's load exceeds its strength; from then
on it bears nothing. A patch that gives way under a standing foot (weight put on it) is a
fall; one that gives way under a pushing (probing) foot is a detected hazard, not a fall. The
robot also falls when the CoM leaves the polygon of the feet that actually carry load.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any, ClassVar

import numpy as np

from bt_probe.model.foot_contact import EDGE_CATCH
from bt_probe.model.kinematics import leg_kinematics
from bt_probe.model.leg_set import leg_set
from bt_probe.model.materials import Material
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.model.testbed import Testbed
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.robot.backend import BackendOption, Capability, CollapseEvent, Sensing, Truth
from bt_probe.walk.force_model import equilibrium_loads
from bt_probe.walk.geometry import HULL_REL_TOL

#: A foot held within this distance of the surface level is standing there (m).
STAND_BAND = 1e-3
#: Standing this long over a collapsed patch or off the platform is a fall (s). A probing
#: foot only passes through the surface level; a stepping foot stays there.
STAND_TIME = 0.25
#: A foot that went down by more than this over the last period was being pushed into the
#: ground (probing) when its patch gave way; the PyBullet backend's rule (m).
PROBING_STEP = 1e-4
#: Solves per period at most while a foot on an edge changes which contacts carry it.
MODE_PASSES = 3


class KinematicBackend:
    """Deterministic, fast, exact: the backend for unit tests and randomised campaigns."""

    name = "kinematic"
    link_weights = False  # the model's torques are the feet's loads alone
    exact_forces = True  # no sensing noise: the torques are the model's
    OPTIONS: ClassVar[tuple[BackendOption, ...]] = ()
    CAPABILITIES: ClassVar[frozenset[Capability]] = frozenset(
        {Capability.GROUND_TRUTH, Capability.SNAPSHOT, Capability.REGION_MATERIAL}
    )

    @classmethod
    def create(cls, testbed: Testbed, seed: int = 0) -> KinematicBackend:
        """The ideal robot on `testbed` (the backend table builds it this way)."""
        return cls(testbed, seed=seed)

    def __init__(self, testbed: Testbed, seed: int = 0) -> None:
        self.testbed = testbed
        self.seed = seed
        self._time = 0.0
        self._steps = 0
        self.collapsed = np.zeros(len(testbed.regions), dtype=bool)
        self.events: list[CollapseEvent] = []
        self.fell: str | None = None
        self.loads = np.zeros(0)
        self._last_z: np.ndarray | None = None
        self._compression: np.ndarray | None = None
        self._region_arrays_for: Testbed | None = None
        self._region_arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def time(self) -> float:
        return self._time

    def start(self, robot: RobotDescription, body: Pose, q: list[np.ndarray]) -> None:
        self.robot = robot
        self.period = robot.control_period
        self.legs = [leg_kinematics(leg) for leg in robot.legs]
        self.leg_set = leg_set(robot)
        self.leg_k = robot.stance.leg_stiffness
        self.loads = np.zeros(len(self.legs))
        self._unsupported_for = np.zeros(len(self.legs))
        self.command(q, body)
        self._settle()

    def command(self, q: list[np.ndarray], body: Pose) -> None:
        self.q = [np.asarray(qi, dtype=float).copy() for qi in q]
        self.body = body

    def step(self) -> None:
        self._steps += 1
        self._time = self._steps * self.period  # exact multiples: no drift from summing
        self._settle()

    def feet_world(self) -> np.ndarray:
        """Where the feet are now (n x 3, world)."""
        return self.body.to_world(self.leg_set.feet(self.q))

    def com_xy(self) -> np.ndarray:
        """Where the robot's centre of mass is now (world xy): the legs' masses move it off
        the body origin, and the ground truth (loads, tipping) follows the real one."""
        return self.body.to_world(self.leg_set.centre_of_mass(self.q, self.robot.body.mass))[:2]

    def _regions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The regions' bounds, stiffness and strength as arrays, for the testbed of now
        (`set_region_material` replaces it)."""
        if self._region_arrays is None or self._region_arrays_for is not self.testbed:
            tb = self.testbed
            self._region_arrays = (
                np.ascontiguousarray(tb.region_bounds, dtype=float).reshape(-1, 4),
                np.array([r.material.stiffness for r in tb.regions], dtype=float),
                np.array([r.strength for r in tb.regions], dtype=float),
            )
            self._region_arrays_for = tb
        return self._region_arrays

    def _settle(self) -> None:
        """Loads, collapses and falls for the feet where they now are."""
        from bt_probe.backends import kinematic_contact as contact  # numba loads on first use

        feet = np.ascontiguousarray(self.feet_world())
        descent = np.zeros(len(feet)) if self._last_z is None else self._last_z - feet[:, 2]
        self._last_z = feet[:, 2].copy()
        n = len(feet)
        region, solid, k = np.empty(n, dtype=np.int64), np.empty(n, dtype=bool), np.empty(n)
        offset, edge_region, edge = np.empty(n), np.empty(n, dtype=np.int64), np.empty((n, 2))
        mode = np.empty(n, dtype=np.int64)
        centre_load, edge_load = np.empty(n), np.empty(n)
        bounds, region_k, strength = self._regions()
        tb = self.testbed
        catch = EDGE_CATCH
        com = self.com_xy()
        cx, cy = com.tolist()
        weight = self.robot.weight
        loads = np.empty(n)
        # which contacts a foot on an edge loads depends on how far it is squeezed, which the
        # solve gives: start from the last period's, solve again until no foot changes
        compression = self._compression if self._compression is not None else -feet[:, 2]
        for _ in range(len(tb.regions) + 1):
            previous = None
            for _ in range(MODE_PASSES):
                contact.ground(
                    feet, bounds, self.collapsed, region_k, tb.surface.stiffness, tb.length,
                    tb.width / 2.0, self.leg_k, FOOT_RADIUS, catch, compression, region, solid,
                    k, offset, edge_region, edge, mode,
                )  # fmt: skip
                springs = feet
                if offset.any():  # a foot on an edge is compressed that much less
                    springs = feet.copy()
                    springs[:, 2] += offset
                if not contact.spring_split(springs, k, solid, cx, cy, weight, loads):
                    xy, depth = springs[:, :2], -springs[:, 2]
                    loads = _spring_equilibrium(com, xy, k, depth, solid, weight)
                compression = np.where(loads > 0.0, loads / k + offset, -feet[:, 2])
                on_edge = (edge[:, 1] > 0.0) & (mode != contact.EDGE)
                if not on_edge.any() or (previous is not None and np.array_equal(mode, previous)):
                    break  # no foot's contacts depend on how far it is squeezed, or none changed
                previous = mode.copy()
            contact.region_loads(
                loads, region_k, tb.surface.stiffness, self.leg_k, region, edge, mode,
                centre_load, edge_load,
            )  # fmt: skip
            foot, broke = contact.first_breaking(
                centre_load, edge_load, region, edge_region, self.collapsed, strength
            )
            if foot < 0:
                break
            self._collapse(int(foot), int(broke), float(loads[foot]), descent)
        self._compression = compression
        self.loads = loads
        self._check_fall(feet, solid, loads, region)

    def _collapse(self, foot: int, region: int, load: float, descent: np.ndarray) -> None:
        """Latch patch `region`, given way under `foot` at `load` (N). The foot was probing
        when it was being driven down (`descent` over the last period over PROBING_STEP), as
        the PyBullet backend tells a probe from a step."""
        self.collapsed[region] = True
        leg = self.robot.legs[foot].name
        probing = bool(descent[foot] > PROBING_STEP)
        self.events.append(CollapseEvent(self._time, region, leg, load, probing))

    def _check_fall(
        self, feet: np.ndarray, solid: np.ndarray, loads: np.ndarray, region: np.ndarray
    ) -> None:
        """A fall: a foot left standing where there is nothing to stand on, or tipping."""
        from bt_probe.backends import kinematic_contact as contact

        if self.fell is not None:
            return
        cx, cy = self.com_xy().tolist()
        worst = int(
            contact.fall(
                feet, solid, loads, self._unsupported_for, self.period, cx, cy, STAND_BAND,
                STAND_TIME, HULL_REL_TOL,
            )
        )  # fmt: skip
        if worst >= 0:
            leg = self.robot.legs[worst].name
            r = int(region[worst])
            where = self.testbed.regions[r].name if r >= 0 else "off the platform"
            what = f"collapsed {where}" if r >= 0 else where
            self.fell = f"{leg} put weight on {what} (t={self._time:.2f} s)"
        elif worst == -2:
            self.fell = f"tipped over at t={self._time:.2f} s (CoM outside the loaded feet)"

    def sense(self) -> Sensing:
        """Joint angles as commanded; torques a torque sensor would read for the model's
        loads (the body is level, so a foot's vertical load is its body-frame z force)."""
        forces = np.zeros((len(self.legs), 3))
        forces[:, 2] = -self.loads
        tau = self.leg_set.measured_torques(self.q, forces)
        return Sensing(self._time, [qi.copy() for qi in self.q], tau)

    def truth(self) -> Truth:
        return Truth(self.body, self.fell, list(self.events), self.loads.copy())

    # -- snapshots and region materials (probe dataset generation) -------------------------

    def snapshot(self) -> dict[str, Any]:
        """Everything that changes as the ideal robot moves, copied (see `restore`)."""
        return copy.deepcopy({k: v for k, v in vars(self).items() if k not in _FIXED})

    def restore(self, snap: dict[str, Any]) -> None:
        """Back to `snap` (copied again: a snapshot can be restored any number of times)."""
        for k, v in copy.deepcopy(snap).items():
            setattr(self, k, v)

    def set_region_material(self, index: int, material: Material) -> None:
        """Region `index` takes `material` (and its strength) in place; the latch is kept."""
        region = self.testbed.regions[index]
        new = dataclasses.replace(region, material=material, strength=material.strength)
        regions = list(self.testbed.regions)
        regions[index] = new
        self.testbed = dataclasses.replace(self.testbed, regions=tuple(regions))

    def safe_stop(self) -> None:
        """The ideal robot simply holds its last command."""

    def close(self) -> None:
        """Nothing to release."""


#: What a snapshot leaves out: set once at start and never changed by a step.
_FIXED = frozenset({"robot", "legs", "leg_set", "period", "leg_k", "seed"})


def _spring_equilibrium(
    com: np.ndarray,
    xy: np.ndarray,
    k: np.ndarray,
    depth: np.ndarray,
    solid: np.ndarray,
    weight: float,
) -> np.ndarray:
    """Loads f_i = k_i max(0, depth_i + a + b x_i + c y_i) on solid ground balancing the weight,
    by the general solver: for the periods where `kinematic_contact.spring_split`'s first
    guess does not hold.

    The plane (a, b, c) is how far the rigid body sinks on its legs at each foot; a foot
    touches when that sink reaches it (depth < 0 is a foot held above the surface).
    """
    loads = np.zeros(len(xy))
    idx = np.flatnonzero(solid)
    if idx.size == 0:
        return loads
    cx, cy = com.tolist()
    target = np.array([weight * 1.0, weight * cx, weight * cy])
    rows = np.vstack([np.ones(idx.size), xy[idx, 0], xy[idx, 1]])
    loads[idx], _ = equilibrium_loads(rows, target, k[idx], depth[idx])
    return loads
