"""Typed behaviour ports in the style of BehaviorTree.CPP's `providedPorts`.

A behaviour class declares its ports once (`PORTS`), next to its code. A port value is either
a literal (checked against the port's type and allowed values when the tree is built) or a
blackboard reference written `{key}` (`{=}`: the entry named like the port). The same
declarations validate XML at load time and generate the Groot2 palette, so a mistake is found
before the first tick.

Types follow BT.CPP's rules. A port of type `AnyTypeAllowed` (BT.CPP's `InputPort<>()`) is
untyped: its entry takes its type from the first value written. A port of type `AnyValue`
(BT.CPP's `BT::Any`) makes an entry that takes any value, always. Any other type locks the
entry: once an entry has a type (from a typed port on it, or from its first non-string write),
writing a value of another type is an error naming the key and both types, unless the value
converts as BT.CPP's `Blackboard::set` converts it (a string parsed to the entry's type, a
number that fits the entry's numeric type exactly). `check_entry_write` is that rule;
`PortedBehaviour.set_port` applies it, at the cost of one type comparison when the value
already has the entry's type.

Port names follow BT.CPP's `IsAllowedPortName`: an ASCII letter first, none of the characters
its `findForbiddenChar` refuses, and not a reserved attribute (`name`, `ID`, `_autoremap`, the
pre/post-condition names).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import py_trees
from py_trees.common import Access

from bt_probe.errors import BtProbeError

Direction = Literal["input", "output", "inout"]
#: A BehaviorTree.CPP node kind.
Kind = Literal["Action", "Condition", "Control", "Decorator", "SubTree"]
_REF = re.compile(r"^\{([A-Za-z_][A-Za-z0-9_]*)\}$")
_ROOT_REF = re.compile(r"^\{@([A-Za-z_][A-Za-z0-9_]*)\}$")
#: `{=}` (BT.CPP `getRemappedKey`): the entry with the port's own name.
SAME_NAME = "{=}"
#: Characters BT.CPP's `findForbiddenChar` refuses in model names and port names (besides
#: control characters).
FORBIDDEN_NAME_CHARS = " \t\n\r<>&\"'/\\:*?|."
#: BT.CPP's pre-conditions, in its order of evaluation, and its post-conditions
#: (`bt_probe.bt.conditions` runs them; the loader reads them from any element).
PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")
POST_CONDITIONS = ("_onSuccess", "_onFailure", "_onHalted", "_post")
#: Attribute names BT.CPP reserves (`IsReservedAttribute`): never a port.
RESERVED_ATTRIBUTES = frozenset({"name", "ID", "_autoremap", *PRE_CONDITIONS, *POST_CONDITIONS})


class AnyTypeAllowed:
    """The type of an untyped port (BT.CPP's `InputPort<>()`): it accepts an entry of any type,
    and the entry it makes takes its type from its first (non-string) write."""


class AnyValue:
    """The type of a `BT::Any` port: its entry takes values of any type, at every write."""


#: Port types that do not lock an entry's type.
UNTYPED = (AnyTypeAllowed, AnyValue)

#: How BT.CPP / Groot2 name the port types bt_probe uses, and what else means the same type.
TYPE_NAMES: dict[type, tuple[str, ...]] = {
    str: (
        "std::string",
        "string",
        "str",
        "std::basic_string<char>",
        "std::__cxx11::basic_string<char, std::char_traits<char>, std::allocator<char> >",
    ),
    int: (
        "int",
        "int32_t",
        "int64_t",
        "std::int32_t",
        "std::int64_t",
        "long",
        "long long",
        "unsigned",
        "unsigned int",
        "unsigned long",
        "uint32_t",
        "uint64_t",
        "size_t",
        "short",
    ),
    float: ("double", "float"),
    bool: ("bool",),
    AnyTypeAllowed: ("BT::AnyTypeAllowed", "AnyTypeAllowed"),
    AnyValue: ("BT::Any",),
}


def type_name(kind: type) -> str:
    """The BT.CPP name of a port type (`std::string`, `int`, `double`, `bool`, or the class's)."""
    names = TYPE_NAMES.get(kind)
    return names[0] if names else kind.__name__


def name_problem(name: str) -> str | None:
    """Why BT.CPP's `findForbiddenChar` refuses `name` (None: it does not)."""
    for c in name:
        if ord(c) < 32 or ord(c) == 127:
            return f"contains a control character (ASCII {ord(c)})"
        if c in FORBIDDEN_NAME_CHARS:
            shown = {" ": "a space", "\t": "a tab", "\n": "a newline", "\r": "a carriage return"}
            return f"contains {shown.get(c, repr(c))}"
    return None


def port_name_problem(name: str) -> str | None:
    """Why BT.CPP refuses `name` as a port name (`IsAllowedPortName`), or None."""
    if not name:
        return "is empty"
    if name in RESERVED_ATTRIBUTES:
        return "is a reserved attribute name"
    if not (name[0].isascii() and name[0].isalpha()):
        return "must start with a letter (A-Z, a-z)"
    return name_problem(name)


ALLOWED_PORT_NAMES = (
    "a port name starts with a letter and holds no space and none of < > & \" ' / \\ : * ? | ."
)


class PortError(BtProbeError):
    """A port value is missing, undeclared, ill-typed or not among the allowed values."""


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Port:
    """One declared port: its name, direction, value type, default, allowed values and help."""

    name: str
    direction: Direction = "input"
    type: type = str
    default: Any = REQUIRED
    description: str = ""
    choices: tuple[Any, ...] = ()
    minimum: float | None = None

    def __post_init__(self) -> None:
        problem = port_name_problem(self.name)
        if problem:
            raise PortError(f"port name {self.name!r} {problem} ({ALLOWED_PORT_NAMES})")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def typed(self) -> bool:
        """Whether the port locks its entry's type (not AnyTypeAllowed, not BT::Any)."""
        return self.type not in UNTYPED

    def default_reference(self) -> str | None:
        """The key of a default written as a blackboard reference (`{key}`, or `{=}`: the
        port's own name), as BT.CPP reads such a default; None for a literal default."""
        if not isinstance(self.default, str):
            return None
        text = self.default.strip()
        if text == SAME_NAME:
            return self.name
        m = _REF.match(text)
        return m.group(1) if m else None

    def parse_literal(self, text: Any) -> Any:
        """Convert a literal (XML attribute text or a Python value) to the port's type."""
        value = _convert(text, self.type, self.name)
        if self.choices and value not in self.choices:
            allowed = ", ".join(map(str, self.choices))
            raise PortError(f"port '{self.name}': {value!r} is not one of {allowed}")
        if self.minimum is not None and value < self.minimum:
            raise PortError(f"port '{self.name}': {value!r} is below the minimum {self.minimum}")
        return value


def root_reference(value: Any) -> str | None:
    """The key of a `{@key}` reference (the main tree's entry, whatever the SubTree), or None."""
    if isinstance(value, str):
        m = _ROOT_REF.match(value.strip())
        if m:
            return m.group(1)
    return None


def blackboard_reference(value: Any) -> str | None:
    """The key of a `{key}` reference, or None for a literal."""
    if isinstance(value, str):
        m = _REF.match(value.strip())
        if m:
            return m.group(1)
        if value.strip().startswith("{") or value.strip().endswith("}"):
            raise PortError(f"malformed blackboard reference {value!r} (expected '{{key}}')")
    return None


def _convert(text: Any, kind: type, name: str) -> Any:
    if kind is bool:
        if isinstance(text, bool):
            return text
        if isinstance(text, str) and text.lower() in ("true", "false", "1", "0"):
            return text.lower() in ("true", "1")
        raise PortError(f"port '{name}': expected true or false, got {text!r}")
    if kind in (int, float):
        if isinstance(text, bool):
            raise PortError(f"port '{name}': expected {_article(kind)}, got {text!r}")
        if kind is int and isinstance(text, float) and not text.is_integer():
            # BT.CPP's Any::cast refuses to truncate a double to an integer
            raise PortError(f"port '{name}': expected an integer, got {text!r}")
        try:
            value = kind(text)
        except (TypeError, ValueError):
            raise PortError(f"port '{name}': expected {_article(kind)}, got {text!r}") from None
        return value
    if kind is str or kind in UNTYPED:
        return str(text) if kind is str else text
    if isinstance(text, kind):
        return text
    raise PortError(f"port '{name}': cannot give a literal of type {kind.__name__}")


def _article(kind: type) -> str:
    return {int: "an integer", float: "a number"}.get(kind, f"a {kind.__name__}")


_MISSING = object()
_EXACT_FLOAT = 2**53


def _numeric_cast(kind: type, value: Any) -> Any:
    """`value` as the numeric `kind` when BT.CPP's `isCastingSafe` allows it, else _MISSING."""
    if kind is int and isinstance(value, float | int) and not isinstance(value, bool):
        if isinstance(value, float) and not value.is_integer():
            return _MISSING
        return int(value)
    if kind is int and isinstance(value, bool):
        return int(value)
    if kind is float and isinstance(value, int | bool):
        return float(value) if abs(value) <= _EXACT_FLOAT else _MISSING
    return _MISSING


def check_entry_write(key: str, value: Any, declared: type | None = None) -> Any:
    """The value to write into blackboard entry `key`, under BT.CPP's type lock; PortError if
    the entry's type refuses it.

    The entry's type is `declared` (the type of the typed port the tree declared it with), else
    that of the value it holds (a string held does not lock: BT.CPP makes a string-created
    entry untyped). A value of that type is written as it is; a string is parsed to it; a
    number is cast to it when exact (BT.CPP's `isCastingSafe`); anything else is refused.
    """
    if declared is AnyValue:
        return value
    if declared is None or declared is AnyTypeAllowed:
        storage = py_trees.blackboard.Blackboard.storage
        old = storage.get(key if key.startswith("/") else "/" + key, _MISSING)
        if old is _MISSING or old is None or isinstance(old, str):
            return value
        declared = type(old)
    if type(value) is declared or (
        declared not in (int, float, bool) and isinstance(value, declared)
    ):
        return value
    if isinstance(value, str) and declared in TYPE_NAMES:
        try:
            return _convert(value, declared, key.lstrip("/"))
        except PortError:
            pass
    cast = _numeric_cast(declared, value)
    if cast is not _MISSING:
        return cast
    raise PortError(
        f"blackboard entry '{key.lstrip('/')}' has type {type_name(declared)}; it cannot take "
        f"{value!r} of type {type_name(type(value))} (as in BT.CPP, once an entry has a type, "
        "a value of another type may not be written to it)"
    )


@dataclass
class _Binding:
    port: Port
    key: str | None = None
    literal: Any = None
    #: The type the tree declared this binding's entry with (the loader sets it: the type of
    #: the first port on the entry); None: untyped, the entry's first write decides.
    entry_type: type | None = None


@dataclass
class PortBindings:
    """The resolved ports of one behaviour instance: literals or blackboard keys."""

    bindings: dict[str, _Binding] = field(default_factory=dict)

    def keys(self) -> dict[str, str]:
        return {n: b.key for n, b in self.bindings.items() if b.key is not None}


class PortedBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour whose constructor takes its declared ports as keyword arguments.

    Subclasses set `PORTS` and read values with `self.port("name")`, write outputs with
    `self.set_port("name", value)`. `__init__` stays light: a tree renders without a robot.
    """

    PORTS: ClassVar[tuple[Port, ...]] = ()
    #: The BT.CPP node kind this behaviour is: "Action" or "Condition".
    KIND: ClassVar[Kind] = "Action"
    #: Shared blackboard keys (from bt_probe.walk.blackboard_schema) this class reads / writes.
    READS: ClassVar[tuple[str, ...]] = ()
    WRITES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name=name or type(self).__name__)
        #: The robot handle `setup(robot=...)` gave (None until then; behaviours that need it
        #: take it with `need_robot`).
        self.robot: Any = None
        self.ports = bind_ports(type(self), ports)
        self.blackboard = self.attach_blackboard_client(name=self.name)
        for key in self.READS:
            self.blackboard.register_key(key=key, access=Access.READ)
        for key in self.WRITES:
            self.blackboard.register_key(key=key, access=Access.WRITE)
        for binding in self.ports.bindings.values():
            if binding.key is None:
                continue
            access = Access.READ if binding.port.direction == "input" else Access.WRITE
            self.blackboard.register_key(key=binding.key, access=access)

    def setup(self, **kwargs: Any) -> None:
        """Take the robot handle if one is given (behaviours that need it call `need_robot`)."""
        self.robot = kwargs.get("robot")

    def need_robot(self, kwargs: Mapping[str, Any]) -> Any:
        """The `robot=` setup argument, or a clear error naming this behaviour."""
        robot = kwargs.get("robot")
        if robot is None:
            raise KeyError(f"{self.name}: setup() needs robot=")
        return robot

    @classmethod
    def port_spec(cls, name: str) -> Port:
        for p in cls.PORTS:
            if p.name == name:
                return p
        raise KeyError(name)

    def port(self, name: str) -> Any:
        """The current value of an input port: its literal, or the blackboard value now."""
        b = self.ports.bindings[name]
        if b.key is None:
            return b.literal
        value = self.blackboard.get(b.key)
        wrong_type = b.port.type in (int, float, bool, str) and not isinstance(value, b.port.type)
        if wrong_type or (b.port.choices and value not in b.port.choices):
            value = b.port.parse_literal(value)
        return value

    def set_port(self, name: str, value: Any) -> None:
        """Write an output port to its blackboard key (a no-op for an unbound output)."""
        b = self.ports.bindings[name]
        if b.key is not None:
            if type(value) is not b.entry_type:  # the common case costs this one comparison
                value = check_entry_write(b.key, value, b.entry_type)
            self.blackboard.set(b.key, value, overwrite=True)


def bind_ports(cls: type[PortedBehaviour], given: Mapping[str, Any]) -> PortBindings:
    """Check `given` against the declared ports of `cls` and resolve literals and references."""
    declared = {p.name: p for p in cls.PORTS}
    unknown = sorted(set(given) - set(declared))
    if unknown:
        known = ", ".join(declared) or "none"
        raise PortError(f"{cls.__name__}: undeclared port '{unknown[0]}' (ports: {known})")
    out = PortBindings()
    for name, port in declared.items():
        own = port.type if port.typed else None
        if name not in given and port.default_reference() is not None:
            out.bindings[name] = _Binding(port, key=port.default_reference(), entry_type=own)
            continue
        if name not in given:
            if port.required:
                raise PortError(f"{cls.__name__}: missing required port '{name}'")
            if port.direction != "input":
                out.bindings[name] = _Binding(port, key=None)
                continue
            out.bindings[name] = _Binding(port, literal=port.default)
            continue
        value = given[name]
        if isinstance(value, str) and value.strip() == SAME_NAME:
            value = "{" + name + "}"
        try:
            key = blackboard_reference(value)
        except PortError as exc:
            raise PortError(f"{cls.__name__}: port '{name}': {exc}") from None
        if key is not None:
            out.bindings[name] = _Binding(port, key=key, entry_type=own)
        elif port.direction != "input":
            raise PortError(f"{cls.__name__}: output port '{name}' needs a {{key}}, got {value!r}")
        else:
            out.bindings[name] = _Binding(port, literal=port.parse_literal(value))
    return out
