"""Write trees back as BehaviorTree.CPP v4 XML, and the node palette Groot2 reads.

`export_tree(root)` works from what the loader put on every behaviour (`bt_meta`, and
`bt_local_ports`: the ports as written in their own tree): each SubTree instance becomes a
`<SubTree ID>` with its remapping, and each SubTree ID one `<BehaviorTree>` (written from its
first instance), so load -> export -> load gives the same structure, node types and ports.
Behaviours without `bt_meta` (internal nodes a factory may add) are looked through.

`palette_xml(registry)` is a `<root BTCPP_format="4"><TreeNodesModel>` with every registered
node: kind, and `<input_port name type default>description</input_port>` (output_port,
inout_port) per port, as BT.CPP's `writeTreeNodesModelXML` writes it and Groot2 imports it.
"""

from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

import py_trees

from bt_probe.bt.loader import SubTreeNode, type_name
from bt_probe.bt.ports import REQUIRED
from bt_probe.bt.registry import NodeType, Registry

_INDENT = "  "


def meta_children(node: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """The children of `node` the loader made, looking through internal behaviours."""
    out = []
    for child in node.children:
        if getattr(child, "bt_meta", None) is not None:
            out.append(child)
        else:
            out.extend(meta_children(child))
    return out


def _find_meta(node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    if getattr(node, "bt_meta", None) is not None:
        return node
    found = meta_children(node)
    if len(found) != 1:
        raise ValueError(f"{node.name}: not a tree built by bt_probe.bt.loader (no bt_meta)")
    return found[0]


def _attrs(pairs: list[tuple[str, str]]) -> str:
    return "".join(f" {k}={quoteattr(v)}" for k, v in pairs)


class _Writer:
    def __init__(self) -> None:
        self.pending: list[tuple[str, py_trees.behaviour.Behaviour]] = []
        self.queued: set[str] = set()

    def tree(self, tree_id: str, body: py_trees.behaviour.Behaviour) -> list[str]:
        lines = [f"{_INDENT}<BehaviorTree ID={quoteattr(tree_id)}>"]
        self.node(body, 2, lines)
        lines.append(f"{_INDENT}</BehaviorTree>")
        return lines

    def node(self, node: py_trees.behaviour.Behaviour, depth: int, lines: list[str]) -> None:
        meta = node.bt_meta  # type: ignore[attr-defined]
        pad = _INDENT * depth
        ports = getattr(node, "bt_local_ports", None)
        if ports is None:
            ports = dict(meta.ports)
        if isinstance(node, SubTreeNode) or meta.kind == "SubTree":
            sid = getattr(node, "subtree_id", "") or (meta.subtree[-1] if meta.subtree else "")
            pairs = [("ID", sid)]
            if node.name != sid:
                pairs.append(("name", node.name))
            pairs += list(ports.items())
            if getattr(node, "autoremap", False):
                pairs.append(("_autoremap", "true"))
            lines.append(f"{pad}<SubTree{_attrs(pairs)}/>")
            if sid not in self.queued:
                self.queued.add(sid)
                self.pending.append((sid, _find_meta(node.children[0])))
            return
        pairs = [] if node.name == meta.type else [("name", node.name)]
        pairs += list(ports.items())
        children = meta_children(node)
        if not children:
            lines.append(f"{pad}<{meta.type}{_attrs(pairs)}/>")
            return
        lines.append(f"{pad}<{meta.type}{_attrs(pairs)}>")
        for child in children:
            self.node(child, depth + 1, lines)
        lines.append(f"{pad}</{meta.type}>")


def export_tree(root: py_trees.behaviour.Behaviour, main_id: str | None = None) -> str:
    """BT.CPP v4 XML for a tree built by the loader (main tree first, then each SubTree)."""
    main = main_id or getattr(root, "bt_tree_id", None) or "MainTree"
    writer = _Writer()
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<root BTCPP_format="4" main_tree_to_execute={quoteattr(main)}>',
    ]
    writer.queued.add(main)
    lines += writer.tree(main, _find_meta(root))
    while writer.pending:
        sid, body = writer.pending.pop(0)
        lines += writer.tree(sid, body)
    lines.append("</root>")
    return "\n".join(lines) + "\n"


def _comment(text: str) -> str:
    text = " ".join(text.split()).replace("--", "- -")
    return text.rstrip("-")


def palette_xml(registry: Registry) -> str:
    """A Groot2 palette: `<root BTCPP_format="4"><TreeNodesModel>` with every registered node."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<root BTCPP_format="4">',
        f"{_INDENT}<TreeNodesModel>",
    ]
    for nt in sorted(registry, key=lambda t: (t.kind, t.name)):
        if nt.description:
            lines.append(f"{_INDENT * 2}<!-- {nt.name}: {_comment(nt.description)} -->")
        lines += model_lines(nt, 2)
    lines += [f"{_INDENT}</TreeNodesModel>", "</root>"]
    return "\n".join(lines) + "\n"


def model_lines(nt: NodeType, depth: int) -> list[str]:
    """One node's TreeNodesModel entry, `<Kind ID>` with a `<direction_port>` per port, as
    BT.CPP's addNodeModelToXML writes it (palettes, and the .btlog's tree)."""
    pad = _INDENT * depth
    head = f"{pad}<{nt.kind} ID={quoteattr(nt.name)}"
    if not nt.ports:
        return [head + "/>"]
    lines = [head + ">"]
    for p in nt.ports:
        pairs = [("name", p.name), ("type", type_name(p.type))]
        if p.default is not REQUIRED:
            d = p.default
            pairs.append(("default", ("true" if d else "false") if isinstance(d, bool) else str(d)))
        tag = f"{p.direction}_port"
        desc = " ".join(p.description.split())
        if p.choices:
            desc += (
                (" " if desc else "")
                + "(one of: "
                + ", ".join(str(c) or '""' for c in p.choices)
                + ")"
            )
        lines.append(f"{pad}{_INDENT}<{tag}{_attrs(pairs)}>{escape(desc)}</{tag}>")
    lines.append(f"{pad}</{nt.kind}>")
    return lines
