"""Run a walk tree against a backend until it succeeds, fails, falls or times out.

The runner is where the pieces meet (DESIGN.md §1): it loads the robot and testbed, builds the
backend and the Robot facade, seeds the blackboard, and then, once per control period, ticks
the tree, applies the commands, steps the backend and watches for alerts. The outcome comes
from the tree and, where the backend has it, ground truth (a fall, the collapses).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from bt_probe.bt.loader import load_tree
from bt_probe.bt.tick_statuses import TickedVisitor, status_letters
from bt_probe.errors import Terminated
from bt_probe.model.kinematics import IK_TOLERANCE
from bt_probe.model.robot_description import RobotDescription, load_robot
from bt_probe.model.testbed import Testbed, load_testbed
from bt_probe.robot import backend_table
from bt_probe.robot.backend import (
    Backend,
    BackendFault,
    Capability,
    Truth,
    ground_truth,
    has,
)
from bt_probe.robot.facade import Robot
from bt_probe.run.result import Alert, RunResult
from bt_probe.run.series import SeriesRecorder
from bt_probe.run.tick import tick
from bt_probe.walk import blackboard_schema as bb
from bt_probe.walk.footholds import FootholdLedger
from bt_probe.walk.gait import start_pose
from bt_probe.walk.geometry import stability_margin
from bt_probe.walk.records import FootholdRecord, ProbeRecord


@dataclass(frozen=True)
class RunSpec:
    """What to run: which tree, robot, testbed and backend, with which seed and limits."""

    tree: str = "probe_walk"
    robot: str = "hexapod"
    testbed: str | Testbed = "experiment-a"
    backend: str = "kinematic"
    seed: int = 0
    max_time: float = 1200.0
    gait: str | None = None
    stance: str | None = None
    #: Shift of the start pose (m, world x and y) from the testbed's, e.g. a seeded jitter.
    start_offset: tuple[float, float] = (0.0, 0.0)
    #: The backend's settings by option name (its `OPTIONS`), e.g. {"port": "/dev/ttyUSB0"}
    #: for the servos or {"gui": True} for PyBullet; what is not given takes its default.
    #: Given as a mapping; kept as sorted (name, value) pairs so that a spec is hashable.
    backend_options: Mapping[str, Any] | tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        pairs = dict(self.backend_options).items()
        object.__setattr__(self, "backend_options", tuple(sorted(pairs)))

    @property
    def options(self) -> dict[str, Any]:
        """The backend's settings as a dict."""
        return dict(self.backend_options)


def make_backend(
    name: str, testbed: Testbed | None, seed: int, options: Mapping[str, Any] | None = None
) -> Backend:
    """A backend by name from the backend table (`bt_probe.robot.backend_table`)."""
    return backend_table.create(name, testbed, seed, options)


def dry_run(spec: RunSpec) -> tuple[bool, str]:
    """Survey the robot's hardware without writing anything (`bt-probe run --dry-run`).

    Returns whether every part (servo) is ready, and the report (one line per servo)."""
    entry = backend_table.require(spec.backend, Capability.SURVEY, purpose="--dry-run")
    desc = load_robot(spec.robot)
    backend = entry.create(None, spec.seed, spec.options)
    survey = backend.survey(desc)  # type: ignore[attr-defined]
    return bool(survey.ok), str(survey.text())


#: A joint is over-torqued from this fraction of its effort limit up: a motor saturates at
#: its limit (PyBullet's, a servo's), so over-torque shows as a torque held at the limit.
OVER_TORQUE_AT = 0.99


class AlertLog:
    """Alerts raised once when a condition starts, not on every tick it lasts."""

    def __init__(self) -> None:
        self.alerts: list[Alert] = []
        self._active: set[tuple[str, str | None]] = set()
        self._legs: dict[str, np.ndarray] = {}

    def check(
        self,
        kind: str,
        leg: str | None,
        active: bool,
        t: float,
        value: float | None = None,
        limit: float | None = None,
    ) -> None:
        key = (kind, leg)
        if active and key not in self._active:
            self.alerts.append(Alert(kind, round(t, 4), leg, _r(value), _r(limit)))
            self._active.add(key)
        elif not active:
            self._active.discard(key)

    def check_legs(
        self,
        kind: str,
        names: list[str],
        active: np.ndarray,
        t: float,
        values: np.ndarray,
        limits: np.ndarray,
    ) -> None:
        """`check` for every leg at once (`active`, `values`, `limits` per leg); only the legs
        whose condition changed since the last call are looked at."""
        was = self._legs.get(kind)
        changed = np.flatnonzero(active if was is None else active != was)
        for i in changed.tolist():
            self.check(kind, names[i], bool(active[i]), t, float(values[i]), float(limits[i]))
        self._legs[kind] = active.copy()


def _r(v: float | None, nd: int = 4) -> float | None:
    return None if v is None or not math.isfinite(v) else round(float(v), nd)


@dataclass
class Walk:
    """A walk ready to tick: the robot, tree, testbed and ledger, set up and seeded."""

    spec: RunSpec
    desc: RobotDescription
    testbed: Testbed
    backend: Backend
    robot: Robot
    tree: py_trees.trees.BehaviourTree
    ledger: FootholdLedger
    tree_file: Path


def prepare(
    spec: RunSpec,
    detector: Any = None,
    backend_factory: Callable[[Testbed], Backend] | None = None,
) -> Walk:
    """Load, check and set up everything a run needs; raises BtProbeError on bad input.

    `backend_factory` builds the backend from the testbed instead of `spec.backend` (the test
    kit uses it for a scripted robot)."""
    desc = load_robot(spec.robot)
    testbed = spec.testbed if isinstance(spec.testbed, Testbed) else load_testbed(spec.testbed)
    # Each run starts from an empty blackboard; behaviours register their keys when the tree
    # is built, so clear first, then load (a bad tree fails here, before anything starts).
    bb.clear()
    loaded = load_tree(spec.tree)
    direction = spec.gait or desc.gait.default
    stance = spec.stance or desc.gait.stance
    # the one start pose every process agrees on (the servo emulator's physics spawns it too)
    start = start_pose(desc, testbed, direction, stance, spec.start_offset)
    body, feet = start.body, start.feet[:, :2]
    if backend_factory is not None:
        backend = backend_factory(testbed)
    else:
        backend = make_backend(spec.backend, testbed, spec.seed, spec.options)
    robot = Robot(desc, backend)
    ledger = FootholdLedger.start(desc, feet, body.yaw, direction, stance)
    bb.seed(
        {
            bb.FOOTHOLDS: ledger,
            bb.PROBES: [],
            bb.OUTCOME: None,
            bb.GOAL_X: testbed.goal_x,
            bb.GAIT_STEP: 0,
            bb.PROBE_LEGS: tuple(desc.gait.probe_legs),
            bb.STEPS: 0,
        }
    )
    tree = py_trees.trees.BehaviourTree(loaded.root)
    tree.setup(robot=robot, detector=detector, clock=lambda: robot.time)
    # Set the tree up (models loaded) before the robot is brought up: on hardware the bus
    # then runs without a gap from bring-up to the first walk cycle.
    try:
        robot.start(body, feet)
    except BaseException:
        backend.close()
        raise
    return Walk(spec, desc, testbed, backend, robot, tree, ledger, Path(loaded.files[0]))


def run(
    spec: RunSpec,
    progress: bool | None = None,
    detector: Any = None,
    on_tick: Callable[[Walk], None] | None = None,
    backend_factory: Callable[[Testbed], Backend] | None = None,
    record_series: bool = True,
    groot2: int | None = None,
) -> tuple[RunResult, dict]:
    """Run one walk to its end. Returns the result and a detailed record for the run dir:
    the record's "ticks" (ticks.json) and, with `record_series`, "series" (series.npz,
    `bt_probe.run.series`) are the per-tick parts, for the caller to take out.

    `on_tick(walk)` is called after every backend step (checks and experiments that watch
    the walk as it goes, e.g. the force estimate against ground truth). `backend_factory`
    builds the backend instead of `spec.backend` (as in `prepare`). With `groot2` (a port),
    the running tree is served to Groot2's monitor (`bt_probe.run.groot2_publisher`).

    A BackendFault (a servo fault, a lost port) or, on the servo backend, a Ctrl-C ends the
    walk with outcome "fault": the backend's `safe_stop` runs, the alert "fault" is raised
    and the record keeps `backend_fault` (servo, leg, joint, fault, time, cycle)."""
    wall0 = time.perf_counter()
    walk = prepare(spec, detector, backend_factory)
    robot, tree, ledger, testbed = walk.robot, walk.tree, walk.ledger, walk.testbed
    alerts = AlertLog()
    margins: list[float] = []
    start_along = ledger.along(robot.body.xy)
    goal = testbed.goal_x - start_along
    bar = _progress_bar(goal, progress)
    nodes = list(tree.root.iterate())
    tick_statuses: list[str] = []
    ticked_rows: list[str] = []
    ticked = TickedVisitor()
    tree.visitors.append(ticked)
    outcome = "timeout"
    reason = ""
    backend_fault: dict | None = None
    limits_by_leg = ledger.limits
    names = list(robot.names)
    ik_limits = np.full(robot.n, IK_TOLERANCE)
    series = _series_recorder(walk) if record_series else None
    publisher = None
    if groot2 is not None:
        from bt_probe.bt.plugins import default_registry
        from bt_probe.run.groot2_publisher import Groot2Publisher

        try:
            publisher = Groot2Publisher(tree.root, default_registry(), groot2)
        except BaseException:
            walk.backend.close()
            raise
    try:
        while True:
            t = t_tick = robot.time  # when this period's commands go out
            tick(tree, robot)
            tick_statuses.append(status_letters(nodes))
            ticked_rows.append(ticked.row(nodes))
            if publisher is not None:
                publisher.update(tick_statuses[-1], ticked_rows[-1])
            bad = robot.ik_error > IK_TOLERANCE
            alerts.check_legs("workspace", names, bad, t, robot.ik_error, ik_limits)
            if on_tick is not None:
                on_tick(walk)
            t = robot.time
            lim = limits_by_leg()
            over = robot.stance & (robot.loads > lim)
            alerts.check_legs("force_limit", names, over, t, robot.loads, lim)
            if robot.sensed is not None:
                torque, effort = robot.leg_set.worst_torques(robot.sensed.tau)
                over = torque >= OVER_TORQUE_AT * effort
                alerts.check_legs("over_torque", names, over, t, torque, effort)
            stance = np.flatnonzero(robot.stance)
            margin = math.nan
            if len(stance) >= 3:
                margin = stability_margin(robot.body.xy, robot.feet[stance, :2])
                margins.append(margin)
            truth = ground_truth(walk.backend)
            if series is not None:
                series.tick(walk, t_tick, margin, lim, truth)
            if truth is not None and truth.fell:
                alerts.check("fall", None, True, t)
                outcome, reason = "fell", truth.fell
                break
            if bar is not None:
                bar.n = round(min(max(ledger.along(robot.body.xy) - start_along, 0.0), goal), 3)
                bar.refresh()
            status = tree.root.status
            if status == Status.SUCCESS:
                outcome, reason = "crossed", "reached the goal"
                break
            if status == Status.FAILURE:
                if py_trees.blackboard.Blackboard.get(bb.OUTCOME) == "stopped":
                    outcome, reason = "stopped", _feedback(tree) or "stopped"
                else:
                    outcome, reason = "fault", _feedback(tree) or "the walk tree failed"
                break
            if t >= spec.max_time:
                outcome, reason = "timeout", f"no end after {spec.max_time:g} s"
                break
    except BackendFault as fault:
        walk.backend.safe_stop()
        outcome, reason, backend_fault = "fault", str(fault), fault.to_dict()
        t = robot.time if fault.time is None else fault.time
        alerts.check("fault", fault.leg, True, t)
    except KeyboardInterrupt as stop:
        walk.backend.safe_stop()
        if has(walk.backend, Capability.GROUND_TRUTH):
            raise  # a simulation is simply interrupted
        # on the robot a Ctrl-C (or a SIGTERM) is the operator's stop: keep the walk's record
        how = "terminated (SIGTERM)" if isinstance(stop, Terminated) else "interrupted (Ctrl-C)"
        outcome, reason = "fault", how
        backend_fault = BackendFault(reason, time=robot.time).to_dict()
        alerts.check("fault", None, True, robot.time)
    finally:
        if bar is not None:
            bar.close()
        tree.interrupt()
        walk.backend.close()
        if publisher is not None:
            publisher.close()
    probes: list[ProbeRecord] = py_trees.blackboard.Blackboard.get(bb.PROBES)
    truth = ground_truth(walk.backend)
    encountered = detected = None
    collapses: list[dict[str, Any]] | None = None
    if truth is not None:
        collapses = [{**e.__dict__, "detected": detection(e, probes)} for e in truth.collapses]
        encountered = len(collapses)
        detected = sum(1 for c in collapses if c["detected"] is not None)
    result = RunResult(
        outcome=outcome,
        distance_m=round(ledger.along(robot.body.xy) - start_along, 4),
        steps=int(py_trees.blackboard.Blackboard.get(bb.STEPS)),
        probes=len(probes),
        collapses_encountered=encountered,
        collapses_detected=detected,
        min_stability_margin_m=_r(min(margins)) if margins else None,
        mean_stability_margin_m=_r(float(np.mean(margins))) if margins else None,
        alerts=alerts.alerts,
        sim_time_s=round(robot.time, 4),
        wall_time_s=round(time.perf_counter() - wall0, 3),
        seed=spec.seed,
        tree=spec.tree,
        testbed=testbed.name,
        backend=spec.backend,
    )
    record = {
        "reason": reason,
        "tree_file": str(walk.tree_file),
        "testbed_file": str(testbed.source) if testbed.source else None,
        "robot": walk.desc.name,
        "gait": ledger.direction,
        "stance": ledger.stance,
        "probes": [p.to_json() for p in probes],
        "footholds": [f.to_json() for f in ledger.summary()],
        "collapses": collapses,
        "final_stability_margin_m": _r(margins[-1]) if margins else None,
        "detectors": _detectors(nodes),
        "backend_fault": backend_fault,
        "end": _end_stance(walk, truth),
    }
    record["ticks"] = {
        "period_s": getattr(walk.backend, "period", walk.desc.control_period),
        "nodes": [n.name for n in nodes],
        "statuses": tick_statuses,
        "ticked": ticked_rows,
    }
    if series is not None:
        record["series"] = series.arrays(walk)
    return result, record


class _TickSeries:
    """Feeds a SeriesRecorder from the walk after each tick (`bt_probe.run.series`)."""

    def __init__(self, walk: Walk, recorder: SeriesRecorder) -> None:
        self.recorder = recorder
        self._paths: dict[int, int] = {}
        self._mass = walk.desc.body.mass
        self._no_truth = np.full(walk.robot.n, np.nan)
        self._no_torque = np.full(recorder.effort.shape, np.nan)

    def node_index(self, tree: py_trees.trees.BehaviourTree) -> int:
        """The path-table index of the deepest running node."""
        tip = tree.root.tip()
        if tip is None:
            return 0
        index = self._paths.get(id(tip))
        if index is None:
            names = []
            node: Any = tip
            while node is not None:
                names.append(node.name)
                node = node.parent
            index = self._paths[id(tip)] = self.recorder.path_index("/".join(reversed(names)))
        return index

    def tick(
        self, walk: Walk, t: float, margin: float, limits: np.ndarray, truth: Truth | None
    ) -> None:
        """One row: what the loop has at hand, raw; `arrays` derives the CoM and calibrates
        the torques for every row at once."""
        r = walk.robot
        b = r.body
        true = truth.foot_loads if truth is not None and truth.foot_loads is not None else None
        legs = r.leg_set
        self.recorder.add(
            t,
            (b.x, b.y, b.z, b.yaw),
            0.0,  # com, from q in `arrays`
            margin,
            r.feet,
            legs.stacked(r.sensed.q if r.sensed is not None else r.q),
            r.stance,
            r.loads,
            limits,
            self._no_truth if true is None else true,
            self._no_torque if r.sensed is None else legs.stacked(r.sensed.tau),
            self.node_index(walk.tree),
        )

    def arrays(self, walk: Walk) -> dict[str, np.ndarray]:
        """The columns, with the CoM (world) from each row's joint angles and body pose, and
        the torques calibrated, as `LegSet.worst_torques` reads them."""
        out = self.recorder.arrays()
        legs = walk.robot.leg_set
        out["torque"] = legs.calibrated_torques(out["torque"].astype(float)).astype(np.float32)
        com = legs.centres_of_mass(out["q"].astype(float), self._mass)
        body = out["body"]
        c, s = np.cos(body[:, 3]), np.sin(body[:, 3])
        out["com"] = np.stack(
            [
                body[:, 0] + c * com[:, 0] - s * com[:, 1],
                body[:, 1] + s * com[:, 0] + c * com[:, 1],
                body[:, 2] + com[:, 2],
            ],
            axis=1,
        ).astype(np.float32)
        return out


def _series_recorder(walk: Walk) -> _TickSeries:
    effort = walk.robot.leg_set.effort
    recorder = SeriesRecorder(list(walk.robot.names), effort.shape[1], effort)
    return _TickSeries(walk, recorder)


def _end_stance(walk: Walk, truth: Truth | None) -> list[dict[str, Any]]:
    """Each foot when the walk ended: where it was commanded (world, m), whether it stood,
    the ledger's foothold under it, and its load (N) as sensed and, in simulation, as true:
    what a fall is explained from."""
    robot, ledger = walk.robot, walk.ledger
    true = None if truth is None or truth.foot_loads is None else truth.foot_loads.tolist()
    return [
        {
            "leg": name,
            "x": _r(float(robot.feet[i, 0])),
            "y": _r(float(robot.feet[i, 1])),
            "z": _r(float(robot.feet[i, 2])),
            "stance": bool(robot.stance[i]),
            "foothold": ledger.on.get(name),
            "load_n": round(float(robot.loads[i]), 3),
            "true_load_n": None if true is None else round(float(true[i]), 3),
        }
        for i, name in enumerate(robot.names)
    ]


def detection(event: Any, probes: list[ProbeRecord]) -> str | None:
    """How a true collapse was detected: "push" (the push that broke it said so), "test" (a
    later push of the same foothold test did), or None (not at all)."""
    if detected_at_push(event, probes):
        return "push"
    return "test" if detected_by_test(event, probes) else None


def detected_at_push(event: Any, probes: list[ProbeRecord]) -> bool:
    """Whether the push by that leg during which a true collapse happened said collapsed."""
    return any(p.leg == event.leg and p.collapsed and p.spans(event.time) for p in probes)


def detected_by_test(event: Any, probes: list[ProbeRecord]) -> bool:
    """Whether the foothold test that broke a true collapse rejected its foothold for a
    collapse: the push during which it happened said so, or a later push of the same test
    did (e.g. the next spot came down in the hole a push's rim had broken, while the rest of
    that foot stood on the wood). Either way no foot stands on it. Pushes without a test
    number (`ProbeRecord.test` None) are each a test of their own."""
    for k, p in enumerate(probes):
        if p.leg != event.leg or not p.spans(event.time):
            continue
        if p.collapsed:
            return True
        if p.test is not None:
            later = probes[k + 1 :]
            if any(q.test == p.test and q.collapsed for q in later):
                return True
    return False


def _detectors(nodes: list[Any]) -> list[dict]:
    """Which collapse detector each probing node used, and the model behind it."""
    out = []
    for node in nodes:
        if not hasattr(node, "given_detector"):
            continue
        d = node.detector
        name = getattr(d, "name", type(d).__name__)
        entry: dict[str, Any] = {"node": node.name, "detector": name}
        card = getattr(d, "card", None) or {}
        if "model" in card:
            entry["model"] = card["model"]
        if getattr(d, "model_sha256", None):
            entry["model_sha256"] = d.model_sha256
        datasets = card.get("datasets") or []
        entry["datasets_sha256"] = [e["sha256"] for e in datasets if "sha256" in e]
        cv = card.get("cv_accuracy")
        if isinstance(cv, dict) and "mean" in cv:
            entry["cv_accuracy"] = cv["mean"]
        out.append(entry)
    return out


def _feedback(tree: py_trees.trees.BehaviourTree) -> str:
    for node in tree.root.iterate():
        if node.feedback_message and node.status == Status.FAILURE:
            return node.feedback_message
    return ""


def _progress_bar(goal: float, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(
        total=round(goal, 3),
        unit="m",
        desc="walking",
        leave=False,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} m [{elapsed}]",
    )


def summary_line(result: RunResult, record: dict, path: Path | None = None) -> str:
    """One line a person reads first."""
    parts = [
        f"{result.outcome}: {result.distance_m:.2f} m in {result.steps} steps",
        f"{result.probes} probes",
    ]
    if result.collapses_encountered is not None:
        by_test = sum(1 for c in record.get("collapses") or [] if c.get("detected") == "test")
        later = f" ({by_test} by a later spot of the same foothold)" if by_test else ""
        parts.append(
            f"collapses detected {result.collapses_detected}/{result.collapses_encountered}" + later
        )
    if result.mean_stability_margin_m is not None:
        parts.append(
            f"margin mean {100 * result.mean_stability_margin_m:.1f} cm, "
            f"min {100 * (result.min_stability_margin_m or 0):.1f} cm"
        )
    parts.append(f"{len(result.alerts)} alerts")
    parts.append(f"sim {result.sim_time_s:.1f} s, wall {result.wall_time_s:.2f} s")
    line = ", ".join(parts)
    if result.outcome != "crossed" and record.get("reason"):
        line += f" ({record['reason']})"
    if path is not None:
        line += f" -> {path}"
    return line


@dataclass(frozen=True)
class WalkRun:
    """A finished walk: its result (result.json), record (record.json), per-tick statuses
    (ticks.json), time series (series.npz, `bt_probe.run.series`), and the run directory it
    was written to (None when not written)."""

    result: RunResult
    record: dict[str, Any]
    ticks: dict[str, Any]
    path: Path | None = None
    series: dict[str, np.ndarray] | None = None

    @property
    def outcome(self) -> str:
        return self.result.outcome

    @property
    def probes(self) -> list[ProbeRecord]:
        """Every probe of the walk, in order."""
        return [ProbeRecord.from_json(p) for p in self.record["probes"]]

    @property
    def footholds(self) -> list[FootholdRecord]:
        """Every foothold of the walk: where, tested to what force, by whom."""
        return [FootholdRecord.from_json(f) for f in self.record["footholds"]]

    def write(self, out: str | Path, force: bool = False) -> WalkRun:
        """Write the run directory `out` whole (refusing an earlier run unless `force`)."""
        from bt_probe.files import atomic
        from bt_probe.run.result import run_files, write_run

        out = Path(out)
        atomic.claim_dir(out, "result.json", "run", force=force)
        record = {**self.record, "ticks": self.ticks}
        if self.series is not None:
            record["series"] = self.series
        write_run(out, run_files(self.result.to_dict(), record))
        return replace(self, path=out)


def run_walk(
    tree: str | Path = "probe_walk",
    testbed: str | Path | Testbed = "experiment-a",
    *,
    robot: str | Path = "hexapod",
    backend: str = "kinematic",
    seed: int = 0,
    max_time: float = 1200.0,
    gait: str | None = None,
    stance: str | None = None,
    out: str | Path | None = None,
    force: bool = False,
    progress: bool = False,
    detector: Any = None,
    **backend_options: Any,
) -> WalkRun:
    """Walk `robot` across `testbed` with `tree` on `backend`, as `bt-probe run` does.

    Trees, robots and testbeds are shipped names or file paths (a testbed may also be a
    `Testbed`); `backend_options` are the backend's settings (e.g. `port="/dev/ttyUSB0"` for
    the servos, `gui=True` for PyBullet). With `out` the run directory is written there.
    `detector` replaces every ProbeStep's collapse detector. Raises `BtProbeError` (one line,
    naming the file and key) on bad input."""
    spec = RunSpec(
        tree=str(tree),
        robot=str(robot),
        testbed=testbed if isinstance(testbed, Testbed) else str(testbed),
        backend=backend,
        seed=seed,
        max_time=max_time,
        gait=gait,
        stance=stance,
        backend_options=backend_options,
    )
    result, record = run(spec, progress=progress, detector=detector)
    done = WalkRun(result, record, record.pop("ticks"), series=record.pop("series", None))
    return done if out is None else done.write(out, force=force)
