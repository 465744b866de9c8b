"""The typed test nodes of BT.CPP's port, subtree and blackboard gtests, as bt_probe leaves.

Named after their BT.CPP counterparts (tests/gtest_port_type_rules.cpp, gtest_ports.cpp,
gtest_subtree.cpp, gtest_blackboard.cpp, gtest_enums.cpp, sample_nodes/dummy_nodes.h). A
BT.CPP node that throws from tick() raises PortError here, so a case's `error` sees it; one
that returns FAILURE when getInput fails returns FAILURE here too. A C++ enum port is read
by `_EnumReader` (BT.CPP's TreeNode::parseString for enums).

The case files that use them say so in their `skip` ("needs tests/btcpp/port_nodes.py ...")
until the harness registers `PORT_TEST_NODES`; tests/test_loader_rules.py runs those cases
with them registered meanwhile.
"""

from __future__ import annotations

from typing import Any, ClassVar

from py_trees.blackboard import Blackboard
from py_trees.common import Status

from bt_probe.bt.ports import AnyTypeAllowed, AnyValue, Kind, Port, PortedBehaviour, PortError
from bt_probe.bt.registry import NodeType, from_behaviour_class

#: What `skip` says in a case that needs these nodes (the marker tests/test_loader_rules.py
#: looks for).
NEEDS = "needs tests/btcpp/port_nodes.py registered in the harness"


class _Leaf(PortedBehaviour):
    KIND: ClassVar[Kind] = "Action"
    __test__ = False

    def get(self, name: str) -> Any:
        """BT.CPP's getInput: the value, or None when the entry is missing."""
        try:
            return self.port(name)
        except (KeyError, PortError):
            return None


def _out(name: str, kind: type) -> Port:
    return Port(name, "output", type=kind, default=None)


class NodeWithIntPorts(_Leaf):
    """output = input * 2 (FAILURE without input)."""

    PORTS = (Port("input", type=int, default=None), _out("output", int))

    def update(self) -> Status:
        value = self.get("input")
        if value is None:
            return Status.FAILURE
        self.set_port("output", value * 2)
        return Status.SUCCESS


class _CopiesInput(_Leaf):
    """FAILURE without an input; otherwise writes the input to `output` and succeeds."""

    def update(self) -> Status:
        value = self.get("input")
        if value is None:
            return Status.FAILURE
        self.set_port("output", value)
        return Status.SUCCESS


class NodeWithStringPorts(_CopiesInput):
    PORTS = (Port("input", default=None), _out("output", str))


class NodeWithDoublePorts(_CopiesInput):
    PORTS = (Port("input", type=float, default=None), _out("output", float))


class NodeWithGenericPorts(_Leaf):
    """InputPort<>() / OutputPort<>(): SUCCESS, writes nothing."""

    PORTS = (Port("input", type=AnyTypeAllowed, default=None), _out("output", AnyTypeAllowed))

    def update(self) -> Status:
        return Status.SUCCESS


class NodeWithAnyPorts(_Leaf):
    """BT::Any ports: writes 42, "hello" and 3.14 to `output` in turn."""

    PORTS = (Port("input", type=AnyValue, default=None), _out("output", AnyValue))

    def update(self) -> Status:
        for value in (42, "hello", 3.14):
            self.set_port("output", value)
        return Status.SUCCESS


class NodeWithPorts(_Leaf):
    """gtest_ports: SUCCESS if in_port_A (default 42) is 42 and in_port_B is 66."""

    PORTS = (Port("in_port_A", type=int, default=42), Port("in_port_B", type=int))

    def update(self) -> Status:
        a, b = self.get("in_port_A"), self.get("in_port_B")
        if a is None or b is None:
            raise PortError(f"{self.name}: missing input")
        return Status.SUCCESS if (a, b) == (42, 66) else Status.FAILURE


class MyType:
    """gtest_ports' MyType (a struct with a string)."""

    def __init__(self, value: str = "") -> None:
        self.value = value


class NodeInPorts(_Leaf):
    PORTS = (Port("int_port", type=int), Port("any_port", type=MyType))

    def update(self) -> Status:
        ok = self.get("int_port") is not None and self.get("any_port") is not None
        return Status.SUCCESS if ok else Status.FAILURE


class NodeOutPorts(_Leaf):
    PORTS = (_out("int_port", int), _out("any_port", MyType))

    def update(self) -> Status:
        return Status.SUCCESS


class NodeWithDefaultStrings(_Leaf):
    """gtest_ports: defaults "hello", "{msg}" and "{=}"; raises on a value it did not expect."""

    PORTS = (
        Port("input", default=None),
        Port("msgA", default="hello"),
        Port("msgB", default="{msg}"),
        Port("msgC", default="{=}"),
    )

    def update(self) -> Status:
        want = {"input": "from XML", "msgA": "hello", "msgB": "ciao", "msgC": "hola"}
        for name, value in want.items():
            if self.get(name) != value:
                raise PortError(f"failed {name}")
        return Status.SUCCESS


class SaySomething(_Leaf):
    """sample_nodes' SaySomething: needs `message` (raises without it), SUCCESS."""

    PORTS = (Port("message", default=None),)

    def update(self) -> Status:
        if self.get("message") is None:
            raise PortError(f"{self.name}: missing required input [message]")
        return Status.SUCCESS


class CopyPorts(_Leaf):
    """gtest_subtree: out = in (raises without in)."""

    PORTS = (Port("in", default=None), _out("out", str))

    def update(self) -> Status:
        value = self.get("in")
        if value is None:
            raise PortError(f"{self.name}: missing required input [message]")
        self.set_port("out", value)
        return Status.SUCCESS


class Assert(_Leaf):
    """gtest_subtree: SUCCESS if `condition` is true."""

    PORTS = (Port("condition", type=bool, default=None),)

    def update(self) -> Status:
        return Status.SUCCESS if self.get("condition") else Status.FAILURE


class PrintToConsole(_Leaf):
    """gtest_subtree: appends `message` to the main tree's `console` entry (BT.CPP appends to
    a C++ vector); FAILURE without it."""

    PORTS = (Port("message", default=None),)

    def update(self) -> Status:
        value = self.get("message")
        if value is None:
            return Status.FAILURE
        CONSOLE.append(value)
        return Status.SUCCESS


#: What PrintToConsole printed, in order.
CONSOLE: list[str] = []


class BB_TestNode(_Leaf):  # noqa: N801 (BT.CPP's name)
    """gtest_blackboard: out_port = in_port * 2; raises without in_port ("BB_TestNode needs
    input") or when out_port is not remapped to an entry ("BB_TestNode failed output", BT.CPP's
    setOutput failing)."""

    PORTS = (Port("in_port", type=int, default=None), _out("out_port", int))

    def update(self) -> Status:
        value = self.get("in_port")
        if value is None:
            raise PortError("BB_TestNode needs input: in_port")
        if self.ports.bindings["out_port"].key is None:
            raise PortError("BB_TestNode failed output")
        self.set_port("out_port", value * 2)
        return Status.SUCCESS


class ComparisonNode(_Leaf):
    """gtest_blackboard: SUCCESS if `first operator second` (int32 ports), else FAILURE;
    raises when an input cannot be read."""

    KIND = "Condition"
    PORTS = (
        Port("first", type=int, default=None),
        Port("second", type=int, default=None),
        Port("operator", default=None),
    )

    def update(self) -> Status:
        a, b, op = self.get("first"), self.get("second"), self.get("operator")
        if a is None or b is None or op is None:
            raise PortError("can't access input")
        holds = {
            "==": a == b,
            "!=": a != b,
            "<=": a <= b,
            ">=": a >= b,
            "<": a < b,
            ">": a > b,
        }.get(op, False)
        return Status.SUCCESS if holds else Status.FAILURE


class ActionWithLockedPort(_Leaf):
    """gtest_blackboard (issue 942): BidirectionalPort<int> `value`, default `{=}`; writes 42
    through it (BT.CPP: getLockedPortContent, then assign) and succeeds, or fails when the
    port reaches no entry (BT.CPP's `locked_valid = false`)."""

    PORTS = (Port("value", "inout", type=int, default="{=}"),)

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.locked_valid = False

    def update(self) -> Status:
        self.locked_valid = self.ports.bindings["value"].key is not None
        if not self.locked_valid:
            return Status.FAILURE
        self.set_port("value", 42)
        return Status.SUCCESS


_INT32 = range(-(2**31), 2**31)


class _EnumReader(_Leaf):
    """Reads the C++ enum port `ENUM_PORT` as BT.CPP's getInput<Enum> does (TreeNode::
    parseString): a string is a registered scripting enum's name, else a whole int32 ("2");
    an entry holding a number is that number. The loader hands over the registry's enums
    (`bind_enums`). The port is untyped here (bt_probe has no enum port type), so a literal
    like "Blue" reaches the node, as BT.CPP parses it at tick time."""

    ENUM_PORT: ClassVar[str] = ""

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.enums: dict[str, int] = {}

    def bind_enums(self, enums: Any) -> None:
        self.enums = dict(enums)

    def read_enum(self) -> int | None:
        """The port's value as the enum's integer, or None where getInput fails."""
        value = self.get(self.ENUM_PORT)
        if isinstance(value, str):
            if value in self.enums:
                return self.enums[value]
            text = value
            digits = text[1:] if text.startswith("-") else text
            if digits.isascii() and digits.isdigit() and int(text) in _INT32:
                return int(text)
            return None  # convertFromString<Enum> has no specialization: it throws
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        if isinstance(value, float) and not value.is_integer():
            return None
        return int(value)


class ActionEnum(_EnumReader):
    """gtest_enums: reads InputPort<Color> `color` and succeeds. BT.CPP keeps what it read in
    the node (`color`), which the gtest inspects; here it is appended to the main tree's list
    entry `received` (nothing when getInput fails), for a case to check."""

    ENUM_PORT = "color"
    PORTS = (Port("color", type=AnyTypeAllowed, default=None),)

    def update(self) -> Status:
        color = self.read_enum()
        if color is not None:
            key = Blackboard.absolute_name("/", "received")
            Blackboard.set(key, [*Blackboard.storage.get(key, []), color])
        return Status.SUCCESS


class PrintEnum(_EnumReader):
    """gtest_enums: InputPort<BatteryStatus> `enum`; FAILURE when it cannot be read, else
    SUCCESS."""

    KIND = "Condition"
    ENUM_PORT = "enum"
    PORTS = (Port("enum", type=AnyTypeAllowed, default=None),)

    def update(self) -> Status:
        return Status.FAILURE if self.read_enum() is None else Status.SUCCESS


class IsHealthOk(_Leaf):
    """gtest_enums: SUCCESS if `health` is true; FAILURE if false or missing."""

    KIND = "Condition"
    PORTS = (Port("check_name", default=None), Port("health", type=bool, default=None))

    def update(self) -> Status:
        return Status.SUCCESS if self.get("health") is True else Status.FAILURE


PORT_TEST_NODES: tuple[type[_Leaf], ...] = (
    NodeWithIntPorts,
    NodeWithStringPorts,
    NodeWithDoublePorts,
    NodeWithGenericPorts,
    NodeWithAnyPorts,
    NodeWithPorts,
    NodeInPorts,
    NodeOutPorts,
    NodeWithDefaultStrings,
    SaySomething,
    CopyPorts,
    Assert,
    PrintToConsole,
    BB_TestNode,
    ComparisonNode,
    ActionWithLockedPort,
    ActionEnum,
    PrintEnum,
    IsHealthOk,
)


def node_types() -> list[NodeType]:
    return [from_behaviour_class(cls, cls.KIND, "tests") for cls in PORT_TEST_NODES]
