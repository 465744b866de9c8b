"""Bench: loading probe_walk.xml, and the loaded tree's tick cost against plain py_trees.

Run from the repository root: `python bench/bench_tree.py` -> bench/results/tree.json.

1. Load time: `load_tree("probe_walk")`, the first load (builds the node registry and reads
   the entry points) and the median of later loads.
2. Tick cost: the loaded walk tree is ticked through a whole experiment-a walk on the
   kinematic robot, timing `tree.tick()` alone. The baseline is a plain py_trees tree of the
   same shape (py_trees' own Sequence/Selector/decorators, PassThrough for each SubTree) whose
   leaves replay, tick by tick, the statuses the walk's leaves returned, so both trees take
   the same paths; it is ticked right after each walk tick, in the same process. The ratio is
   what the walk's tree costs over bare py_trees: the BT.CPP-semantics nodes, the ports, and
   the behaviours' own work each tick (posing paths, probe bookkeeping; IK is not in it).
Benches never assert times.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
import py_trees
from bench_common import write_result
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt import py_trees_compat
from bt_probe.bt.loader import SubTreeNode, load_tree
from bt_probe.run.runner import RunSpec, prepare, run

LETTER = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "-"}
STATUS = {"S": Status.SUCCESS, "F": Status.FAILURE, "R": Status.RUNNING}


def load_times(repeats: int = 30) -> dict[str, float]:
    t0 = time.perf_counter()
    load_tree("probe_walk")
    first = time.perf_counter() - t0
    later = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        load_tree("probe_walk")
        later.append(time.perf_counter() - t0)
    return {"first_load_ms": 1e3 * first, "load_ms_median": 1e3 * statistics.median(later)}


class Replay(Behaviour):
    """A leaf that returns, at global tick k, the status a walk leaf returned at tick k."""

    def __init__(self, name: str, statuses: list[str], clock: list[int]) -> None:
        super().__init__(name)
        self.statuses = statuses
        self.clock = clock

    def update(self) -> Status:
        return STATUS.get(self.statuses[self.clock[0]], Status.RUNNING)


def mirror(node: Behaviour, leaves: dict[int, list[str]], clock: list[int]) -> Behaviour:
    """The same shape in plain py_trees, with replaying leaves."""
    kind = getattr(getattr(node, "bt_meta", None), "type", type(node).__name__)
    kids = [mirror(c, leaves, clock) for c in node.children]
    if isinstance(node, SubTreeNode):
        return py_trees_compat.PassThrough(node.name, kids[0])
    if kind in ("Sequence", "ReactiveSequence"):
        return py_trees.composites.Sequence(node.name, memory=kind == "Sequence", children=kids)
    if kind in ("Fallback", "ReactiveFallback"):
        return py_trees.composites.Selector(node.name, memory=kind == "Fallback", children=kids)
    if kind == "Inverter":
        return py_trees.decorators.Inverter(node.name, kids[0])
    if kind == "KeepRunningUntilFailure":
        return py_trees.decorators.SuccessIsRunning(node.name, kids[0])
    if node.children:
        raise ValueError(f"no plain py_trees mirror for {kind}")
    return Replay(node.name, leaves[id(node)], clock)


def tick_costs() -> dict[str, float]:
    """Every tick of one walk, after a warm-up walk in the same process: what is loaded once
    (the SVM model, compiled kernels from their cache) is not a tick's cost. Each walk tick is
    followed at once by the plain tree's tick of the same index, so that both see the same
    machine: timed in two loops one after the other, the plain tree's mean alone moved by
    a factor of two between runs on the loaded 2-core dev machine."""
    spec = RunSpec(tree="probe_walk", testbed="experiment-a")
    run(spec, progress=False)
    walk = prepare(spec)
    tree, robot = walk.tree, walk.robot
    nodes = list(tree.root.iterate())
    leaves = [n for n in nodes if not n.children]
    record: dict[int, list[str]] = {id(n): [] for n in leaves}
    step = [0]
    plain = py_trees.trees.BehaviourTree(mirror(tree.root, record, step))
    plain.setup()
    walk_ns, plain_ns = [], []
    clock = time.perf_counter_ns
    while True:
        t0 = clock()
        tree.tick()
        walk_ns.append(clock() - t0)
        for n in leaves:
            record[id(n)].append(LETTER[n.status])
        step[0] = len(walk_ns) - 1
        t0 = clock()
        plain.tick()
        plain_ns.append(clock() - t0)
        robot.apply()
        robot.step()
        if tree.root.status != Status.RUNNING or robot.time > 1200:
            break
    ticks = len(walk_ns)
    walk_us, plain_us = np.array(walk_ns) / 1e3, np.array(plain_ns) / 1e3
    return {
        "ticks": ticks,
        "walk_tick_us_mean": float(walk_us.mean()),
        "walk_tick_us_median": float(np.median(walk_us)),
        "plain_tick_us_mean": float(plain_us.mean()),
        "plain_tick_us_median": float(np.median(plain_us)),
        "ratio_mean": float(walk_us.mean() / plain_us.mean()),
        "ratio_median": float(np.median(walk_us) / np.median(plain_us)),
        "same_final_status": plain.root.status == tree.root.status,
    }


def main() -> None:
    result = {
        "python": platform.python_version(),
        "py_trees": py_trees_compat.version(),
        "machine": platform.machine(),
        **load_times(),
        **tick_costs(),
    }
    out = write_result("tree", result)
    print(
        f"load probe_walk.xml: first {result['first_load_ms']:.1f} ms (registry and entry "
        f"points), then {result['load_ms_median']:.2f} ms median"
    )
    print(
        f"tick over {result['ticks']} ticks: walk tree {result['walk_tick_us_mean']:.1f} µs "
        f"mean / {result['walk_tick_us_median']:.1f} median; plain py_trees of the same shape "
        f"{result['plain_tick_us_mean']:.1f} / {result['plain_tick_us_median']:.1f} µs; ratio "
        f"{result['ratio_mean']:.2f} (mean) {result['ratio_median']:.2f} (median); same final "
        f"status: {result['same_final_status']}"
    )
    print(f"-> {out}")


if __name__ == "__main__":
    main()
