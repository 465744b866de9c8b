"""Generate labelled probes in simulation (runner layer: joins ProbeStep to a backend).

Each probe is the right front leg of the hexapod probing one 16 x 16 cm region of a material
on a small wooden testbed made in memory, the material's stiffness, strength and damping
scaled around the shipped values (`bt_probe.collapse.dataset.sample_plan`), the push aimed at a
drawn target force, and Gaussian noise put on the torque-derived force samples before the
features are taken. The label is the backend's ground truth: did the region give way.

Both backends, one push: every probe runs `ProbeStep.push`, the behaviour's own push-and-hold
loop, from a robot posed exactly as ProbeStep poses it (centroid, then favourable point, then
the foot over the probe point).

- kinematic (`KinematicProber`): the robot is posed once; each probe starts from a copy of
  that state with the region's material swapped in and runs only the push. The kinematic
  backend is static: it ignores damping (the `damping_scale` column is drawn but has no effect
  there).
- pybullet (`PyBulletProber`, the issue's target): the robot is posed once per kind of tile in
  one PyBullet world and the simulation snapshotted where the push begins
  (`PyBulletBackend.snapshot`: PyBullet's saveState and the backend's Python-side state, with
  the Robot facade's state copied beside it). Each probe restores the snapshot, gives the
  region the probe's material (`set_region_material`) and runs only the push: the same probe
  twice gives identical rows, whatever ran in between. `probe_full` is the reference it is
  checked against: a whole ProbeStep (posing included) on a fresh world built for that
  probe's material, about seven times slower.

`generate` runs a plan on either, in worker processes if asked; rows come back in plan order.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.behaviours.probe_step import ProbeStep
from bt_probe.collapse.dataset import ProbeParams, ProbeRow
from bt_probe.collapse.profile import Decision, ProbeProfile, ThresholdDetector
from bt_probe.errors import RunError
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import Material, load_materials
from bt_probe.model.testbed import Testbed, parse_testbed
from bt_probe.robot.facade import Robot
from bt_probe.run import runner
from bt_probe.testing.harness import Ticker, make_robot

LEG = "FR"
BACKENDS = ("kinematic", "pybullet")
#: Ticks after which a probe that has not ended is a bug, not a data point.
MAX_TICKS = 5000
#: The material a PyBullet world is posed on, for a collapsible tile and for a fixed one
#: (any of the kind: the foot does not touch the tile before the push).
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


def probe_testbed(point: np.ndarray, material: Material, materials: dict[str, Material]) -> Testbed:
    """The flat testbed's platform with one region of `material` centred on `point`.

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
                "x": float(point[0]),
                "y": float(point[1]),
                "size_x": 0.16,
                "size_y": 0.16,
                "material": PROBED,
            }
        ],
    }
    return parse_testbed(Table(doc, Path(f"{doc['name']}.toml"), ""), mats)


def noisy_features(profile: ProbeProfile, p: ProbeParams) -> tuple[float, float, float, float]:
    """The four features of `profile` with N(0, noise_n) added to every force sample."""
    if not profile.force:
        return (0.0, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(p.noise_seed)
    noisy = ProbeProfile(
        list(profile.time),
        list(np.asarray(profile.force) + rng.normal(0.0, p.noise_n, len(profile.force))),
        list(profile.displacement),
    )
    f = noisy.features()
    return (float(f[0]), float(f[1]), float(f[2]), float(f[3]))


class _Posed(ProbeStep):
    """ProbeStep up to the push: keeps a copy of the robot over the probe point, then stops."""

    snapshot: tuple[Robot, int, np.ndarray] | None = None

    def push(self, i, point, f_target, profile):  # type: ignore[override]
        self.snapshot = (copy.deepcopy(self._r()), i, np.asarray(point, dtype=float).copy())
        return None
        yield  # a generator like the method it replaces


def run_push(
    step: ProbeStep, robot: Robot, index: int, point: np.ndarray, p: ProbeParams
) -> ProbeProfile:
    """Run ProbeStep's own push (and hold) of foot `index` on `point` to `p`'s target force,
    one control period at a time on `robot`; the recorded force/displacement profile."""
    step.robot = robot
    profile = ProbeProfile()
    push = step.push(index, point, p.target_force, profile)
    for _ in range(MAX_TICKS):
        try:
            next(push)
        except StopIteration:
            return profile
        robot.apply()
        robot.step()
    raise RunError(f"{p.material}: the push did not end in {MAX_TICKS} ticks")


class KinematicProber:
    """Probe after probe on the kinematic backend, each from the same posed state."""

    def __init__(self, materials: dict[str, Material] | None = None) -> None:
        self.materials = materials or load_materials()
        robot, ledger, _ = make_robot("flat")
        self.point_xy = ledger.primary_target(LEG, robot.feet_xy())
        testbed = probe_testbed(self.point_xy, self.materials["wood"], self.materials)
        robot, _, _ = make_robot(testbed)
        posed = _Posed(leg=LEG)
        ticker = Ticker(posed, robot)
        for _ in range(MAX_TICKS):
            ticker.tick()
            if posed.snapshot is not None:
                break
        if posed.snapshot is None:
            raise RunError(f"{LEG}: the probe never reached its push")
        self.robot, self.index, self.point = posed.snapshot
        self.step = ProbeStep(leg=LEG)

    def probe(self, p: ProbeParams) -> ProbeRow:
        material = scaled_material(self.materials[p.material], p)
        r = copy.deepcopy(self.robot)
        r.backend.testbed = probe_testbed(self.point_xy, material, self.materials)
        r.backend.collapsed = np.zeros(1, dtype=bool)
        r.backend.events = []
        profile = run_push(self.step, r, self.index, self.point, p)
        return ProbeRow(p, bool(r.backend.truth().collapses), noisy_features(profile, p))


class _PosedHere(ProbeStep):
    """ProbeStep up to the push: calls `at_push(i, point)` there (nothing copied), then stops.

    The callback runs inside the tick that would start the push, before that tick's
    `apply`/`step`: exactly where the full ProbeStep's push begins.
    """

    at_push: Callable[[int, np.ndarray], None] | None = None

    def push(self, i, point, f_target, profile):  # type: ignore[override]
        if self.at_push is not None:
            self.at_push(i, np.asarray(point, dtype=float).copy())
        return None
        yield  # a generator like the method it replaces


def robot_state(robot: Robot) -> dict[str, Any]:
    """A copy of the Robot facade's own state (commands, IK warm start, readings), backend
    apart: what `restore_robot_state` puts back."""
    return {k: copy.deepcopy(v) for k, v in vars(robot).items() if k != "backend"}


def restore_robot_state(robot: Robot, state: dict[str, Any]) -> None:
    """Put a `robot_state` copy back (copied again, so the saved state is never mutated)."""
    for k, v in state.items():
        setattr(robot, k, copy.deepcopy(v))


class _PosedWorld:
    """One PyBullet world with the robot posed over the probe point, and its snapshot."""

    def __init__(
        self, point_xy: np.ndarray, base: Material, materials: dict[str, Material]
    ) -> None:
        testbed = probe_testbed(point_xy, base, materials)
        self.walk = runner.prepare(runner.RunSpec(testbed=testbed, backend="pybullet"))
        self.robot = self.walk.robot
        self.backend = self.walk.backend
        self.saved: tuple[Any, dict[str, Any], int, np.ndarray] | None = None

        def at_push(i: int, point: np.ndarray) -> None:
            self.saved = (self.backend.snapshot(), robot_state(self.robot), i, point)

        posed = _PosedHere(leg=LEG)
        posed.at_push = at_push
        ticker = Ticker(posed, self.robot, detector=ThresholdDetector())
        try:
            for _ in range(MAX_TICKS):
                ticker.tick()
                if self.saved is not None:
                    break
        except BaseException:
            self.backend.close()
            raise
        if self.saved is None:
            self.backend.close()
            raise RunError(f"{LEG}: the probe never reached its push (pybullet)")
        self.snap, self.state, self.index, self.point = self.saved

    def restore(self) -> None:
        """Back to the posed state: PyBullet, the backend's Python state, the Robot facade."""
        self.backend.restore(self.snap)
        restore_robot_state(self.robot, self.state)

    def close(self) -> None:
        self.backend.close()


class PyBulletProber:
    """Probe after probe on PyBullet, each from the same posed state (the fast path).

    The robot is posed once per kind of tile (a collapsible tile is dynamic and held by a
    constraint, a non-collapsible one is static, and a tile cannot change kind), exactly as
    ProbeStep poses it, and the simulation is snapshotted where the push would begin. Each
    probe restores that snapshot, gives the region the probe's scaled material
    (`PyBulletBackend.set_region_material`) and runs only `ProbeStep.push`; the label is
    PyBullet's ground truth (was the tile released). The tile is not touched before the push,
    so posing over it does not depend on its material: on a fixed tile a probe here gives
    bit-identically the features of a whole ProbeStep on a world built for its material
    (`probe_full`); on a held tile they differ a little (the restore's fresh holding
    constraint, `PyBulletBackend.restore`: 21 probes, every label the same, max force within
    1.7 N, displacements within 0.4 mm). About 0.5 s a probe against 3.4 s.
    """

    def __init__(self, materials: dict[str, Material] | None = None) -> None:
        self.materials = materials or load_materials()
        robot, ledger, _ = make_robot("flat")
        self.point_xy = ledger.primary_target(LEG, robot.feet_xy())
        self.step = ProbeStep(leg=LEG)
        self._worlds: dict[bool, _PosedWorld] = {}

    def world(self, collapsible: bool) -> _PosedWorld:
        """The posed world for a collapsible (or a fixed) tile, posed on first use."""
        if collapsible not in self._worlds:
            base = self.materials[POSE_MATERIALS[collapsible]]
            self._worlds[collapsible] = _PosedWorld(self.point_xy, base, self.materials)
        return self._worlds[collapsible]

    def probe(self, p: ProbeParams) -> ProbeRow:
        material = scaled_material(self.materials[p.material], p)
        w = self.world(material.collapsible)
        w.restore()
        w.backend.set_region_material(0, material)
        profile = run_push(self.step, w.robot, w.index, w.point, p)
        return ProbeRow(p, bool(w.backend.truth().collapses), noisy_features(profile, p))

    def close(self) -> None:
        """Disconnect every PyBullet world this prober made."""
        for w in self._worlds.values():
            w.close()
        self._worlds.clear()

    def __enter__(self) -> PyBulletProber:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _AimedProbe(ProbeStep):
    """ProbeStep pushing to a given target force instead of the robot's own."""

    target_force = 0.0

    def push(self, i, point, f_target, profile):  # type: ignore[override]
        return (yield from super().push(i, point, self.target_force, profile))


class _Recorder:
    """A detector that keeps the profile it was shown (and answers like the threshold rule)."""

    def __init__(self) -> None:
        self.profile: ProbeProfile | None = None

    def decide(self, profile: ProbeProfile) -> Decision:
        self.profile = profile
        return ThresholdDetector().decide(profile)


def probe_full(p: ProbeParams, backend: str, materials: dict[str, Material]) -> ProbeRow:
    """One whole ProbeStep (posing included) on a fresh `backend` world for this probe."""
    robot, ledger, _ = make_robot("flat")
    point = ledger.primary_target(LEG, robot.feet_xy())
    testbed = probe_testbed(point, scaled_material(materials[p.material], p), materials)
    walk = runner.prepare(runner.RunSpec(testbed=testbed, backend=backend))
    rec = _Recorder()
    step = _AimedProbe(leg=LEG)
    step.target_force = p.target_force
    ticker = Ticker(step, walk.robot, detector=rec)
    try:
        ticker.run(MAX_TICKS)
        truth = walk.backend.truth()
    finally:
        walk.backend.close()
    if rec.profile is None:
        raise RunError(f"{p.material}: {backend}: the probe did not finish")
    return ProbeRow(p, bool(truth.collapses), noisy_features(rec.profile, p))


#: Probes per task handed to a worker process: small enough for a smooth progress bar and an
#: even share between workers, large enough that the hand-over costs nothing.
CHUNK = 10

#: This process's probers, one per backend, made on first use (a worker keeps its posed
#: worlds for every chunk it is given).
_PROBERS: dict[str, KinematicProber | PyBulletProber] = {}


def _prober(backend: str) -> KinematicProber | PyBulletProber:
    if backend not in _PROBERS:
        _PROBERS[backend] = KinematicProber() if backend == "kinematic" else PyBulletProber()
    return _PROBERS[backend]


def _chunk(backend: str, plan: list[ProbeParams]) -> list[ProbeRow]:
    """One worker task: these probes on this process's prober for `backend`."""
    prober = _prober(backend)
    return [prober.probe(p) for p in plan]


def generate(
    plan: list[ProbeParams],
    backend: str = "kinematic",
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    fast: bool = True,
) -> list[ProbeRow]:
    """Run every probe of `plan` on `backend`; rows in plan order, the same for any `workers`.

    Every probe starts from the same posed state (`KinematicProber`, `PyBulletProber`), so a
    row does not depend on which probes ran before it in a worker: the plan is cut into
    chunks of `CHUNK` probes, `workers` processes take them as they come, and the rows are
    put back in plan order. `progress(k)` is called with the number of probes done so far.
    `fast=False` runs each PyBullet probe as a whole ProbeStep on a fresh world
    (`probe_full`, about seven times slower), in this process: the reference the fast path
    is checked against.
    """
    if backend not in BACKENDS:
        raise RunError(f"unknown backend {backend!r} (available: {', '.join(BACKENDS)})")
    if backend == "pybullet" and not fast:
        materials = load_materials()
        return list(_each(lambda p: probe_full(p, backend, materials), plan, progress))
    if workers <= 1 or len(plan) <= CHUNK:
        prober = KinematicProber() if backend == "kinematic" else PyBulletProber()
        try:
            return list(_each(prober.probe, plan, progress))
        finally:
            if isinstance(prober, PyBulletProber):
                prober.close()
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    chunks = [plan[k : k + CHUNK] for k in range(0, len(plan), CHUNK)]
    parts: list[list[ProbeRow] | None] = [None] * len(chunks)
    done = 0
    # spawn, not fork: the parent may hold threads (a progress bar's) and a PyBullet module
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(workers, len(chunks)), mp_context=ctx) as pool:
        futures = {pool.submit(_chunk, backend, c): k for k, c in enumerate(chunks)}
        for f in as_completed(futures):
            parts[futures[f]] = f.result()
            done += len(chunks[futures[f]])
            if progress is not None:
                progress(done)
    return [r for part in parts if part is not None for r in part]


def _each(
    fn: Callable[[ProbeParams], ProbeRow],
    plan: Iterable[ProbeParams],
    progress: Callable[[int], None] | None,
) -> Iterable[ProbeRow]:
    for k, p in enumerate(plan):
        yield fn(p)
        if progress is not None:
            progress(k + 1)
