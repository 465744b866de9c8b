"""The registry of node types a tree file may use: BT.CPP built-ins, bt_probe's behaviours,
and third-party behaviours found through the `bt_probe.behaviours` entry-point group.

A `NodeType` is everything the XML loader, the validator, the exporter and the Groot2 palette
need to know about a node: its XML tag, its kind, its declared ports, how many children it
takes, and a factory that builds the py_trees behaviour. Every behaviour the loader builds
carries a `NodeMeta` (attribute `bt_meta`) so the tree can be exported, drawn and matched to
its source line later.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import py_trees

from bt_probe.bt.ports import Kind, Port, PortedBehaviour

#: Builds a behaviour from its instance name, its parsed port values (literals already of the
#: port's type, or "{key}" reference strings) and its already-built children.
Factory = Callable[
    [str, Mapping[str, Any], list[py_trees.behaviour.Behaviour]], py_trees.behaviour.Behaviour
]


@dataclass(frozen=True)
class NodeType:
    """One kind of node a tree file can name."""

    name: str
    kind: Kind
    factory: Factory
    ports: tuple[Port, ...] = ()
    min_children: int = 0
    max_children: int | None = 0  # None: any number
    description: str = ""
    origin: str = "builtin"  # builtin | bt_probe | the entry point's distribution name

    def port(self, name: str) -> Port | None:
        for p in self.ports:
            if p.name == name:
                return p
        return None


@dataclass(frozen=True)
class NodeMeta:
    """Where a built behaviour came from: its node type, raw port text, subtree path, source."""

    type: str
    kind: Kind
    ports: dict[str, str] = field(default_factory=dict)
    subtree: tuple[str, ...] = ()
    file: str = ""
    line: int = 0


def from_behaviour_class(cls: type[PortedBehaviour], kind: Kind, origin: str) -> NodeType:
    """A NodeType for a PortedBehaviour subclass: leaves built with their ports as kwargs."""

    def factory(
        name: str, ports: Mapping[str, Any], children: list
    ) -> py_trees.behaviour.Behaviour:
        return cls(name, **dict(ports))

    first_paragraph = (cls.__doc__ or "").strip().split("\n\n")[0]
    return NodeType(
        name=cls.__name__,
        kind=kind,
        factory=factory,
        ports=tuple(cls.PORTS),
        description=" ".join(first_paragraph.split()),
        origin=origin,
    )


class Registry:
    """Node types by XML tag; duplicate names are an error (a plugin may not shadow)."""

    def __init__(self, types: Iterable[NodeType] = ()) -> None:
        self._types: dict[str, NodeType] = {}
        #: Names scripts read as integers (BT.CPP's `registerScriptingEnum`).
        self.enums: dict[str, int] = {}
        for t in types:
            self.add(t)

    def register_enum(self, name: str, value: int) -> None:
        """Let scripts write `name` for `value`; the same name twice must keep its value."""
        if not name.isidentifier():
            raise ValueError(f"enum name {name!r} is not an identifier")
        old = self.enums.setdefault(name, int(value))
        if old != value:
            raise ValueError(
                f"enum {name!r} is registered twice with different values: {old} and {value}"
            )

    def add(self, node_type: NodeType) -> None:
        if node_type.name in self._types:
            old = self._types[node_type.name]
            raise ValueError(
                f"node type {node_type.name!r} from {node_type.origin} is already registered "
                f"by {old.origin}"
            )
        self._types[node_type.name] = node_type

    def get(self, name: str) -> NodeType | None:
        return self._types.get(name)

    def __contains__(self, name: str) -> bool:
        return name in self._types

    def __iter__(self) -> Iterator[NodeType]:
        return iter(sorted(self._types.values(), key=lambda t: (t.kind, t.name)))

    def names(self) -> list[str]:
        return sorted(self._types)
