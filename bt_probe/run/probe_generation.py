"""Generate labelled probes in simulation (runner layer: joins the probing pieces to a backend).

Each probe is the right front leg of the hexapod probing one 16 x 16 cm region of a material
on a small wooden testbed made in memory, the material's stiffness, strength and damping
scaled around the shipped values (`bt_probe.collapse.dataset.sample_plan`), the push aimed at a
drawn target force, and Gaussian noise put on the torque-derived force samples before the
features are taken. The label is the backend's ground truth: did the region give way.

Any backend with ground truth, snapshots and region materials can make a dataset (the
backend table says which: kinematic and pybullet ship with them). Every probe runs
ProbeStep's own pieces (`bt_probe.behaviours.probing`): the robot is posed once per kind of
tile exactly as ProbeStep poses it (`PoseOverProbe`: centroid, favourable point, the foot
over the probe point) and the backend snapshotted where the push begins, with the Robot
facade's state copied beside it. Each probe restores that, gives the region the probe's
material (`set_region_material`) and runs only the push: the same probe twice gives
identical rows, whatever ran in between. A tile cannot change kind in PyBullet (a
collapsible one is dynamic and held by a constraint), hence a world per kind; the kinematic
backend is static and ignores damping (the `damping_scale` column is drawn but has no effect
there). `probe_full` is the reference the fast path is checked against: a whole probe
(posing included) on a fresh world built for that probe's material, about seven times
slower on PyBullet.

`generate` runs a plan, in worker processes if asked; rows come back in plan order.
"""

from __future__ import annotations

import copy
import dataclasses
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from py_trees.common import Status

from bt_probe.behaviours import probing
from bt_probe.behaviours.base import Task, WalkBehaviour
from bt_probe.behaviours.manoeuvres import Walker, on_ground
from bt_probe.collapse.dataset import PROBE_REGION_SIZE, ProbeParams, ProbeRow
from bt_probe.collapse.features import N_FEATURES
from bt_probe.collapse.give_way import gave_way
from bt_probe.collapse.profile import Detector, ProbeProfile
from bt_probe.collapse.threshold import ThresholdDetector
from bt_probe.errors import RunError
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import Material, load_materials
from bt_probe.model.testbed import Testbed, parse_testbed
from bt_probe.robot import backend_table
from bt_probe.robot.backend import Capability, ground_truth
from bt_probe.robot.facade import Robot
from bt_probe.run import runner
from bt_probe.run.engine import Engine, EngineSpec, TaskError
from bt_probe.run.tick import Ticker

LEG = "FR"
#: What a backend needs to make a dataset the fast way.
NEEDS = (Capability.GROUND_TRUTH, Capability.SNAPSHOT, Capability.REGION_MATERIAL)
#: Ticks after which a probe that has not ended is a bug, not a data point.
MAX_TICKS = 5000
#: Posed worlds a prober keeps at most (PyBullet: about 30 MB each); the least recently used
#: is closed first. `generate` runs probes grouped by where their region lies, so that each
#: world is posed about once.
MAX_WORLDS = 16
#: The material a world is posed on for each kind of tile (collapsible or not), where a
#: backend cannot change a tile's kind (any of the kind: the foot waits over it).
POSE_MATERIALS = {True: "styrofoam", False: "wood"}


def scaled_material(base: Material, p: ProbeParams) -> Material:
    """`base` with its stiffness, strength and damping scaled by the probe's factors."""
    return dataclasses.replace(
        base,
        stiffness=base.stiffness * p.stiffness_scale,
        damping=base.damping * p.damping_scale,
        strength=base.strength * p.strength_scale if base.collapsible else base.strength,
    )


#: The key the probed (scaled) material has in a probe testbed's table, apart from the
#: table's own names, so that probing scaled wood does not scale the wooden platform too.
PROBED = "probed"


def probe_testbed(
    point: np.ndarray,
    material: Material,
    materials: dict[str, Material],
    offset: tuple[float, float] = (0.0, 0.0),
) -> Testbed:
    """The flat testbed's platform with one region of `material` centred on `point` +
    `offset` (an edge probe's region: `ProbeParams.region_dx`, `region_dy`).

    Only the region has `material`; the platform is the table's wood, whatever is probed.
    (Before the PyBullet dataset, a probe of wood scaled the platform's wood as well: the
    shipped kinematic dataset, probes.csv, was made that way.)
    """
    mats = {**materials, PROBED: material}
    doc = {
        "name": f"probe-{material.name}",
        "length": 1.5,
        "width": 1.0,
        "panel_width": 0.09,
        "height": 0.3,
        "start": {"x": 0.42, "y": 0.0, "yaw": 0.0},
        "goal_x": 0.95,
        "region": [
            {
                "name": material.name,
                "x": float(point[0]) + offset[0],
                "y": float(point[1]) + offset[1],
                "size_x": PROBE_REGION_SIZE,
                "size_y": PROBE_REGION_SIZE,
                "material": PROBED,
            }
        ],
    }
    return parse_testbed(Table(doc, Path(f"{doc['name']}.toml"), ""), mats)


def sensed(profile: ProbeProfile, p: ProbeParams) -> ProbeProfile:
    """`profile` as a robot with `p`'s noise senses it: N(0, noise_n) added to every force
    sample (seeded by the probe), the noise declared."""
    rng = np.random.default_rng(p.noise_seed)
    return dataclasses.replace(
        profile,
        force=list(np.asarray(profile.force) + rng.normal(0.0, p.noise_n, len(profile.force))),
        noise=p.noise_n,
    )


def row_of(p: ProbeParams, collapsed: bool, profile: ProbeProfile) -> ProbeRow:
    """The dataset row of a probe: every feature (`FEATURE_NAMES`) and the give-way rule's
    verdict, both on the profile as sensed with the probe's noise."""
    if not profile.force:
        return ProbeRow(p, collapsed, (0.0,) * N_FEATURES, False)
    noisy = sensed(profile, p)
    return ProbeRow(p, collapsed, tuple(float(v) for v in noisy.features()), gave_way(noisy))


class PoseOverProbe(WalkBehaviour):
    """ProbeStep's moves up to its push, from the pieces: pose for the probe, lift the foot
    over the probe point, then hand `at_push(index, point)` the state where the push begins.

    `at_push` runs inside the tick that would start the push, before that tick's commands go
    to the robot: exactly where a whole ProbeStep's push begins. FAILURE if the robot cannot
    be posed or the point is out of reach (no push to begin)."""

    def __init__(self, leg: str, at_push: Callable[[int, np.ndarray], None]) -> None:
        super().__init__(name=f"pose over {leg}'s probe")
        self.leg, self.at_push = leg, at_push

    def run(self) -> Task:
        i, point = yield from _over_the_probe_point(self.walker, self.leg)
        if point is None:
            return Status.FAILURE
        self.at_push(i, point.copy())
        return Status.SUCCESS


def _over_the_probe_point(
    w: Walker, leg: str
) -> Generator[None, None, tuple[int, np.ndarray | None]]:
    """ProbeStep's moves before its push: pose for the probe, refuse a point out of reach,
    lift the foot over it. Returns the leg's index and the probe point (None: no push)."""
    i = w.robot.index(leg)
    target_xy = probing.probe_target(w, leg)
    point = on_ground(target_xy)
    if (yield from probing.pose_for_probe(w, i, target_xy)) != Status.SUCCESS:
        return i, None
    if not probing.reachable(w, i, point):
        return i, None
    yield from probing.lift_over(w, i, point)
    return i, point


class Push(WalkBehaviour):
    """ProbeStep's push alone: foot `index` on `point`, to `force`, at `speed` (None: the
    probe speed); keeps the profile."""

    def __init__(
        self, index: int, point: np.ndarray, force: float, speed: float | None = None
    ) -> None:
        super().__init__(name="push")
        self.index, self.point, self.force, self.speed = index, point, force, speed
        self.profile: ProbeProfile | None = None

    def run(self) -> Task:
        w = self.walker
        self.profile = yield from probing.push(w, self.index, self.point, self.force, self.speed)
        return Status.SUCCESS


class FullProbe(WalkBehaviour):
    """A whole probe from the pieces (posing, push, decision, standing on or lifting off),
    pushing to a given force instead of the one the posed robot would aim for."""

    def __init__(
        self, leg: str, force: float, detector: Detector, speed: float | None = None
    ) -> None:
        super().__init__(name=f"probe {leg}")
        self.leg, self.force, self.decider, self.speed = leg, force, detector, speed
        self.profile: ProbeProfile | None = None

    def run(self) -> Task:
        w = self.walker
        i, point = yield from _over_the_probe_point(w, self.leg)
        if point is None:
            return Status.FAILURE
        own = probing.target_force(w, i, point[:2])  # "untested" is judged against this
        self.profile = yield from probing.push(w, i, point, self.force, self.speed)
        verdict = probing.decide(
            self.decider, self.profile, own, w.robot.desc.motion.probe_min_fraction
        )
        yield from (probing.stand_on if verdict.held else probing.lift_clear)(w, i, point)
        return Status.SUCCESS


def run_push(
    robot: Robot, index: int, point: np.ndarray, p: ProbeParams, speed: float | None = None
) -> ProbeProfile:
    """Push foot `index` on `point` to `p`'s target force at `speed` (None: the probe speed),
    one control period a tick on `robot`; the recorded force/displacement profile."""
    push = Push(index, point, p.target_force, speed)
    ticker = Ticker(push, robot)
    ticker.run(MAX_TICKS)
    if push.profile is None:
        raise RunError(f"{p.material}: the push did not end in {MAX_TICKS} ticks")
    return push.profile


def _probe_point() -> np.ndarray:
    """Where the probing leg's first probe lands from the start stance on flat ground."""
    walk = runner.prepare(runner.RunSpec(testbed="flat"))
    return walk.ledger.primary_target(LEG, walk.robot.feet_xy())


def robot_state(robot: Robot) -> dict[str, Any]:
    """A copy of the Robot facade's own state (commands, IK warm start, readings), backend
    apart: what `restore_robot_state` puts back."""
    return {k: copy.deepcopy(v) for k, v in vars(robot).items() if k != "backend"}


def restore_robot_state(robot: Robot, state: dict[str, Any]) -> None:
    """Put a `robot_state` copy back (copied again, so the saved state is never mutated)."""
    for k, v in state.items():
        setattr(robot, k, copy.deepcopy(v))


class PosedWorld:
    """One world of `backend` with the robot posed over the probe point, and its snapshot."""

    def __init__(
        self,
        backend: str,
        point_xy: np.ndarray,
        base: Material,
        materials: dict[str, Material],
        offset: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        testbed = probe_testbed(point_xy, base, materials, offset)
        self.walk = runner.prepare(runner.RunSpec(testbed=testbed, backend=backend))
        self.robot = self.walk.robot
        self.backend = self.walk.backend
        saved: list[tuple[Any, dict[str, Any], int, np.ndarray]] = []

        def at_push(i: int, point: np.ndarray) -> None:
            saved.append((self.backend.snapshot(), robot_state(self.robot), i, point))  # type: ignore[attr-defined]

        ticker = Ticker(PoseOverProbe(LEG, at_push), self.robot)
        try:
            ticker.run(MAX_TICKS)
        except BaseException:
            self.backend.close()
            raise
        if not saved:
            self.backend.close()
            raise RunError(f"{LEG}: the probe never reached its push ({backend})")
        self.snap, self.state, self.index, self.point = saved[0]

    def restore(self) -> None:
        """Back to the posed state: the backend (its snapshot) and the Robot facade."""
        self.backend.restore(self.snap)  # type: ignore[attr-defined]
        restore_robot_state(self.robot, self.state)

    def close(self) -> None:
        self.backend.close()


class Prober:
    """Probe after probe on one backend, each from the same posed state (the fast path).

    The robot is posed over a wooden tile exactly as ProbeStep poses it, and the backend
    snapshotted where the push would begin. Each probe restores that snapshot, gives the
    region the probe's scaled material and runs only the push; the label is the backend's
    ground truth (did the region give way). A backend that cannot turn a tile into another
    kind (PyBullet: a collapsible tile is a dynamic body held by a constraint, a fixed one
    is static) refuses with ValueError, and probes of that kind get a world of their own,
    posed over styrofoam. The tile is not touched before the push, so on PyBullet posing
    over it does not depend on its material: on a fixed tile a probe here gives
    bit-identically the features of a whole probe on a world built for its material
    (`probe_full`); on a held tile they differ a little (the restore's fresh holding
    constraint, `PyBulletBackend.restore`: 21 probes, every label the same, max force within
    1.7 N, displacements within 0.4 mm). On PyBullet about 0.5 s a probe against 3.4 s.
    (On the kinematic robot a foot waiting just over a soft tile already touches it, so
    there the posing material matters a little: every kind is posed over wood.)
    """

    def __init__(
        self,
        backend: str = "kinematic",
        materials: dict[str, Material] | None = None,
        speed: float | None = None,
    ):
        backend_table.require(backend, *NEEDS, purpose="probe datasets")
        self.backend = backend
        #: the push speed (m/s; None: the robot's probe speed)
        self.speed = speed
        self.materials = materials or load_materials()
        self.point_xy = _probe_point()
        self._worlds: OrderedDict[tuple[str, tuple[float, float]], PosedWorld] = OrderedDict()
        #: The posing material that probes of each kind (collapsible or not) start from.
        self._home: dict[bool, str] = {}

    def world(self, pose_material: str, offset: tuple[float, float] = (0.0, 0.0)) -> PosedWorld:
        """The world posed over a tile of `pose_material` centred `offset` from the probe
        point, posed on first use."""
        key = (pose_material, offset)
        if key in self._worlds:
            self._worlds.move_to_end(key)
            return self._worlds[key]
        if len(self._worlds) >= MAX_WORLDS:
            _, oldest = self._worlds.popitem(last=False)
            oldest.close()
        base = self.materials[pose_material]
        world = PosedWorld(self.backend, self.point_xy, base, self.materials, offset)
        self._worlds[key] = world
        return world

    def world_for(self, material: Material, offset: tuple[float, float] = (0.0, 0.0)) -> PosedWorld:
        """A posed world restored to its snapshot, its tile (centred `offset` from the probe
        point) given `material`."""
        kind = material.collapsible
        for name in (self._home.get(kind, "wood"), POSE_MATERIALS[kind]):
            w = self.world(name, offset)
            w.restore()
            try:
                w.backend.set_region_material(0, material)  # type: ignore[attr-defined]
            except ValueError:  # this backend's tiles cannot change kind
                continue
            self._home[kind] = name
            return w
        raise RunError(f"{self.backend}: cannot give the probed tile {material.name!r}")

    def push(self, p: ProbeParams) -> tuple[ProbeProfile, bool]:
        """Probe `p` from the posed state: the profile as measured (no noise added), and
        whether the region gave way."""
        offset = (p.region_dx, p.region_dy)
        w = self.world_for(scaled_material(self.materials[p.material], p), offset)
        profile = run_push(w.robot, w.index, w.point, p, self.speed)
        truth = ground_truth(w.backend)
        assert truth is not None
        return profile, bool(truth.collapses)

    def probe(self, p: ProbeParams) -> ProbeRow:
        """Probe `p`: its dataset row (noise on the force samples, label from ground truth)."""
        profile, collapsed = self.push(p)
        return row_of(p, collapsed, profile)

    def close(self) -> None:
        """Release every world this prober made."""
        for w in self._worlds.values():
            w.close()
        self._worlds.clear()

    def __enter__(self) -> Prober:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def probe_full(
    p: ProbeParams, backend: str, materials: dict[str, Material], speed: float | None = None
) -> ProbeRow:
    """One whole probe (posing included) on a fresh `backend` world for this probe, pushed at
    `speed` (None: the probe speed)."""
    backend_table.require(backend, Capability.GROUND_TRUTH, purpose="probe datasets")
    testbed = probe_testbed(
        _probe_point(),
        scaled_material(materials[p.material], p),
        materials,
        (p.region_dx, p.region_dy),
    )
    walk = runner.prepare(runner.RunSpec(testbed=testbed, backend=backend))
    probe = FullProbe(LEG, p.target_force, ThresholdDetector(), speed)
    ticker = Ticker(probe, walk.robot)
    try:
        ticker.run(MAX_TICKS)
        truth = ground_truth(walk.backend)
    finally:
        walk.backend.close()
    if probe.profile is None or truth is None:
        raise RunError(f"{p.material}: {backend}: the probe did not finish")
    return row_of(p, bool(truth.collapses), probe.profile)


#: Probes per task handed to a worker process: small enough for a smooth progress bar and an
#: even share between workers, large enough that the hand-over costs nothing.
CHUNK = 10

#: This process's probers, one per backend, made on first use (a worker keeps its posed
#: worlds for every chunk it is given).
_PROBERS: dict[tuple[str, float | None], Prober] = {}


def _prober(backend: str, speed: float | None) -> Prober:
    if (backend, speed) not in _PROBERS:
        _PROBERS[backend, speed] = Prober(backend, speed=speed)
    return _PROBERS[backend, speed]


def _chunk(task: tuple[str, list[ProbeParams], float | None]) -> list[ProbeRow]:
    """One worker task: these probes on this process's prober for the backend and speed."""
    backend, plan, speed = task
    prober = _prober(backend, speed)
    return [prober.probe(p) for p in plan]


def generate(
    plan: list[ProbeParams],
    backend: str = "kinematic",
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    fast: bool = True,
    scheduler: str | None = None,
    speed: float | None = None,
) -> list[ProbeRow]:
    """Run every probe of `plan` on `backend`, each pushed at `speed` (m/s; None: the robot's
    probe speed); rows in plan order, the same for any engine.

    Every probe starts from the same posed state (`Prober`), so a row does not depend on
    which probes ran before it in a worker: the plan, grouped by where each probe's region
    lies (so that each posed world is made about once), is cut into chunks of `CHUNK` probes,
    the engine's workers (`workers` local processes, or the Dask cluster at `scheduler`;
    `bt_probe.run.engine`) take them as they come, and the rows are put back in plan order.
    `progress(k)` is called with the number of probes done so far. `fast=False` runs each
    probe as a whole probe on a fresh world (`probe_full`, about seven times slower on
    PyBullet), in this process: the reference the fast path is checked against.
    """
    if not fast:
        materials = load_materials()
        return list(_each(lambda p: probe_full(p, backend, materials, speed), plan, progress))
    backend_table.require(backend, *NEEDS, purpose="probe datasets")
    engine = EngineSpec(workers, scheduler)
    # grouped by where the region lies (each posed world made about once), put back after
    order = sorted(range(len(plan)), key=lambda i: (plan[i].region_dx, plan[i].region_dy))
    grouped = [plan[i] for i in order]
    if not engine.distributed or len(plan) <= CHUNK:
        with Prober(backend, speed=speed) as prober:
            done_rows = list(_each(prober.probe, grouped, progress))
    else:
        chunks = [grouped[k : k + CHUNK] for k in range(0, len(grouped), CHUNK)]
        parts: list[list[ProbeRow] | None] = [None] * len(chunks)
        done = 0
        with Engine(engine) as eng:
            for k, rows in eng.map(_chunk, [(backend, c, speed) for c in chunks]):
                if isinstance(rows, TaskError):
                    raise RunError(
                        f"probes {_plan_numbers(order[k * CHUNK : (k + 1) * CHUNK])}: {rows}"
                    )
                parts[k] = rows
                done += len(chunks[k])
                if progress is not None:
                    progress(done)
        done_rows = [r for part in parts if part is not None for r in part]
    out: list[ProbeRow | None] = [None] * len(plan)
    for i, row in zip(order, done_rows, strict=True):
        out[i] = row
    return [r for r in out if r is not None]


def _plan_numbers(indices: list[int]) -> str:
    """Plan positions for an error line: "3, 17, 40" (at most five, then how many more)."""
    shown = ", ".join(str(i) for i in sorted(indices)[:5])
    return shown + (f" and {len(indices) - 5} more" if len(indices) > 5 else "")


def _each(
    fn: Callable[[ProbeParams], ProbeRow],
    plan: Iterable[ProbeParams],
    progress: Callable[[int], None] | None,
) -> Iterable[ProbeRow]:
    for k, p in enumerate(plan):
        yield fn(p)
        if progress is not None:
            progress(k + 1)
