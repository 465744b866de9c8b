"""BehaviorTree.CPP v4's control nodes as py_trees composites, with BT.CPP's semantics.

Checked against BT.CPP v4 (src/controls/sequence_node.cpp, reactive_sequence.cpp,
sequence_with_memory_node.cpp, fallback_node.cpp, reactive_fallback.cpp, parallel_node.cpp,
if_then_else_node.cpp, while_do_else_node.cpp, src/control_node.cpp and
include/behaviortree_cpp/controls/parallel_node.h).

Where py_trees' own composite already behaves like BT.CPP it is wrapped (Sequence,
ReactiveSequence, Fallback, ReactiveFallback); where it does not, the composite is written here
(SequenceWithMemory, Parallel, IfThenElse, WhileDoElse). BT.CPP's IDLE is py_trees' INVALID;
BT.CPP "halts" a running child where py_trees calls `child.stop(Status.INVALID)`, which runs the
child's `terminate(INVALID)` so a bt_probe behaviour leaves the robot safe.

This module also holds `PortReader`, the port-binding mixin the built-ins with ports share.
"""

from __future__ import annotations

from collections import abc
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, ClassVar

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Access, Status

from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import Port, PortBindings, PortError, bind_ports
from bt_probe.errors import RunError

__all__ = [
    "Fallback",
    "IfThenElse",
    "Parallel",
    "PortReader",
    "ReactiveFallback",
    "ReactiveSequence",
    "Sequence",
    "SequenceWithMemory",
    "WhileDoElse",
    "parallel_threshold",
]

#: What a control node is given: its children, in order (None: none yet).
Children = abc.Sequence[Behaviour] | None


class PortReader:
    """Mixin: bind a built-in's declared `PORTS` and read them, literal or `{key}`.

    Literals are checked once, when the node is built (`bt_probe.bt.ports.bind_ports`). A `{key}`
    reference is read from the blackboard by `read_port`, which the nodes call when they
    (re)start, and checked against the port's type, choices and minimum then.
    """

    PORTS: ClassVar[tuple[Port, ...]] = ()
    ports: PortBindings

    def bind(self: Any, ports: Mapping[str, Any]) -> None:
        self.ports = bind_ports(type(self), ports)
        keys = self.ports.keys()
        if keys:
            self.blackboard = self.attach_blackboard_client(name=self.name)
            for key in keys.values():
                self.blackboard.register_key(key=key, access=Access.READ)

    def read_port(self: Any, name: str) -> Any:
        """The value of input port `name` now: its literal, or its blackboard entry's value."""
        binding = self.ports.bindings[name]
        if binding.key is None:
            return binding.literal
        try:
            value = self.blackboard.get(binding.key)
        except KeyError:
            raise PortError(
                f"{type(self).__name__} '{self.name}': port '{name}' refers to "
                f"{{{binding.key}}}, which is not on the blackboard"
            ) from None
        try:
            return binding.port.parse_literal(value)
        except PortError as e:
            raise PortError(
                f"{type(self).__name__} '{self.name}': {{{binding.key}}} for {e}"
            ) from None


def _reset(child: Behaviour) -> None:
    """BT.CPP's haltChild/resetChild: halt the child if running, and make it IDLE (INVALID)."""
    if child.status != Status.INVALID:
        child.stop(Status.INVALID)


def _halt_running(children: Iterable[Behaviour]) -> None:
    """Halt (stop(INVALID)) the children that are still RUNNING; leave finished ones be."""
    for child in children:
        if child.status == Status.RUNNING:
            child.stop(Status.INVALID)


# --------------------------------------------------------------------------------------------
# Sequences


class _SkippedWhenAllAre(py_trees.composites.Composite):
    """Mixin for py_trees' sequences: a success in which every child was skipped is SKIPPED.

    py_trees' Sequence already goes on past a skipped child (it is a SUCCESS with
    `bt_skipped`). When the sequence succeeds, each child has been ticked once in this
    activation (memory) or this tick (reactive) and still holds its result. The mark is set
    in `stop`, which the Sequence calls just before it hands its result to its parent.
    """

    def stop(self, new_status: Status = Status.INVALID) -> None:
        skipped = (
            new_status == Status.SUCCESS
            and bool(self.children)
            and all(was_skipped(c) for c in self.children)
        )
        super().stop(new_status)
        if skipped:
            mark_skipped(self)
        else:
            clear_skipped(self)


class Sequence(_SkippedWhenAllAre, py_trees.composites.Sequence):
    """Ticks children in order; resumes a RUNNING child; a FAILURE restarts from the first.

    BT.CPP `Sequence` is py_trees' `Sequence(memory=True)`: while a child is RUNNING the next
    tick resumes at that child (earlier children are not re-ticked); when a child fails the
    sequence fails and the next tick starts again from the first child; when all succeed it
    succeeds and restarts next time. Halting it halts the running child and resets it to the
    first child, as BT.CPP's `SequenceNode::halt` does. A skipped child counts as done; a
    Sequence whose children were all skipped is itself skipped (`_SkippedWhenAllAre`).
    """

    def __init__(self, name: str = "Sequence", children: Children = None):
        super().__init__(name=name, memory=True, children=children)


class ReactiveSequence(_SkippedWhenAllAre, py_trees.composites.Sequence):
    """Ticks children from the first on every tick; halts a later running child when an
    earlier one fails or runs.

    BT.CPP `ReactiveSequence` is py_trees' `Sequence(memory=False)`: every tick starts at the
    first child (conditions are re-checked); when a child returns RUNNING or FAILURE the
    children after it are halted (a later child that was RUNNING gets `stop(INVALID)`); when
    one runs, the earlier ones (which have finished) are reset to INVALID, as BT.CPP's "halt
    every other child" makes them IDLE.
    BT.CPP can optionally throw when two different children return RUNNING; this does not.
    Skipped children count as done; all of them skipped makes the node skipped.
    """

    def __init__(self, name: str = "ReactiveSequence", children: Children = None):
        # BT.CPP's XML parser refuses two AsyncSequence children (xml_parsing.cpp): each
        # yields between its children, and a reactive parent would halt one for the other
        if sum(type(c).__name__ == "AsyncSequence" for c in children or ()) > 1:
            raise ValueError("A ReactiveSequence cannot have more than one async child")
        super().__init__(name=name, memory=False, children=children)

    def tick(self) -> Iterator[Behaviour]:
        for node in super().tick():
            if node is self and self.status == Status.RUNNING:
                # BT.CPP halts every other child when one runs: the earlier ones, which
                # succeeded or were skipped, are reset to IDLE too
                for child in self.children:
                    if child is not self.current_child:
                        _reset(child)
            yield node


class SequenceWithMemory(py_trees.composites.Composite):
    """Ticks children in order; neither RUNNING nor FAILURE restarts it: the next tick resumes
    at the child that was running or that failed.

    BT.CPP `SequenceWithMemory` (sequence_with_memory_node.cpp): the index of the current
    child is reset only when the whole sequence has succeeded. After a FAILURE the next tick
    ticks the failed child again (the children before it, which succeeded, are not re-ticked).
    BT.CPP's `halt()` does not reset the index either (its reset line is commented out), so a
    halted SequenceWithMemory also resumes at the child it had reached; this one does the same.
    py_trees has no equivalent composite (its `Sequence(memory=True)` restarts after a failure).
    """

    def __init__(self, name: str = "SequenceWithMemory", children: Children = None):
        super().__init__(name=name, children=children)
        self.index = 0
        self.skipped_count = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            self.skipped_count = 0
            self.initialise()
        while self.index < len(self.children):
            child = self.children[self.index]
            self.current_child = child
            yield from child.tick()
            if child.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if child.status != Status.SUCCESS:  # FAILURE (or a child gone INVALID)
                self.feedback_message = f"'{child.name}' failed; resumes there next tick"
                self.stop(Status.FAILURE)
                yield self
                return
            self.skipped_count += was_skipped(child)
            self.index += 1
        self.index = 0
        self.feedback_message = ""
        all_skipped = self.skipped_count == len(self.children)
        self.skipped_count = 0
        self.stop(mark_skipped(self) if all_skipped else Status.SUCCESS)
        yield self


# --------------------------------------------------------------------------------------------
# Fallbacks


class _Fallback(py_trees.composites.Selector):
    """BT.CPP's fallbacks on py_trees' Selector, with SKIPPED: a skipped child is passed over
    like a failed one, and a fallback whose children were all skipped is itself skipped.

    With `memory` (Fallback) a RUNNING child is resumed on the next tick and the children
    before it are not ticked again; without (ReactiveFallback) every tick starts at the first
    child. A child that runs or succeeds halts (`stop(INVALID)`) the children after it that
    have a status, as py_trees' Selector does.
    """

    def __init__(self, name: str, memory: bool, children: Children = None):
        super().__init__(name=name, memory=memory, children=children)
        self.skipped_count = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            self.current_child = self.children[0] if self.children else None
            self.skipped_count = 0
            self.initialise()
        if not self.children:
            self.current_child = None
            self.stop(Status.FAILURE)
            yield self
            return
        start = 0
        if self.memory and self.current_child is not None:
            start = self.children.index(self.current_child)
            for earlier in self.children[:start]:
                _reset(earlier)
        else:
            self.skipped_count = 0  # reactive: this tick's children only
        previous = self.current_child
        for index in range(start, len(self.children)):
            child = self.children[index]
            yield from child.tick()
            if was_skipped(child):
                self.skipped_count += 1
                continue
            if child.status in (Status.RUNNING, Status.SUCCESS):
                self.current_child = child
                if previous is not child:  # a new child took over: halt the ones after it
                    for later in self.children[index + 1 :]:
                        _reset(later)
                if child.status == Status.SUCCESS:
                    self.stop(Status.SUCCESS)
                else:
                    if not self.memory:  # BT.CPP: the earlier (failed) children are reset
                        for earlier in self.children[:index]:
                            _reset(earlier)
                    self.status = Status.RUNNING
                yield self
                return
        all_skipped = self.skipped_count == len(self.children)
        self.skipped_count = 0
        self.stop(mark_skipped(self) if all_skipped else Status.FAILURE)
        self.current_child = self.children[-1]
        yield self


class Fallback(_Fallback):
    """Ticks children in order until one succeeds; resumes a RUNNING child; restarts after it
    finishes.

    BT.CPP `Fallback` (fallback_node.cpp) is py_trees' `Selector(memory=True)`: a RUNNING
    child is resumed on the next tick without re-ticking the children before it; a SUCCESS
    ends the fallback with SUCCESS, all children failing ends it with FAILURE, and either way
    the next tick starts from the first child. A skipped child is passed over; all of them
    skipped makes the fallback skipped.
    """

    def __init__(self, name: str = "Fallback", children: Children = None):
        super().__init__(name=name, memory=True, children=children)


class ReactiveFallback(_Fallback):
    """Ticks children from the first on every tick; halts a later running child when an
    earlier one succeeds or runs.

    BT.CPP `ReactiveFallback` (reactive_fallback.cpp) is py_trees' `Selector(memory=False)`
    (priority interrupts): when a higher-priority child returns RUNNING or SUCCESS, the
    lower-priority child that was running is halted (`stop(INVALID)`), and when one runs the
    earlier (failed) ones are reset to INVALID, as BT.CPP makes them IDLE. BT.CPP can optionally
    throw when two different children return RUNNING; this does not. Skipped children are
    passed over; all of them skipped in one tick makes the node skipped.
    """

    def __init__(self, name: str = "ReactiveFallback", children: Children = None):
        super().__init__(name=name, memory=False, children=children)


# --------------------------------------------------------------------------------------------
# Parallel


def parallel_threshold(count: int, n_children: int) -> int:
    """BT.CPP's Parallel threshold: `count` if >= 0, else Python-style from the end
    (-1 = all children, -2 = all but one, ...), never below 0."""
    return count if count >= 0 else max(n_children + count + 1, 0)


def parallel_count_error(name: str, count: Any, n_children: int) -> str | None:
    """Why a Parallel count can never be met by `n_children` children, or None if it can."""
    if not isinstance(count, int) or isinstance(count, bool):
        return None  # a {key} reference: checked when the node starts
    if parallel_threshold(count, n_children) > n_children:
        never = "succeed" if name == "success_count" else "fail"
        return (
            f"Parallel: {name}={count} is more than its {n_children} children "
            f"(it could never {never})"
        )
    return None


class Parallel(PortReader, py_trees.composites.Composite):
    """Ticks all children every tick; SUCCESS when `success_count` have succeeded, FAILURE when
    `failure_count` have failed or success can no longer be reached; halts the rest.

    BT.CPP `Parallel` (parallel_node.cpp, parallel_node.h), M of N:

    - Defaults `success_count=-1` (all children) and `failure_count=1`. A negative count counts
      from the end, like a Python index: -1 = N, -2 = N-1, ... (never below 0).
    - A child that has finished is not ticked again until the Parallel itself finishes (or is
      halted).
    - The thresholds are checked after *each* child is ticked, so the Parallel can finish in
      the middle of a tick: the children after the deciding one are not ticked that tick.
    - SUCCESS when successes >= success threshold. FAILURE when failures reach the failure
      threshold, or when N - failures < success threshold (success has become impossible).
    - On finishing, the children still RUNNING are halted (`stop(INVALID)`).
    - A skipped child is not done: it is ticked again next tick. With a negative
      `success_count`, this tick's skipped children count towards success; when every
      child is skipped the Parallel is skipped.
    - A threshold larger than N is an error: the loader reports literals at load time (see
      `bt_probe.bt.builtins.validate_children`); a `{key}` count is checked when the node starts
      and raises PortError.

    py_trees' own Parallel has no M-of-N policy and fails on the first failure.
    """

    PORTS = (
        Port(
            "success_count",
            type=int,
            default=-1,
            description="number of children that must succeed for SUCCESS (-1: all)",
        ),
        Port(
            "failure_count",
            type=int,
            default=1,
            description="number of children that must fail for FAILURE (-1: all)",
        ),
    )

    def __init__(
        self,
        name: str = "Parallel",
        children: Children = None,
        **ports: Any,
    ):
        py_trees.composites.Composite.__init__(self, name=name, children=children)
        self.bind(ports)
        self.completed: set[int] = set()
        self.successes = 0
        self.failures = 0
        self.success_threshold = 0
        self.failure_threshold = 0
        self.success_counts_skipped = False

    def initialise(self) -> None:
        n = len(self.children)
        thresholds = {}
        for port in ("success_count", "failure_count"):
            count = self.read_port(port)
            error = parallel_count_error(port, count, n)
            if error:
                raise PortError(f"{error} ['{self.name}']")
            thresholds[port] = parallel_threshold(count, n)
        self.success_threshold = thresholds["success_count"]
        self.failure_threshold = thresholds["failure_count"]
        self.success_counts_skipped = self.read_port("success_count") < 0
        self.completed = set()
        self.successes = 0
        self.failures = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            for child in self.children:
                _reset(child)
            self.current_child = None
            self.initialise()
        n = len(self.children)
        skipped = 0  # this tick's: a skipped child is ticked again next tick
        for i, child in enumerate(self.children):
            if i not in self.completed:
                self.current_child = child
                yield from child.tick()
                if was_skipped(child):
                    skipped += 1
                elif child.status == Status.SUCCESS:
                    self.completed.add(i)
                    self.successes += 1
                elif child.status in (Status.FAILURE, Status.INVALID):
                    self.completed.add(i)
                    self.failures += 1
            if self.successes >= self.success_threshold or (
                self.success_counts_skipped and self.successes + skipped >= self.success_threshold
            ):
                yield from self._finish(Status.SUCCESS)
                return
            if n - self.failures < self.success_threshold or (
                self.failures >= self.failure_threshold
            ):
                yield from self._finish(Status.FAILURE)
                return
        self.feedback_message = f"{self.successes} succeeded, {self.failures} failed of {n}"
        if skipped == n:  # every child skipped
            self.stop(mark_skipped(self))
        else:
            self.status = Status.RUNNING
        yield self

    def _finish(self, status: Status) -> Iterator[Behaviour]:
        _halt_running(self.children)
        n = len(self.children)
        self.feedback_message = f"{self.successes} succeeded, {self.failures} failed of {n}"
        self.completed = set()
        self.stop(status)
        yield self


# --------------------------------------------------------------------------------------------
# Conditional controls


class IfThenElse(py_trees.composites.Composite):
    """2 or 3 children: if the first succeeds tick the second, else the third (or FAIL).

    BT.CPP `IfThenElse` (if_then_else_node.cpp): the condition (first child) is ticked until
    it finishes; once a branch is chosen, the condition is not re-ticked while that branch is
    RUNNING. The branch's result is the node's result, SKIPPED included. With 2 children a
    failed condition returns FAILURE. Halting resets it to the condition. A skipped condition
    is an error, as in BT.CPP ("Something unexpected happened in IfThenElseNode").
    """

    def __init__(self, name: str = "IfThenElse", children: Children = None):
        super().__init__(name=name, children=children)
        self.branch = 0

    def initialise(self) -> None:
        self.branch = 0

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            for child in self.children:
                _reset(child)
            self.initialise()
        if self.branch == 0:
            condition = self.children[0]
            self.current_child = condition
            yield from condition.tick()
            if condition.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if was_skipped(condition):
                raise RunError(
                    f"IfThenElse '{self.name}': its condition (first child) was skipped "
                    "(BT.CPP: Something unexpected happened in IfThenElseNode)"
                )
            if condition.status == Status.SUCCESS:
                self.branch = 1
            elif len(self.children) == 3:
                self.branch = 2
            else:
                self.stop(Status.FAILURE)
                yield self
                return
        branch = self.children[self.branch]
        self.current_child = branch
        yield from branch.tick()
        _finish_with(self, branch)
        yield self


def _finish_with(node: Behaviour, branch: Behaviour) -> None:
    """`node` takes the status of the `branch` it ticked: RUNNING, SKIPPED or its result."""
    if branch.status == Status.RUNNING:
        node.status = Status.RUNNING
    elif was_skipped(branch):
        node.stop(mark_skipped(node))
    else:
        node.stop(Status.SUCCESS if branch.status == Status.SUCCESS else Status.FAILURE)


class WhileDoElse(py_trees.composites.Composite):
    """2 or 3 children: every tick re-checks the first; while it succeeds tick the second,
    else the third (or FAIL), halting the branch not taken.

    BT.CPP `WhileDoElse` (while_do_else_node.cpp): the condition is ticked on every tick (it is
    reactive, unlike IfThenElse); if the condition is RUNNING so is the node; switching branch
    halts the other branch if it was RUNNING. With 2 children a failed condition returns
    FAILURE (and halts the "do" branch). The branch's result is the node's, SKIPPED
    included. A skipped condition is an error (BT.CPP returns IDLE then, which its parent
    refuses).
    """

    def __init__(self, name: str = "WhileDoElse", children: Children = None):
        super().__init__(name=name, children=children)

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            for child in self.children:
                _reset(child)
            self.initialise()
        condition = self.children[0]
        self.current_child = condition
        yield from condition.tick()
        if condition.status == Status.RUNNING:
            self.status = Status.RUNNING
            yield self
            return
        if was_skipped(condition):
            raise RunError(
                f"WhileDoElse '{self.name}': its condition (first child) was skipped "
                "(BT.CPP returns IDLE then, which no parent accepts)"
            )
        branch: Behaviour | None
        if condition.status == Status.SUCCESS:
            branch, other = self.children[1], self.children[2:]
        elif len(self.children) == 3:
            branch, other = self.children[2], self.children[1:2]
        else:
            branch, other = None, self.children[1:2]
        _halt_running(other)
        if branch is None:
            self.stop(Status.FAILURE)
            yield self
            return
        self.current_child = branch
        yield from branch.tick()
        _finish_with(self, branch)
        yield self
