"""Time the walk on the PyBullet backend against the physics it steps.

Run ``python bench/bench_pybullet.py [--testbed experiment-a] [--repeats 1]`` from the
repository root. In one process it measures:

- (a) the walk: ``runner.run(RunSpec(backend="pybullet", testbed=...))`` end to end (the tree,
  the Robot facade's IK and force estimate, the runner's alerts and margins, and the physics),
  its wall time, simulated time and real-time factor (sim / wall); and ``runner.prepare``
  alone (tree loading, robot start and settle), so the stepping loop can be compared without
  the start;
- (b) a baseline: the same testbed and robot on a fresh ``PyBulletBackend``, started in the
  walk's start pose exactly as ``runner.prepare`` does (``Robot.start``: build, spawn, settle),
  then ``backend.step()`` for as many control periods as the walk took (the same number of
  physics steps, the same simulated time), with no controller at all: the joints hold the
  start pose. It includes the backend's own per-step work (contact points, tile checks, joint
  states); the bare ``pb.stepSimulation`` calls are timed apart, on a second fresh backend;
- the controller's overhead as ratios of (a) over (b), whole and loop-only;
- peak memory: the process's peak resident set size (``resource.getrusage(RUSAGE_SELF)
  .ru_maxrss``, KiB on Linux), read after the imports, after the walk and after the baseline.
  It is a high-water mark of the whole process (Python, numpy, the Bullet world), not
  tracemalloc (Python allocations only, and it would slow the walk it measures).

The walk runs first, so the rise of the peak over the imports' is what a walk needs; the
baseline's needs hide under that mark. With ``--repeats N`` > 1 the walk is timed N more
times after the baseline (median). It writes ``bench/results/pybullet.json``
and prints a table. A bench never asserts times; compare figures only between runs on the same
machine, and mind the load averages recorded with them.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_common import machine, write_result

from bt_probe.backends import pybullet_sim
from bt_probe.backends.pybullet_sim import PyBulletBackend, pb
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import load_testbed
from bt_probe.robot.facade import Robot
from bt_probe.run import runner
from bt_probe.run.runner import RunSpec
from bt_probe.walk.gait import initial_stance

ROOT = Path(__file__).resolve().parents[1]


def maxrss_mib() -> float:
    """The process's peak resident set size so far (MiB; ru_maxrss is KiB on Linux)."""
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    scale = 1.0 / (1024.0 * 1024.0) if sys.platform == "darwin" else 1.0 / 1024.0  # bytes
    return round(kib * scale, 1)


def standing_backend(testbed_name: str) -> tuple[PyBulletBackend, float]:
    """A fresh backend with the robot standing in the walk's start pose; the start's wall time."""
    desc = load_robot("hexapod")
    testbed = load_testbed(testbed_name)
    body = Pose(testbed.start_x, testbed.start_y, desc.stance.body_height, testbed.start_yaw)
    feet = initial_stance(desc, body.xy, body.yaw, desc.gait.default, desc.gait.stance)
    t0 = time.perf_counter()
    backend = PyBulletBackend(testbed)
    Robot(desc, backend).start(body, feet)
    return backend, time.perf_counter() - t0


def baseline(testbed_name: str, periods: int) -> dict[str, Any]:
    """Hold the start pose for `periods` control periods: backend.step(), then bare physics."""
    backend, start_s = standing_backend(testbed_name)
    try:
        t0 = time.perf_counter()
        for _ in range(periods):
            backend.step()
        steps_s = time.perf_counter() - t0
        substeps, period, fell = backend.substeps, backend.period, backend.truth().fell
    finally:
        backend.close()
    bare, _ = standing_backend(testbed_name)
    try:
        n = periods * bare.substeps
        t0 = time.perf_counter()
        for _ in range(n):
            pb.stepSimulation(physicsClientId=bare.client)
        bare_s = time.perf_counter() - t0
    finally:
        bare.close()
    sim = periods * period
    return {
        "control_periods": periods,
        "physics_steps": periods * substeps,
        "sim_time_s": round(sim, 4),
        "start_s": round(start_s, 3),
        "backend_steps_s": round(steps_s, 3),
        "wall_s": round(start_s + steps_s, 3),
        "backend_step_us_per_physics_step": round(1e6 * steps_s / (periods * substeps), 1),
        "bare_step_simulation_s": round(bare_s, 3),
        "bare_step_simulation_us": round(1e6 * bare_s / n, 1),
        "real_time_factor_backend_steps": round(sim / steps_s, 2),
        "fell": fell,
    }


class RecordingBackend(PyBulletBackend):
    """PyBullet, keeping every command the walk sends (for `replay`)."""

    def __init__(self, testbed: Any) -> None:
        super().__init__(testbed)
        self.commands: list[tuple[list[np.ndarray], Pose]] = []

    def command(self, q: list[np.ndarray], body: Pose) -> None:
        self.commands.append(([qi.copy() for qi in q], body))
        super().command(q, body)


def replay(testbed_name: str, commands: list[tuple[list[np.ndarray], Pose]]) -> dict[str, Any]:
    """The walk's joint commands replayed open loop on a fresh backend standing in the start
    pose: per period `command`, `step`, `sense`, as the walk drives the backend, with no tree,
    IK, force estimate or runner. The same physics steps with the same motions, so what the
    walk costs beyond it is the controller alone."""
    backend, start_s = standing_backend(testbed_name)
    try:
        t0 = time.perf_counter()
        for q, body in commands:
            backend.command(q, body)
            backend.step()
            backend.sense()
        wall = time.perf_counter() - t0
    finally:
        backend.close()
    return {
        "control_periods": len(commands),
        "start_s": round(start_s, 3),
        "loop_s": round(wall, 3),
    }


def walk(testbed_name: str, repeats: int, keep: list | None = None) -> dict[str, Any]:
    """`runner.run` on pybullet, `repeats` times; and `runner.prepare` alone, once. `keep`, if
    given, receives the first walk's commands (after the start)."""
    spec = RunSpec(backend="pybullet", testbed=testbed_name)
    walls, results = [], []
    for k in range(repeats):
        made: list[RecordingBackend] = []

        def factory(testbed: Any, made: list[RecordingBackend] = made) -> RecordingBackend:
            made.append(RecordingBackend(testbed))
            return made[-1]

        t0 = time.perf_counter()
        result, _ = runner.run(spec, progress=False, backend_factory=factory)
        walls.append(time.perf_counter() - t0)
        results.append(result)
        if keep is not None and k == 0:
            keep.extend(made[0].commands[1:])  # the first is Robot.start's
    t0 = time.perf_counter()
    prepared = runner.prepare(spec)
    prepare_s = time.perf_counter() - t0
    prepared.tree.interrupt()
    prepared.backend.close()
    r = results[0]
    wall = statistics.median(walls)
    return {
        "repeats": repeats,
        "wall_s": [round(w, 3) for w in walls],
        "median_wall_s": round(wall, 3),
        "prepare_s": round(prepare_s, 3),
        "loop_wall_s": round(wall - prepare_s, 3),
        "sim_time_s": r.sim_time_s,
        "real_time_factor": round(r.sim_time_s / wall, 2),
        "real_time_factor_loop": round(r.sim_time_s / (wall - prepare_s), 2),
        "outcome": r.outcome,
        "steps": r.steps,
        "probes": r.probes,
        "collapses": f"{r.collapses_detected}/{r.collapses_encountered}",
        "alerts": len(r.alerts),
        "same_result_every_run": len({(x.outcome, x.sim_time_s, x.steps) for x in results}) == 1,
    }


def overhead(testbed_name: str) -> dict[str, Any]:
    """One walk after a warm-up walk, and two baselines of the same physics steps: the start
    pose held (the robot standing still), and the walk's commands replayed open loop (the
    same motions). The controller's overhead is the walk's stepping loop over the replay's
    (what bench_speed compares); over the held pose it also counts the physics of moving."""
    walk(testbed_name, 1)  # warm-up: the SVM model and the compiled kernels load once
    commands: list[tuple[list[np.ndarray], Pose]] = []
    first = walk(testbed_name, 1, keep=commands)
    substeps = max(1, round(load_robot("hexapod").control_period * pybullet_sim.PHYSICS_HZ))
    periods = round(first["sim_time_s"] * pybullet_sim.PHYSICS_HZ / substeps)
    base = baseline(testbed_name, periods)
    rep = replay(testbed_name, commands)
    return {
        "walk_wall_s": first["median_wall_s"],
        "walk_loop_s": first["loop_wall_s"],
        "baseline_wall_s": base["wall_s"],
        "replay_loop_s": rep["loop_s"],
        "overhead_over_replay": round(first["loop_wall_s"] / rep["loop_s"], 3),
        "overhead": round(first["median_wall_s"] / base["wall_s"], 3),
        "over_bare_physics": round(first["loop_wall_s"] / base["bare_step_simulation_s"], 3),
        "outcome": first["outcome"],
        "sim_time_s": first["sim_time_s"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--testbed", default="experiment-a")
    parser.add_argument("--repeats", type=int, default=1, help="whole walks (median wall)")
    args = parser.parse_args()
    load_before = os.getloadavg()
    rss_imports = maxrss_mib()

    first = walk(args.testbed, 1)
    rss_after_walk = maxrss_mib()
    substeps = max(1, round(load_robot("hexapod").control_period * pybullet_sim.PHYSICS_HZ))
    periods = round(first["sim_time_s"] * pybullet_sim.PHYSICS_HZ / substeps)
    base = baseline(args.testbed, periods)
    rss_after_baseline = maxrss_mib()
    timed = first if args.repeats == 1 else walk(args.testbed, args.repeats)

    result = {
        "testbed": args.testbed,
        "backend": "pybullet",
        "physics_hz": pybullet_sim.PHYSICS_HZ,
        "solver_iterations": pybullet_sim.SOLVER_ITERATIONS,
        "a_baseline_hold_start_pose": base,
        "b_walk": timed,
        "ratios": {
            "walk_wall_over_baseline_wall": round(timed["median_wall_s"] / base["wall_s"], 2),
            "walk_loop_over_baseline_steps": round(
                timed["loop_wall_s"] / base["backend_steps_s"], 2
            ),
            "walk_loop_over_bare_physics": round(
                timed["loop_wall_s"] / base["bare_step_simulation_s"], 2
            ),
            "backend_steps_over_bare_physics": round(
                base["backend_steps_s"] / base["bare_step_simulation_s"], 2
            ),
        },
        "peak_memory": {
            "measure": "resource.getrusage(RUSAGE_SELF).ru_maxrss: peak RSS of the process",
            "after_imports_mib": rss_imports,
            "after_walk_mib": rss_after_walk,
            "after_baseline_mib": rss_after_baseline,
            "walk_rise_mib": round(rss_after_walk - rss_imports, 1),
        },
        "machine": machine(load_before, pybullet_api=str(pb.getAPIVersion())),
    }
    out = write_result("pybullet", result)

    ratios, mem = result["ratios"], result["peak_memory"]
    print(
        f"walk on {args.testbed}, pybullet: {timed['outcome']}, sim {timed['sim_time_s']:.1f} s, "
        f"wall {timed['median_wall_s']:.2f} s (prepare {timed['prepare_s']:.2f} s), real-time "
        f"factor {timed['real_time_factor']:.2f}x (loop only {timed['real_time_factor_loop']:.2f}x)"
    )
    print(
        f"baseline, start pose held for the same {base['physics_steps']} physics steps: start "
        f"{base['start_s']:.2f} s + backend.step() {base['backend_steps_s']:.2f} s "
        f"({base['backend_step_us_per_physics_step']:.0f} µs per physics step; bare "
        f"stepSimulation {base['bare_step_simulation_us']:.0f} µs), real-time factor "
        f"{base['real_time_factor_backend_steps']:.1f}x"
    )
    print(
        f"controller overhead: walk / baseline x{ratios['walk_wall_over_baseline_wall']:.2f} "
        f"whole, x{ratios['walk_loop_over_baseline_steps']:.2f} loop only "
        f"(x{ratios['walk_loop_over_bare_physics']:.2f} over bare physics)"
    )
    print(
        f"peak RSS (ru_maxrss): {mem['after_imports_mib']:.0f} MiB after imports, "
        f"{mem['after_walk_mib']:.0f} MiB after a walk, "
        f"{mem['after_baseline_mib']:.0f} MiB after the baseline"
    )
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
