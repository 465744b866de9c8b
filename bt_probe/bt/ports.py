"""Typed behaviour ports in the style of BehaviorTree.CPP's `providedPorts`.

A behaviour class declares its ports once (`PORTS`), next to its code. A port value is either
a literal (checked against the port's type and allowed values when the tree is built) or a
blackboard reference written `{key}`. The same declarations validate XML at load time and
generate the Groot2 palette, so a mistake is found before the first tick.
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

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def parse_literal(self, text: Any) -> Any:
        """Convert a literal (XML attribute text or a Python value) to the port's type."""
        value = _convert(text, self.type, self.name)
        if self.choices and value not in self.choices:
            allowed = ", ".join(map(str, self.choices))
            raise PortError(f"port '{self.name}': {value!r} is not one of {allowed}")
        if self.minimum is not None and value < self.minimum:
            raise PortError(f"port '{self.name}': {value!r} is below the minimum {self.minimum}")
        return value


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
        try:
            value = kind(text)
        except (TypeError, ValueError):
            raise PortError(f"port '{name}': expected {_article(kind)}, got {text!r}") from None
        return value
    if kind is str:
        return str(text)
    if isinstance(text, kind):
        return text
    raise PortError(f"port '{name}': cannot give a literal of type {kind.__name__}")


def _article(kind: type) -> str:
    return {int: "an integer", float: "a number"}.get(kind, f"a {kind.__name__}")


@dataclass
class _Binding:
    port: Port
    key: str | None = None
    literal: Any = None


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
        if name not in given:
            if port.required:
                raise PortError(f"{cls.__name__}: missing required port '{name}'")
            if port.direction != "input":
                out.bindings[name] = _Binding(port, key=None)
                continue
            out.bindings[name] = _Binding(port, literal=port.default)
            continue
        value = given[name]
        try:
            key = blackboard_reference(value)
        except PortError as exc:
            raise PortError(f"{cls.__name__}: port '{name}': {exc}") from None
        if key is not None:
            out.bindings[name] = _Binding(port, key=key)
        elif port.direction != "input":
            raise PortError(f"{cls.__name__}: output port '{name}' needs a {{key}}, got {value!r}")
        else:
            out.bindings[name] = _Binding(port, literal=port.parse_literal(value))
    return out
