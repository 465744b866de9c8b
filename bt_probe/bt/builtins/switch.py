"""BehaviorTree.CPP's Switch2 ... Switch6: tick the child whose `case_N` matches `variable`.

Checked against BT.CPP 4.10 (include/behaviortree_cpp/controls/switch_node.h,
src/controls/switch_node.cpp, tests/gtest_switch.cpp).
"""

from __future__ import annotations

import math
import re
from collections import abc
from collections.abc import Iterator, Mapping
from typing import Any, ClassVar

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import Port

__all__ = ["Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "strings_match"]

_INT = re.compile(r"-?[0-9]+")
# What std::from_chars(double) takes: no sign but '-', no spaces, no hex in general format.
_REAL = re.compile(r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|-?(?i:inf(?:inity)?|nan)")
_INT32 = range(-(2**31), 2**31)
_FLT_EPSILON = 2.0**-23

#: What a control node is given: its children, in order (None: none yet).
Children = abc.Sequence[Behaviour] | None


def strings_match(a: str, b: str, enums: Mapping[str, int] | None = None) -> bool:
    """BT.CPP's CheckStringEquality: equal as text, as integers, or as reals within float eps.

    Each side must be a whole number (or real) to compare as one: "5" matches "5.0", but "5 "
    and "5abc" do not match "5". A name in `enums` (the scripting enums) stands for its value.
    """
    if a == b:
        return True
    x, y = _as_int(a, enums), _as_int(b, enums)
    if x is not None and x == y:
        return True
    u, v = _as_real(a, enums), _as_real(b, enums)
    return u is not None and v is not None and abs(u - v) <= _FLT_EPSILON


def _as_int(text: str, enums: Mapping[str, int] | None) -> int | None:
    """std::from_chars<int> over the whole text (or an enum's value), else None."""
    if enums and text in enums:
        return enums[text]
    if _INT.fullmatch(text) and int(text) in _INT32:
        return int(text)
    return None


def _as_real(text: str, enums: Mapping[str, int] | None) -> float | None:
    """std::from_chars<double> over the whole text (or an enum's value), else None (NaN too:
    it equals nothing)."""
    if enums and text in enums:
        return float(enums[text])
    if not _REAL.fullmatch(text):
        return None
    value = float(text)
    return None if math.isnan(value) else value


def _as_text(value: Any) -> str | None:
    """A blackboard value as BT.CPP's getInput<std::string> gives it (None: it cannot)."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):  # BT.CPP's Any holds a bool as an integer
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:f}"  # std::to_string(double)
    return None


def _switch_ports(n: int) -> tuple[Port, ...]:
    cases = tuple(
        Port(f"case_{i}", description=f"the value of variable that selects child {i}")
        for i in range(1, n + 1)
    )
    return (Port("variable", description="the value to match against the cases"), *cases)


class _Switch(PortReader, py_trees.composites.Composite):
    """N cases + a default: tick the child of the first case that matches `variable`."""

    NUM_CASES: ClassVar[int] = 0

    def __init__(self, name: str = "", children: Children = None, **ports: Any) -> None:
        py_trees.composites.Composite.__init__(
            self, name=name or type(self).__name__, children=children
        )
        self.bind(ports)
        self.running_child = -1
        self.enums: Mapping[str, int] = {}

    def bind_enums(self, enums: Mapping[str, int]) -> None:
        """Take the scripting enums (name -> value) that `case_K` and `variable` may name."""
        self.enums = enums

    def _text(self, port: str) -> str | None:
        binding = self.ports.bindings[port]
        if binding.key is None:
            return str(binding.literal)
        try:
            return _as_text(self.blackboard.get(binding.key))
        except KeyError:
            return None

    def selected(self) -> int:
        """The index of the child to tick now: the first matching case, else the default."""
        variable = self._text("variable")
        if variable is not None:
            for i in range(self.NUM_CASES):
                case = self._text(f"case_{i + 1}")
                if case is not None and strings_match(variable, case, self.enums):
                    return i
        return self.NUM_CASES

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if len(self.children) != self.NUM_CASES + 1:
            raise ValueError(
                f"{type(self).__name__} '{self.name}' needs {self.NUM_CASES + 1} children "
                f"(the cases and a default), has {len(self.children)}"
            )
        if self.status != Status.RUNNING:
            self.running_child = -1
        match = self.selected()
        if self.running_child not in (-1, match):
            previous = self.children[self.running_child]
            if previous.status != Status.INVALID:
                previous.stop(Status.INVALID)
        child = self.children[match]
        self.current_child = child
        yield from child.tick()
        if child.status == Status.RUNNING:
            self.running_child = match
            self.status = Status.RUNNING
        else:
            self.running_child = -1
            if was_skipped(child):
                self.stop(mark_skipped(self))
            else:
                self.stop(Status.SUCCESS if child.status == Status.SUCCESS else Status.FAILURE)
        yield self


_DOC = """Ticks the child of the first case (`case_1` ... `case_{n}`) that matches `variable`,
    else the last child, the default.

    BT.CPP `Switch{n}` (SwitchNode<{n}>, switch_node.h): on every tick `variable` is compared
    with `case_1` ... `case_{n}` in order, as text, else as integers, else as reals (within
    float epsilon); a missing `variable` entry picks the default, a missing `case_K` entry
    never matches. If the pick changes while another child is RUNNING, that child is halted.
    The picked child's result is the node's (SKIPPED included). Needs exactly {children}
    children (BT.CPP checks this at the first tick, bt_probe when it loads). A non-text value
    is compared as BT.CPP converts it to text: a bool as 1/0, a float as "%f" (1.500000).
    Scripting enum names compare as their values once the loader has given the node the
    registry's enums (`bind_enums`).
    """


class Switch2(_Switch):
    __doc__ = _DOC.format(n=2, children=3)
    NUM_CASES = 2
    PORTS = _switch_ports(2)


class Switch3(_Switch):
    __doc__ = _DOC.format(n=3, children=4)
    NUM_CASES = 3
    PORTS = _switch_ports(3)


class Switch4(_Switch):
    __doc__ = _DOC.format(n=4, children=5)
    NUM_CASES = 4
    PORTS = _switch_ports(4)


class Switch5(_Switch):
    __doc__ = _DOC.format(n=5, children=6)
    NUM_CASES = 5
    PORTS = _switch_ports(5)


class Switch6(_Switch):
    __doc__ = _DOC.format(n=6, children=7)
    NUM_CASES = 6
    PORTS = _switch_ports(6)
