"""BehaviorTree.CPP's entry-update nodes: WasEntryUpdated, SkipUnlessUpdated, WaitValueUpdate.

Checked against BT.CPP 4.10 (include/behaviortree_cpp/actions/updated_action.h,
src/actions/updated_action.cpp, include/behaviortree_cpp/decorators/updated_decorator.h,
src/decorators/updated_decorator.cpp, tests/gtest_updates.cpp).

Each node remembers the write stamp of its `entry` it saw last (0 at first, so an entry that
holds a value counts as updated the first time, as in BT.CPP, where a written entry's
`sequence_id` is at least 1). The stamps are BT.CPP's sequence ids on py_trees: see
`bt_probe.bt.builtins.write_stamps` for how every write, by any writer, is seen, and why a
tree without these nodes pays nothing for it.

`entry` names the entry bare (`entry="A"`, as BT.CPP's own tests write it) or as `{A}`.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Access, Status

from bt_probe.bt.builtins import write_stamps
from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import Port, PortBindings, PortedBehaviour, PortError

__all__ = ["SkipUnlessUpdated", "WaitValueUpdate", "WasEntryUpdated"]

_ENTRY = Port("entry", description="the blackboard entry to check (a name, or {name})")


class _Watch:
    """The last write stamp seen of one blackboard entry."""

    def __init__(self, owner: str, bindings: PortBindings) -> None:
        binding = bindings.bindings["entry"]
        self.key = binding.key if binding.key is not None else str(binding.literal).strip()
        if not self.key:
            raise PortError(f"{owner}: port 'entry' is empty")
        self.seen = 0
        write_stamps.install()

    def updated(self) -> bool:
        """Whether the entry was written since the last call (False: not, or not there)."""
        current = write_stamps.stamp(self.key)
        if current is None:
            return False  # BT.CPP: no entry, and the id seen is kept
        previous, self.seen = self.seen, current
        return current != previous


class WasEntryUpdated(PortedBehaviour):
    """SUCCESS if the blackboard entry `entry` was written since this node last looked (or,
    the first time, if it holds a value); FAILURE otherwise, or if there is no such entry.

    BT.CPP `WasEntryUpdated` (EntryUpdatedAction): compares the entry's sequence id with the
    one it saw last. A write counts even if it writes the same value again.
    """

    PORTS = (_ENTRY,)
    KIND = "Action"

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.watch = _Watch(f"WasEntryUpdated '{self.name}'", self.ports)
        self.blackboard.register_key(key=self.watch.key, access=Access.READ)

    def update(self) -> Status:
        if self.watch.updated():
            self.feedback_message = f"'{self.watch.key}' updated"
            return Status.SUCCESS
        self.feedback_message = f"'{self.watch.key}' not updated"
        return Status.FAILURE


class _UpdatedDecorator(PortReader, py_trees.decorators.Decorator):
    """BT.CPP's EntryUpdatedDecorator: tick the child only if `entry` was written since the
    last look; else SKIPPED, or RUNNING if it `WAITS`. A RUNNING child is resumed without a look."""

    #: When the entry was not written: True, RUNNING (wait for it); False, SKIPPED.
    WAITS: ClassVar[bool] = False

    PORTS = (_ENTRY,)

    def __init__(self, name: str, child: Behaviour, **ports: Any) -> None:
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        self.watch = _Watch(f"{type(self).__name__} '{self.name}'", self.ports)
        if self.ports.bindings["entry"].key is None:
            self.blackboard = self.attach_blackboard_client(name=self.name)
            self.blackboard.register_key(key=self.watch.key, access=Access.READ)
        self.child_running = False

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if not self.child_running and not self.watch.updated():
            self.feedback_message = f"'{self.watch.key}' not updated"
            if self.WAITS:
                self.status = Status.RUNNING
            else:
                self.stop(mark_skipped(self))
            yield self
            return
        self.feedback_message = ""
        yield from self.decorated.tick()
        child_status = self.decorated.status
        self.child_running = child_status == Status.RUNNING
        if self.child_running:
            self.status = Status.RUNNING
        elif was_skipped(self.decorated):
            self.stop(mark_skipped(self))
        else:
            self.stop(Status.SUCCESS if child_status == Status.SUCCESS else Status.FAILURE)
        yield self

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:  # halted: the next tick looks at the entry again
            self.child_running = False


class SkipUnlessUpdated(_UpdatedDecorator):
    """Tick the child if the blackboard entry `entry` was written since this node last looked
    (or, the first time, if it holds a value); else SKIPPED.

    BT.CPP `SkipUnlessUpdated` (EntryUpdatedDecorator with SKIPPED): once started, a RUNNING
    child is ticked to its end without looking at the entry; the child's result (SKIPPED
    included) is the node's. A missing entry is "not updated". Halting it halts the child.
    """

    WAITS = False


class WaitValueUpdate(_UpdatedDecorator):
    """RUNNING until the blackboard entry `entry` is written (the first time: until it holds a
    value); then tick the child and return its result.

    BT.CPP `WaitValueUpdate` (EntryUpdatedDecorator with RUNNING): like SkipUnlessUpdated, but
    an entry that was not written makes the node RUNNING instead of SKIPPED, so it waits.
    """

    WAITS = True
