"""Time the walk on the kinematic backend: the tree and Robot per tick, and whole walks.

Run ``python bench/bench_walk.py [--testbed experiment-a] [--repeats 3]`` from the repository
root. It measures, in one process:

- (a) the cost per control tick of the tree and the Robot facade alone, over a whole walk
  set up by ``runner.prepare`` (the fastest of ``--repeats`` such walks): ``tree.tick()``,
  ``robot.apply()`` (IK for every leg, and the backend's ``command``) and ``robot.sense()``
  (the backend's ``sense``, then foot forces and FK), each timed with
  ``time.perf_counter_ns``; the backend's own ``step()`` is timed apart, so its share of a
  tick can be given. The backend's ``command``/``sense`` calls are timed too (inside
  ``apply``/``sense``), to show how much of the Robot path they are;
- (b) the wall time of a whole walk, ``runner.run(RunSpec(testbed=...), progress=False)``,
  median of ``--repeats``, with its simulated time and real-time factor (sim / wall);
- (c) a baseline: the same number of ticks of a plain py_trees tree as large as the walk tree
  (a non-memory Sequence of trivial ``Success`` behaviours ending in a ``Running`` one, so
  every node is ticked on every tick), giving the walk tree's overhead as a ratio.

It writes ``bench/results/walk.json`` and prints a table. A bench never asserts times; compare
figures only between runs on the same machine, and mind the load averages recorded with them
(other work on the machine inflates means and tails first; medians are steadier).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from bench_common import machine, write_result
from py_trees.common import Status

from bt_probe.bt import py_trees_compat
from bt_probe.run import runner
from bt_probe.run.runner import RunSpec

ROOT = Path(__file__).resolve().parents[1]

PARTS = ("tick", "apply", "backend_step", "sense", "bookkeeping")


def _wrap_timed(obj: Any, name: str, acc: dict[str, int]) -> None:
    """Replace ``obj.name`` by a wrapper that adds its nanoseconds to ``acc[name]``."""
    inner = getattr(obj, name)
    clock = time.perf_counter_ns

    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = clock()
        try:
            return inner(*args, **kwargs)
        finally:
            acc[name] += clock() - t0

    setattr(obj, name, timed)


def instrumented_walk(spec: RunSpec) -> dict[str, Any]:
    """One walk, ticked as the runner does, with each part of every tick timed apart.

    The loop is the runner's control cycle (tick, apply, step, sense) and its end conditions
    (the tree's status, a fall, the time limit); the runner's alert and margin bookkeeping is
    left out (its cost shows as the difference to a whole ``runner.run``).
    """
    walk = runner.prepare(spec)
    robot, tree, backend = walk.robot, walk.tree, walk.backend
    inside = {"command": 0, "sense": 0}
    _wrap_timed(backend, "command", inside)
    _wrap_timed(backend, "sense", inside)
    clock = time.perf_counter_ns
    per_tick: dict[str, list[int]] = {p: [] for p in PARTS}
    nodes = len(list(tree.root.iterate()))
    outcome = "timeout"
    try:
        while True:
            t0 = clock()
            tree.tick()
            t1 = clock()
            robot.apply()
            t2 = clock()
            backend.step()
            t3 = clock()
            robot.sense()
            t4 = clock()
            status = tree.root.status
            truth = backend.truth()
            done = None
            if truth is not None and truth.fell:
                done = "fell"
            elif status == Status.SUCCESS:
                done = "crossed"
            elif status == Status.FAILURE:
                done = "failed"
            elif robot.time >= spec.max_time:
                done = "timeout"
            t5 = clock()
            for part, dt in zip(PARTS, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                per_tick[part].append(dt)
            if done is not None:
                outcome = done
                break
    finally:
        tree.interrupt()
        backend.close()
    arr = {p: np.array(v, dtype=float) / 1e3 for p, v in per_tick.items()}  # µs
    ticks = len(arr["tick"])
    robot_path = arr["tick"] + arr["apply"] + arr["sense"]
    whole = robot_path + arr["backend_step"] + arr["bookkeeping"]
    backend_io = (inside["command"] + inside["sense"]) / 1e3 / ticks

    def stats(x: np.ndarray) -> dict[str, float]:
        return {
            "mean_us": round(float(x.mean()), 2),
            "median_us": round(float(np.median(x)), 2),
            "p99_us": round(float(np.percentile(x, 99)), 2),
            "max_us": round(float(x.max()), 1),
            "total_s": round(float(x.sum()) / 1e6, 4),
        }

    return {
        "outcome": outcome,
        "ticks": ticks,
        "tree_nodes": nodes,
        "sim_time_s": round(robot.time, 4),
        "parts": {p: stats(a) for p, a in arr.items()},
        "tree_and_robot": stats(robot_path),
        "tree_and_robot_less_backend_io_mean_us": round(float(robot_path.mean()) - backend_io, 2),
        "backend_command_sense_mean_us": round(backend_io, 2),
        "whole_tick": stats(whole),
        "backend_step_share": round(float(arr["backend_step"].sum() / whole.sum()), 4),
        "backend_share_with_io": round(
            float((arr["backend_step"].sum() + backend_io * ticks) / whole.sum()), 4
        ),
    }


def whole_walks(spec: RunSpec, repeats: int) -> dict[str, Any]:
    """``runner.run`` end to end, ``repeats`` times: median wall time and real-time factor."""
    walls, reported, results = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result, _record = runner.run(spec, progress=False)
        walls.append(time.perf_counter() - t0)
        reported.append(result.wall_time_s)
        results.append(result)
    wall = statistics.median(walls)
    sim = results[0].sim_time_s
    return {
        "repeats": repeats,
        "wall_s": [round(w, 3) for w in walls],
        "median_wall_s": round(wall, 3),
        "reported_wall_time_s": reported,
        "sim_time_s": sim,
        "real_time_factor": round(sim / wall, 2),
        "outcome": results[0].outcome,
        "steps": results[0].steps,
        "probes": results[0].probes,
        "distance_m": results[0].distance_m,
        "same_result_every_run": len({_key(r) for r in results}) == 1,
    }


def _key(result: Any) -> tuple:
    """What must repeat exactly between runs of a deterministic walk."""
    return (result.outcome, result.sim_time_s, result.steps, result.probes, result.distance_m)


def baseline_tree(nodes: int, ticks: int, repeats: int) -> dict[str, Any]:
    """Ticks of a plain py_trees tree with ``nodes`` nodes, every node ticked each time."""
    children: list[py_trees.behaviour.Behaviour] = [
        py_trees.behaviours.Success(name=f"s{i}") for i in range(nodes - 2)
    ]
    children.append(py_trees.behaviours.Running(name="running"))
    root = py_trees.composites.Sequence("baseline", memory=False, children=children)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    best = float("inf")
    clock = time.perf_counter_ns
    for _ in range(repeats):
        t0 = clock()
        for _ in range(ticks):
            tree.tick()
        best = min(best, (clock() - t0) / 1e3 / ticks)
    assert root.status == Status.RUNNING
    tree.interrupt()
    return {
        "nodes": len(list(root.iterate())),
        "ticks": ticks,
        "repeats": repeats,
        "tick_us": round(best, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--testbed", default="experiment-a")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    spec = RunSpec(testbed=args.testbed)

    load_before = os.getloadavg()
    # The fastest of the instrumented walks: the least disturbed by other work on the machine.
    inst = min(
        (instrumented_walk(spec) for _ in range(args.repeats)),
        key=lambda r: r["whole_tick"]["total_s"],
    )
    walks = whole_walks(spec, args.repeats)
    base = baseline_tree(inst["tree_nodes"], inst["ticks"], repeats=3)

    tick_us = inst["parts"]["tick"]["mean_us"]
    robot_us = inst["tree_and_robot"]["mean_us"]
    result = {
        "testbed": args.testbed,
        "backend": spec.backend,
        "tree": spec.tree,
        "a_tick_cost": inst,
        "b_whole_walk": walks,
        "c_baseline_tree": base,
        "ratios": {
            "walk_tree_tick_over_baseline_tick": round(tick_us / base["tick_us"], 2),
            "tree_and_robot_over_baseline_tick": round(robot_us / base["tick_us"], 2),
            "runner_wall_over_instrumented_sum": round(
                walks["median_wall_s"] / inst["whole_tick"]["total_s"], 3
            ),
        },
        "machine": machine(load_before, py_trees=py_trees_compat.version()),
    }
    out = write_result("walk", result)

    parts = inst["parts"]
    print(
        f"walk on {args.testbed}, kinematic backend: {inst['outcome']}, {inst['ticks']} ticks, "
        f"sim {inst['sim_time_s']:.1f} s, tree of {inst['tree_nodes']} nodes"
    )
    print(f"  {'per tick (µs)':<34}{'mean':>9}{'median':>9}{'p99':>9}{'max':>10}{'total s':>9}")
    rows = [
        ("tree.tick()", parts["tick"]),
        ("robot.apply()  (IK, command)", parts["apply"]),
        ("robot.sense()  (sense, forces, FK)", parts["sense"]),
        ("= tree + Robot", inst["tree_and_robot"]),
        ("backend.step()", parts["backend_step"]),
        ("loop end checks", parts["bookkeeping"]),
        ("= whole tick", inst["whole_tick"]),
    ]
    for name, s in rows:
        print(
            f"  {name:<34}{s['mean_us']:>9.1f}{s['median_us']:>9.1f}{s['p99_us']:>9.1f}"
            f"{s['max_us']:>10.0f}{s['total_s']:>9.2f}"
        )
    print(
        f"  backend.command + backend.sense inside the Robot path: "
        f"{inst['backend_command_sense_mean_us']:.1f} µs/tick; backend share of a tick: "
        f"step {100 * inst['backend_step_share']:.1f} %, "
        f"with command/sense {100 * inst['backend_share_with_io']:.1f} %"
    )
    print(
        f"whole walk, runner.run (median of {walks['repeats']}): {walks['median_wall_s']:.2f} s "
        f"wall, {walks['sim_time_s']:.1f} s sim, real-time factor "
        f"{walks['real_time_factor']:.1f}x ({walks['outcome']}, {walks['steps']} steps, "
        f"{walks['probes']} probes)"
    )
    print(
        f"baseline py_trees tree of {base['nodes']} nodes, all ticked: {base['tick_us']:.1f} µs "
        f"per tick; walk tree.tick() x{result['ratios']['walk_tree_tick_over_baseline_tick']:.2f}"
        f", tree + Robot x{result['ratios']['tree_and_robot_over_baseline_tick']:.2f}"
    )
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
