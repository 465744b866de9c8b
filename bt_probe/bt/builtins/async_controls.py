"""BehaviorTree.CPP's AsyncSequence and AsyncFallback: a Sequence / Fallback that yields RUNNING
after each child that finished at once, instead of going on to the next in the same tick.

Checked against BT.CPP 4.10 (src/controls/sequence_node.cpp and fallback_node.cpp with
`make_asynch = true`, registered in src/bt_factory.cpp as "AsyncSequence" and
"AsyncFallback"; tests/gtest_reactive.cpp).

BT.CPP returns RUNNING there and emits a wake-up signal, so that `tickWhileRunning` ticks the
tree again at once, not after its sleep: each tick does one child's work and other branches
get ticked in between. Here the next tick is the next tick of the tree (the robot's control
period): the node takes one tick per child that finishes at once.
"""

from __future__ import annotations

from collections import abc
from collections.abc import Iterator
from typing import ClassVar

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped

__all__ = ["AsyncFallback", "AsyncSequence"]

#: What a control node is given: its children, in order (None: none yet).
Children = abc.Sequence[Behaviour] | None


class _AsyncChain(py_trees.composites.Composite):
    """Children in order, resuming a RUNNING one; `GOES_ON` is the result that moves to the
    next child (SUCCESS: a sequence, FAILURE: a fallback), the other ends the node."""

    GOES_ON: ClassVar[Status] = Status.SUCCESS

    def __init__(self, name: str = "", children: Children = None) -> None:
        super().__init__(name=name or type(self).__name__, children=children)
        self.index = 0
        self.skipped = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.index, self.skipped = 0, 0
        n = len(self.children)
        while self.index < n:
            child = self.children[self.index]
            self.current_child = child
            was_running = child.status == Status.RUNNING
            yield from child.tick()
            if child.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if was_skipped(child):
                self.index += 1
                self.skipped += 1
                continue
            result = Status.SUCCESS if child.status == Status.SUCCESS else Status.FAILURE
            if result != self.GOES_ON:
                self.index, self.skipped = 0, 0
                self.stop(result)
                yield self
                return
            self.index += 1
            if not was_running and self.index < n:
                self.feedback_message = f"'{child.name}' done; next child on the next tick"
                self.status = Status.RUNNING
                yield self
                return
        all_skipped = self.skipped == n
        self.index, self.skipped = 0, 0
        self.feedback_message = ""
        self.stop(mark_skipped(self) if all_skipped else self.GOES_ON)
        yield self

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:  # halted: the next start is at the first child
            self.index, self.skipped = 0, 0


class AsyncSequence(_AsyncChain):
    """A Sequence that returns RUNNING after each child that succeeded at once, and goes on to
    the next child on the next tick.

    BT.CPP `AsyncSequence` (SequenceNode with make_asynch): otherwise a Sequence: a RUNNING
    child is resumed, a FAILURE ends it with FAILURE (the next start is at the first child),
    skipped children are passed over within the tick, all of them skipped makes it SKIPPED.
    A child that was RUNNING and then succeeds does not yield: the next child is ticked at
    once, as in BT.CPP.
    """

    GOES_ON = Status.SUCCESS


class AsyncFallback(_AsyncChain):
    """A Fallback that returns RUNNING after each child that failed at once, and goes on to the
    next child on the next tick.

    BT.CPP `AsyncFallback` (FallbackNode with make_asynch): otherwise a Fallback: a RUNNING
    child is resumed, a SUCCESS ends it with SUCCESS, all children failing ends it with
    FAILURE; skipped children are passed over within the tick, all of them skipped makes it
    SKIPPED. A child that was RUNNING and then fails does not yield.
    """

    GOES_ON = Status.FAILURE
