"""The registry tree files are checked against: BT.CPP built-ins plus every behaviour plugin.

Plugins are found through the entry-point group `bt_probe.behaviours`. An entry point may load
to a callable returning NodeTypes (like `bt_probe.behaviours:node_types`) or to a
`PortedBehaviour` subclass (its kind taken from its `KIND`). A plugin that fails to import,
returns something else, or names a node that is already registered is a one-line error that
names the entry point.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from importlib import metadata

from bt_probe.bt.ports import PortedBehaviour
from bt_probe.bt.registry import NodeType, Registry, from_behaviour_class
from bt_probe.errors import BtProbeError, import_failure

GROUP = "bt_probe.behaviours"

#: Tags with a meaning of their own in a tree file; no node type may take them.
RESERVED_TAGS = frozenset(
    {
        "root",
        "BehaviorTree",
        "SubTree",
        "include",
        "TreeNodesModel",
        "Action",
        "Condition",
        "Control",
        "Decorator",
    }
)


class RegistryError(BtProbeError):
    """A behaviour plugin cannot be loaded or clashes with a registered node."""


def _describe(ep: metadata.EntryPoint) -> str:
    return f"behaviour plugin '{ep.name} = {ep.value}' (entry point group {GROUP})"


def _origin(ep: metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return getattr(dist, "name", None) or ep.name


def _types_from(ep: metadata.EntryPoint) -> list[NodeType]:
    try:
        obj = ep.load()
    except Exception as e:
        raise RegistryError(import_failure(_describe(ep), e)) from None
    if isinstance(obj, type):
        if issubclass(obj, PortedBehaviour):
            return [from_behaviour_class(obj, obj.KIND, _origin(ep))]
        raise RegistryError(f"{_describe(ep)} is a class but not a PortedBehaviour subclass")
    if not callable(obj):
        raise RegistryError(f"{_describe(ep)} is neither a PortedBehaviour nor a callable")
    try:
        result = obj()
        types = list(result)
    except Exception as e:
        raise RegistryError(f"{_describe(ep)} raised {type(e).__name__}: {e}") from None
    for t in types:
        if not isinstance(t, NodeType):
            raise RegistryError(f"{_describe(ep)} returned {t!r}, not a NodeType")
    return types


def _add(registry: Registry, node_type: NodeType, source: str) -> None:
    if node_type.name in RESERVED_TAGS:
        raise RegistryError(f"{source}: node type name '{node_type.name}' is reserved")
    existing = registry.get(node_type.name)
    if existing is not None:
        raise RegistryError(
            f"{source}: node type '{node_type.name}' is already registered by {existing.origin}"
        )
    registry.add(node_type)


def build_registry(
    builtins: Iterable[NodeType], entry_points: Iterable[metadata.EntryPoint]
) -> Registry:
    """A registry of `builtins` plus the node types of each entry point, in order."""
    registry = Registry()
    for t in builtins:
        _add(registry, t, "BT.CPP built-ins")
    for ep in entry_points:
        for t in _types_from(ep):
            _add(registry, t, _describe(ep))
    return registry


def plugin_entry_points() -> list[metadata.EntryPoint]:
    """The installed entry points of the `bt_probe.behaviours` group, sorted by name."""
    return sorted(metadata.entry_points(group=GROUP), key=lambda ep: (ep.name, ep.value))


def builtin_types() -> list[NodeType]:
    """The BT.CPP built-in nodes (Sequence, Fallback, Inverter, ...) from bt_probe.bt.builtins."""
    from bt_probe.bt import builtins as bt_nodes

    return list(bt_nodes.builtin_types())


@functools.cache
def default_registry() -> Registry:
    """Built-ins + every `bt_probe.behaviours` plugin, built once per process."""
    return build_registry(builtin_types(), plugin_entry_points())
