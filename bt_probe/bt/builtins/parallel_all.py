"""BehaviorTree.CPP's ParallelAll: run every child to its end, then count the failures.

Checked against BT.CPP 4.10 (include/behaviortree_cpp/controls/parallel_all_node.h,
src/controls/parallel_all_node.cpp, tests/gtest_parallel.cpp).
"""

from __future__ import annotations

from collections import abc
from collections.abc import Iterator, Mapping
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import Port, PortError

__all__ = ["ParallelAll", "failure_threshold", "max_failures_error"]

#: What a control node is given: its children, in order (None: none yet).
Children = abc.Sequence[Behaviour] | None


def failure_threshold(max_failures: int, n_children: int) -> int:
    """BT.CPP's ParallelAll threshold: `max_failures` if >= 0, else counted from the end
    (-1 = all children), never below 0."""
    return max_failures if max_failures >= 0 else max(n_children + max_failures + 1, 0)


def max_failures_error(ports: Mapping[str, Any], n_children: int) -> str | None:
    """Why a literal `max_failures` can never be reached by `n_children` children, or None."""
    count = ports.get("max_failures", 1)
    if not isinstance(count, int) or isinstance(count, bool):
        return None  # a {key}: checked when the node ticks
    if failure_threshold(count, n_children) > n_children:
        return (
            f"ParallelAll: max_failures={count} is more than its {n_children} children "
            "(it could never fail)"
        )
    return None


class ParallelAll(PortReader, py_trees.composites.Composite):
    """Ticks all children until every one has finished; then FAILURE if at least
    `max_failures` of them failed, else SUCCESS.

    BT.CPP `ParallelAll` (parallel_all_node.cpp): unlike Parallel it never stops early. A
    child that finished is not ticked again until the node ends (or is halted); a skipped
    child is ticked again on the next tick and counts as done for this one. All children
    skipped in one tick: SKIPPED. The failure threshold is `max_failures` (default 1), or for
    a negative value N + 1 + max_failures (-1 = all); FAILURE when failures >= threshold, so
    0 always fails (BT.CPP's code, though its port help says "exceeds"). A threshold above the
    number of children is an error (BT.CPP: "Can never fail"): at load time for a literal,
    at the tick for a {key}.
    """

    PORTS = (
        Port(
            "max_failures",
            type=int,
            default=1,
            description="FAILURE when at least this many children failed (-1: all)",
        ),
    )

    def __init__(self, name: str = "ParallelAll", children: Children = None, **ports: Any):
        py_trees.composites.Composite.__init__(self, name=name, children=children)
        self.bind(ports)
        self.completed: set[int] = set()
        self.failures = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        n = len(self.children)
        max_failures = self.read_port("max_failures")  # BT.CPP reads it on every tick
        threshold = failure_threshold(max_failures, n)
        if threshold > n:
            raise PortError(
                f"ParallelAll '{self.name}': max_failures={max_failures} is more than its "
                f"{n} children (it could never fail)"
            )
        if self.status != Status.RUNNING:
            self.completed, self.failures = set(), 0
        skipped = 0
        for i, child in enumerate(self.children):
            if i in self.completed:
                continue
            self.current_child = child
            yield from child.tick()
            if child.status == Status.RUNNING:
                continue
            if was_skipped(child):
                skipped += 1
                continue
            self.completed.add(i)
            if child.status != Status.SUCCESS:
                self.failures += 1
        self.feedback_message = (
            f"{len(self.completed)} of {n} done, {self.failures} failed, {skipped} skipped"
        )
        if skipped == n:
            self.stop(mark_skipped(self))
        elif skipped + len(self.completed) >= n:
            failed = self.failures >= threshold
            self.completed, self.failures = set(), 0
            for child in self.children:
                if child.status == Status.RUNNING:
                    child.stop(Status.INVALID)
            self.stop(Status.FAILURE if failed else Status.SUCCESS)
        else:
            self.status = Status.RUNNING
        yield self

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:  # halted: start afresh
            self.completed, self.failures = set(), 0
