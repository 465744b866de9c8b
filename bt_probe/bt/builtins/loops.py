"""BehaviorTree.CPP's LoopInt, LoopDouble, LoopString, LoopBool: tick the child once per item of
a queue, writing the item to `value` first.

Checked against BT.CPP 4.10 (include/behaviortree_cpp/decorators/loop_node.h,
tests/gtest_loop.cpp, tests/gtest_ports.cpp Issue969 / Issue1065).

What `queue` may be, and how each maps to BT.CPP's:

- A literal `"1;2;3"`: BT.CPP's string queue, split at ';' (an empty string is an empty
  queue), parsed to the item type when the tree is built (a bad item is a load error). Each
  start of the node works on a fresh copy.
- `{key}` holding a `collections.deque`: BT.CPP's SharedQueue. Items are popped from the
  blackboard's deque itself, so other nodes see it shrink and may push more; it is re-read
  before each pop.
- `{key}` holding a list or tuple: BT.CPP's std::vector. Copied once per start of the node
  and popped from the copy; the blackboard's list is left alone.
- `{key}` holding a str: parsed like a literal, once per start (BT.CPP's issue 1065: a
  SubTree port given "1;2;3").

Items are converted to the item type as ports are (an int is accepted for LoopDouble, "3"
for LoopInt); one that does not convert raises PortError. Not expressible here: BT.CPP's
`queue` is an inout port (an untyped BidirectionalPort); bt_probe's ports take literals only
on inputs, so it is an input port (the deque is still popped in place, which needs no
write access in py_trees), and BT.CPP's "json:[...]" strings are not parsed.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from typing import Any, ClassVar

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Access, Status

from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped
from bt_probe.bt.ports import Port, PortError

__all__ = ["LoopBool", "LoopDouble", "LoopInt", "LoopString", "split_queue"]

#: What if_empty may say (BT.CPP's NodeStatus names; IDLE would be a logic error there).
IF_EMPTY = ("SUCCESS", "FAILURE", "SKIPPED", "RUNNING")


def split_queue(text: str) -> list[str]:
    """BT.CPP's splitString(text, ';'): "" -> [], "a;b;" -> ["a", "b"], "a;;b" -> ["a", "", "b"]."""
    parts = text.split(";")
    if parts and parts[-1] == "":
        parts.pop()
    return parts


def _ports(item: type) -> tuple[Port, ...]:
    return (
        Port(
            "queue",
            description='the items: "a;b;c", or {key} holding a deque (popped in place), '
            "a list or a string",
        ),
        Port(
            "if_empty",
            default="SUCCESS",
            choices=IF_EMPTY,
            description="status to return if the queue is empty",
        ),
        Port("value", direction="output", type=item, description="the item popped last"),
    )


class _Loop(PortReader, py_trees.decorators.Decorator):
    """Pop an item, write it to `value`, tick the child; RUNNING until the queue is empty."""

    ITEM: ClassVar[type] = str

    def __init__(self, name: str, child: Behaviour, **ports: Any) -> None:
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        value = self.ports.bindings["value"]
        if value.key is not None:
            self.blackboard.register_key(key=value.key, access=Access.WRITE)
        queue = self.ports.bindings["queue"]
        self.static_queue = None if queue.key is not None else self._parse(str(queue.literal))
        self.current: deque[Any] | None = None
        self.child_running = False

    def _item(self, item: Any) -> Any:
        port = self.ports.bindings["value"].port
        if isinstance(item, self.ITEM) and not (isinstance(item, bool) and self.ITEM is not bool):
            return item
        if self.ITEM is float and isinstance(item, int) and not isinstance(item, bool):
            return float(item)
        if isinstance(item, str):
            try:
                return port.parse_literal(item)
            except PortError as e:
                raise PortError(f"{type(self).__name__} '{self.name}': queue item {e}") from None
        raise PortError(
            f"{type(self).__name__} '{self.name}': queue item {item!r} is not {self.ITEM.__name__}"
        )

    def _parse(self, text: str) -> list[Any]:
        return [self._item(part) for part in split_queue(text)]

    def _read_queue(self) -> None:
        """BT.CPP: a shared queue is re-read before each pop; a vector or a string is copied
        on the first read of a start."""
        key = self.ports.bindings["queue"].key
        assert key is not None
        try:
            raw = self.blackboard.get(key)
        except KeyError:
            raise PortError(
                f"{type(self).__name__} '{self.name}': port 'queue' refers to {{{key}}}, "
                "which is not on the blackboard"
            ) from None
        if isinstance(raw, deque):
            self.current = raw
        elif self.current is None:
            if isinstance(raw, (list, tuple)):
                self.current = deque(self._item(item) for item in raw)
            elif isinstance(raw, str):
                self.current = deque(self._parse(raw))
            else:
                raise PortError(
                    f"{type(self).__name__} '{self.name}': {{{key}}} must hold a deque, "
                    f"a list, a tuple or a string, not {type(raw).__name__}"
                )

    def _write_value(self, value: Any) -> None:
        key = self.ports.bindings["value"].key
        if key is not None:
            self.blackboard.set(key, value, overwrite=True)

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            self.child_running = False
            self.current = None if self.static_queue is None else deque(self.static_queue)
        popped = False
        if not self.child_running:
            if self.static_queue is None:
                self._read_queue()
            if self.current:
                self._write_value(self._item(self.current.popleft()))
                popped = True
        if not popped and not self.child_running:
            yield from self._empty()
            return
        yield from self.decorated.tick()
        child_status = self.decorated.status
        self.child_running = child_status == Status.RUNNING
        if child_status in (Status.FAILURE, Status.INVALID):
            self.feedback_message = "child failed"
            self.stop(Status.FAILURE)
        else:
            self.feedback_message = f"{len(self.current or ())} items left"
            self.status = Status.RUNNING
        yield self

    def _empty(self) -> Iterator[Behaviour]:
        status = str(self.read_port("if_empty"))
        self.feedback_message = f"queue empty: {status}"
        if status == "RUNNING":
            self.status = Status.RUNNING
        elif status == "SKIPPED":
            self.stop(mark_skipped(self))
        else:
            self.stop(Status.SUCCESS if status == "SUCCESS" else Status.FAILURE)
        yield self

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:  # halted: the next start takes the queue afresh
            self.child_running = False
            self.current = None


_DOC = """Ticks the child once per item of `queue` ({item}s), writing the item to `value`
    before each; RUNNING while items are left, then `if_empty`; FAILURE if the child fails.

    BT.CPP `{name}` (LoopNode<{cpp}>, loop_node.h): one item per tick (a child that succeeds
    makes the node RUNNING, and the next item is popped on the next tick); a RUNNING child is
    resumed without a pop; a skipped child also leaves the node RUNNING. When no item is left
    (or the queue is empty from the start, in which case the child is never ticked) the node
    returns `if_empty`: SUCCESS (default), FAILURE, SKIPPED or RUNNING. Each start takes the
    queue afresh; see the module docstring for what `queue` may hold.
    """


def _doc(name: str, item: str, cpp: str) -> str:
    return _DOC.format(name=name, item=item, cpp=cpp)


class LoopInt(_Loop):
    __doc__ = _doc("LoopInt", "integer", "int")
    ITEM = int
    PORTS = _ports(int)


class LoopDouble(_Loop):
    __doc__ = _doc("LoopDouble", "number", "double")
    ITEM = float
    PORTS = _ports(float)


class LoopString(_Loop):
    __doc__ = _doc("LoopString", "string", "std::string")
    ITEM = str
    PORTS = _ports(str)


class LoopBool(_Loop):
    __doc__ = _doc("LoopBool", "true/false", "bool")
    ITEM = bool
    PORTS = _ports(bool)
