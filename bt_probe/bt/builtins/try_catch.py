"""BehaviorTree.CPP's TryCatch: a Sequence of all children but the last, which is the "catch".

Checked against BT.CPP 4.10 (include/behaviortree_cpp/controls/try_catch_node.h,
src/controls/try_catch_node.cpp, tests/gtest_try_catch.cpp).
"""

from __future__ import annotations

from collections import abc
from collections.abc import Iterator
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import Port, PortError

__all__ = ["TryCatch"]

#: What a control node is given: its children, in order (None: none yet).
Children = abc.Sequence[Behaviour] | None


def _reset(child: Behaviour) -> None:
    if child.status != Status.INVALID:
        child.stop(Status.INVALID)


class TryCatch(PortReader, py_trees.composites.Composite):
    """Ticks children 1..N-1 as a Sequence; SUCCESS if they all succeed; if one fails, ticks
    the last child (the catch) to its end and returns FAILURE whatever it returns.

    BT.CPP `TryCatch` (try_catch_node.cpp), at least 2 children: a RUNNING try-child is
    resumed on the next tick; a failure enters the catch at once (same tick) and the catch is
    ticked until it is no longer RUNNING; skipped try-children are passed over, and all of
    them skipped makes the node SKIPPED. With `catch_on_halt="true"`, halting the node while
    the try-block is RUNNING halts the try-block and ticks the catch once (halting it if it
    is still RUNNING); a halt during the catch does not tick it again.
    """

    PORTS = (
        Port(
            "catch_on_halt",
            type=bool,
            default=False,
            description="also tick the catch child when the node is halted during the try-block",
        ),
    )

    def __init__(self, name: str = "TryCatch", children: Children = None, **ports: Any):
        py_trees.composites.Composite.__init__(self, name=name, children=children)
        self.bind(ports)
        self.index = 0
        self.skipped = 0
        self.in_catch = False

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if len(self.children) < 2:
            raise ValueError(f"TryCatch '{self.name}' needs at least 2 children")
        if self.status != Status.RUNNING:
            for child in self.children:
                _reset(child)
            self.index, self.skipped, self.in_catch = 0, 0, False
        tries = self.children[:-1]
        while not self.in_catch and self.index < len(tries):
            child = tries[self.index]
            self.current_child = child
            yield from child.tick()
            if child.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if was_skipped(child):
                self.skipped += 1
            elif child.status != Status.SUCCESS:
                self.feedback_message = f"'{child.name}' failed: catching"
                for other in tries:
                    _reset(other)
                self.index, self.in_catch = 0, True
                break
            self.index += 1
        if self.in_catch:
            catch = self.children[-1]
            self.current_child = catch
            yield from catch.tick()
            if catch.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            self.in_catch = False
            self.stop(Status.FAILURE)
            yield self
            return
        all_skipped = self.skipped == len(tries)
        self.index, self.skipped = 0, 0
        self.feedback_message = ""
        self.stop(mark_skipped(self) if all_skipped else Status.SUCCESS)
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if (
            new_status == Status.INVALID
            and self.status == Status.RUNNING
            and not self.in_catch
            and len(self.children) >= 2
            and self._catch_on_halt()
        ):
            for child in self.children[:-1]:
                _reset(child)
            catch = self.children[-1]
            for _ in catch.tick():
                pass
            if catch.status == Status.RUNNING:
                catch.stop(Status.INVALID)
        if new_status == Status.INVALID:
            self.index, self.skipped, self.in_catch = 0, 0, False
        super().stop(new_status)

    def _catch_on_halt(self) -> bool:
        try:
            return bool(self.read_port("catch_on_halt"))
        except PortError:  # BT.CPP: an unreadable port leaves it false
            return False
