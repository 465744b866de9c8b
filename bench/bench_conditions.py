"""Bench: the tick cost of BT.CPP pre-conditions on every node, against the same tree without.

Run from the repository root: `python bench/bench_conditions.py` -> bench/results/conditions.json.

The tree is a ReactiveSequence of Fallbacks of Sequences (branching 5, depth 3: 156 nodes)
with AlwaysSuccess and AlwaysFailure leaves, so every tick visits every node. The
conditioned copy gives every node `_skipIf="skip"` and `_successIf="done"` on entries that
stay false, which is the most a pre-condition costs: two scripts run on every node at every
tick, and the same paths are taken. Both trees are loaded from XML by the real loader and
ticked alternately in this process, in blocks, after a warm-up. Benches never assert times.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import py_trees
from bench_common import machine, write_result

from bt_probe.bt.loader import load_tree

BRANCHING, BLOCK, BLOCKS = 5, 200, 15
CONDITIONS = ' _skipIf="skip" _successIf="done"'


def tree_xml(conditions: str) -> str:
    def leaves(i: int) -> str:
        kind = "AlwaysFailure" if i % 2 else "AlwaysSuccess"
        return "".join(f"<{kind}{conditions}/>" for _ in range(BRANCHING))

    sequences = "".join(
        f"<ForceFailure{conditions}><Sequence{conditions}>{leaves(0)}</Sequence></ForceFailure>"
        for _ in range(BRANCHING - 1)
    )
    fallbacks = "".join(
        f"<ForceSuccess{conditions}><Fallback{conditions}>{sequences}{leaves(1)}</Fallback>"
        "</ForceSuccess>"
        for _ in range(BRANCHING)
    )
    body = f"<ReactiveSequence{conditions}>{fallbacks}</ReactiveSequence>"
    return f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'


def loaded(xml: str, folder: Path, name: str) -> py_trees.trees.BehaviourTree:
    path = folder / f"{name}.xml"
    path.write_text(xml)
    tree = py_trees.trees.BehaviourTree(load_tree(path).root)
    tree.setup()
    return tree


def block_us(tree: py_trees.trees.BehaviourTree) -> float:
    t0 = time.perf_counter()
    for _ in range(BLOCK):
        tree.tick()
    return 1e6 * (time.perf_counter() - t0) / BLOCK


def main() -> None:
    py_trees.blackboard.Blackboard.set("skip", False)
    py_trees.blackboard.Blackboard.set("done", False)
    with tempfile.TemporaryDirectory() as tmp:
        plain = loaded(tree_xml(""), Path(tmp), "plain")
        conditioned = loaded(tree_xml(CONDITIONS), Path(tmp), "conditioned")
    nodes = sum(1 for _ in plain.root.iterate())
    block_us(plain), block_us(conditioned)  # warm-up
    a, b = [], []
    for _ in range(BLOCKS):
        a.append(block_us(plain))
        b.append(block_us(conditioned))
    assert plain.root.status == conditioned.root.status  # the same paths
    result = {
        "machine": machine(),
        "nodes": nodes,
        "conditions_per_node": 2,
        "plain_tick_us_mean": statistics.fmean(a),
        "conditioned_tick_us_mean": statistics.fmean(b),
        "ratio_mean": statistics.fmean(b) / statistics.fmean(a),
        "ratio_median_of_blocks": statistics.median(y / x for x, y in zip(a, b, strict=True)),
    }
    out = write_result("conditions", result)
    print(
        f"{nodes} nodes: {result['plain_tick_us_mean']:.0f} us a tick without pre-conditions, "
        f"{result['conditioned_tick_us_mean']:.0f} us with two on every node "
        f"(ratio {result['ratio_mean']:.2f}) -> {out}"
    )


if __name__ == "__main__":
    main()
