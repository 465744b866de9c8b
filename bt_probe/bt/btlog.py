"""Groot2 replay files: a run's tree and node transitions in BT.CPP 4's FileLogger2 format.

The layout, as BT.CPP's src/loggers/bt_file_logger_v2.cpp writes it (all little-endian):

- the 18 bytes ``BTCPP4-FileLogger2``, then the protocol byte 1;
- the tree XML's length (int32), then the XML: `<root BTCPP_format="4">`, one
  `<BehaviorTree ID _fullpath>` per SubTree instance (the main tree first, `_fullpath=""`),
  every node with its `_uid`, SubTree nodes as leaves with their `_fullpath`, then a
  `<TreeNodesModel>` of every node type used;
- the first timestamp (int64, µs since the Unix epoch);
- then one 9-byte record per transition: the time since the first timestamp (µs, the low 6
  bytes of a uint64), the node's uid (uint16) and its new status (uint8: IDLE 0, RUNNING 1,
  SUCCESS 2, FAILURE 3, SKIPPED 4).

Uids are numbered from 1 in the order BT.CPP's XML parser creates nodes: depth first, a
SubTree's nodes right after the SubTree node itself.

What per-tick statuses cannot give (docs/seeing-a-walk.md): the runner keeps each node's
status and whether it was ticked, once per tick, so every transition carries its tick's
time, a leaf that finished in the tick it started shows only its result, and the order inside
a tick is replayed from which nodes were ticked (`bt.tick_statuses.BtcppStatuses`) rather
than observed. BT.CPP's resets to IDLE when a parent finishes are added the same way.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import py_trees

from bt_probe.bt import tick_statuses
from bt_probe.bt.exporter import meta_children as _meta_nodes
from bt_probe.bt.exporter import model_lines
from bt_probe.bt.loader import SubTreeNode
from bt_probe.bt.registry import Registry

MAGIC = b"BTCPP4-FileLogger2"
PROTOCOL = 1
IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED = 0, 1, 2, 3, 4
#: ticks.json's letters as BT.CPP statuses (py_trees' INVALID, "not ticked", is IDLE).
STATUS_OF_LETTER = {"-": IDLE, "R": RUNNING, "S": SUCCESS, "F": FAILURE}
_MAX_OFFSET_US = (1 << 48) - 1


@dataclass
class LogNode:
    """A node as the log numbers it: uid, its py_trees behaviour, its logged parent."""

    uid: int
    behaviour: py_trees.behaviour.Behaviour
    parent: LogNode | None
    children: list[LogNode] = field(default_factory=list)


@dataclass
class _Instance:
    """One SubTree instance (or the main tree): its ID, `_fullpath`, and body's root node."""

    tree_id: str
    path: str
    body: LogNode | None = None


class TreeLog:
    """The loaded tree numbered as BT.CPP numbers it, and its `.btlog` XML."""

    def __init__(self, root: py_trees.behaviour.Behaviour, registry: Registry) -> None:
        self.registry = registry
        self.nodes: list[LogNode] = []  # in uid order
        self.instances: list[_Instance] = []
        self._subtree_paths: dict[int, str] = {}
        self._node_paths: dict[int, str] = {}
        main = _Instance(getattr(root, "bt_tree_id", None) or "MainTree", "")
        self.instances.append(main)
        bodies = [root] if getattr(root, "bt_meta", None) is not None else _meta_nodes(root)
        if len(bodies) != 1:
            raise ValueError(f"{root.name}: not a tree built by bt_probe.bt.loader")
        main.body = self._number(bodies[0], None, main)

    def _number(
        self, b: py_trees.behaviour.Behaviour, parent: LogNode | None, where: _Instance
    ) -> LogNode:
        node = LogNode(len(self.nodes) + 1, b, parent)
        self.nodes.append(node)
        if parent is not None:
            parent.children.append(node)
        prefix = f"{where.path}/" if where.path else ""
        if isinstance(b, SubTreeNode):
            self._node_paths[node.uid] = prefix + (b.name if b.name != b.subtree_id else "SubTree")
            label = b.name if b.name != b.subtree_id else f"{b.subtree_id}::{node.uid}"
            inner = _Instance(b.subtree_id, prefix + label)
            self._subtree_paths[node.uid] = inner.path
            self.instances.append(inner)
            (body,) = _meta_nodes(b)
            inner.body = self._number(body, node, inner)
        else:
            self._node_paths[node.uid] = prefix + b.name
            for child in _meta_nodes(b):
                self._number(child, node, where)
        return node

    def xml(self) -> str:
        """The tree as FileLogger2 writes it (WriteTreeToXML with metadata and models)."""
        lines = ['<root BTCPP_format="4">']
        for inst in self.instances:
            lines.append(
                f"  <BehaviorTree ID={quoteattr(inst.tree_id)} _fullpath={quoteattr(inst.path)}>"
            )
            assert inst.body is not None
            self._xml_node(inst.body, 2, lines)
            lines.append("  </BehaviorTree>")
        lines.append("  <TreeNodesModel>")
        used = sorted({n.behaviour.bt_meta.type for n in self.nodes})  # type: ignore[attr-defined]
        for name in used:
            nt = self.registry.get(name)
            if nt is not None:
                lines += model_lines(nt, 2)
        lines += ["  </TreeNodesModel>", "</root>"]
        return "\n".join(lines) + "\n"

    def _xml_node(self, node: LogNode, depth: int, lines: list[str]) -> None:
        b = node.behaviour
        pad = "  " * depth
        ports = dict(getattr(b, "bt_local_ports", None) or b.bt_meta.ports)  # type: ignore[attr-defined]
        if isinstance(b, SubTreeNode):
            attrs = [("ID", b.subtree_id), ("_fullpath", self._node_paths[node.uid])]
            attrs += [("_uid", str(node.uid)), *ports.items()]
            lines.append(f"{pad}<SubTree{_attrs(attrs)}/>")
            return
        meta = b.bt_meta  # type: ignore[attr-defined]
        attrs = [("name", b.name), ("_uid", str(node.uid)), *ports.items()]
        if not node.children:
            lines.append(f"{pad}<{meta.type}{_attrs(attrs)}/>")
            return
        lines.append(f"{pad}<{meta.type}{_attrs(attrs)}>")
        for child in node.children:
            self._xml_node(child, depth + 1, lines)
        lines.append(f"{pad}</{meta.type}>")

    def transitions(
        self, order: Sequence[py_trees.behaviour.Behaviour], statuses: Sequence[str],
        ticked: Sequence[str], times_us: Sequence[int],
    ) -> list[tuple[int, int, int]]:  # fmt: skip
        """(µs, uid, status) for the per-tick `statuses` and `ticked` rows (ticks.json's, one
        letter per behaviour of `order`), as BT.CPP would log them
        (`tick_statuses.transitions`). Behaviours the loader did not make (none in bt_probe's
        own trees) are looked through."""
        uid_of = {id(n.behaviour): n.uid for n in self.nodes}
        parent = tick_statuses.parents(order)
        controls = [bool(b.children) for b in order]
        out: list[tuple[int, int, int]] = []
        per_tick = tick_statuses.transitions(statuses, ticked, parent, controls)
        for t, changes in zip(times_us, per_tick, strict=True):
            for i, letter in changes:
                uid = uid_of.get(id(order[i]))
                if uid is not None:
                    out.append((t, uid, STATUS_OF_LETTER[letter]))
        return out


def _attrs(pairs: Sequence[tuple[str, str]]) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in pairs)


def btlog_bytes(xml: str, start_unix_us: int, transitions: Sequence[tuple[int, int, int]]) -> bytes:
    """The file: header, protocol, XML, first timestamp, 9-byte transition records."""
    body = xml.encode("utf-8")
    parts = [MAGIC, bytes([PROTOCOL]), struct.pack("<i", len(body)), body]
    parts.append(struct.pack("<q", start_unix_us))
    for t, uid, status in transitions:
        if not 0 <= t <= _MAX_OFFSET_US:
            raise ValueError(f"transition at {t} µs: outside the 6-byte offset")
        parts.append(struct.pack("<Q", t)[:6] + struct.pack("<HB", uid, status))
    return b"".join(parts)


def write_btlog(
    path: Path,
    root: py_trees.behaviour.Behaviour,
    registry: Registry,
    ticks: dict,
    times_s: Sequence[float] | None = None,
    start_unix_us: int = 0,
) -> int:
    """Write `path` (.btlog) for a run: its tree `root` (as loaded again from the run's tree
    file) and its ticks.json `ticks`; `times_s` are the ticks' backend times (series.npz
    `t`; else tick k is at k periods), offsets from `start_unix_us`, the log's first
    timestamp. Returns the number of transitions."""
    from bt_probe.files import atomic

    order = list(root.iterate())
    names = [b.name for b in order]
    if names != list(ticks["nodes"]):
        raise ValueError("the tree file no longer matches the run's ticks.json (edited since?)")
    statuses = ticks["statuses"]
    ticked = ticks.get("ticked")
    if ticked is None:
        raise ValueError("recorded before runs kept which nodes each tick ticked; walk it again")
    if times_s is None:
        times_s = [k * float(ticks["period_s"]) for k in range(len(statuses))]
    t0 = times_s[0] if len(times_s) else 0.0
    times_us = [round(1e6 * (t - t0)) for t in times_s]
    log = TreeLog(root, registry)
    transitions = log.transitions(order, statuses, ticked, times_us)
    data = btlog_bytes(log.xml(), start_unix_us, transitions)
    atomic.write_bytes(path, data)
    return len(transitions)
