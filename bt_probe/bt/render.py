"""Draw a walk tree as a graph (graphviz) or as text, optionally coloured by a run's statuses.

Shapes follow the node kind: controls are boxes with the BT.CPP symbol of their type,
decorators hexagons, actions rounded boxes, conditions ellipses; SubTree instances are drawn
as clusters around their nodes. Each node lists its ports; blackboard keys are notes joined to
the nodes that read (solid into the node) or write (out of the node) them.
"""

from __future__ import annotations

import html
import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import py_trees
from py_trees.behaviour import Behaviour

from bt_probe.bt.ports import blackboard_reference
from bt_probe.bt.tick_statuses import displayed, parents
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic

FORMATS = ("svg", "png", "pdf", "dot", "text")

#: Fill colours by status letter (S success, F failure, R running, - not ticked).
STATUS_COLOURS = {"S": "#9be29b", "F": "#f08c8c", "R": "#ffd966", "-": "#ececec"}
_STATUS_NAMES = {"S": "SUCCESS", "F": "FAILURE", "R": "RUNNING", "-": "not ticked"}

_CONTROL_SYMBOLS = {
    "Sequence": "→",
    "ReactiveSequence": "⇒",
    "SequenceWithMemory": "→*",
    "Fallback": "?",
    "ReactiveFallback": "?⇒",
    "Parallel": "⇉",
}

if TYPE_CHECKING:
    import graphviz


class RenderError(BtProbeError):
    """The picture cannot be made (no `dot` installed, unknown format)."""


def _meta(node: Behaviour) -> tuple[str, str, dict[str, str]]:
    """Type, kind and raw ports of a node: from the loader's bt_meta, else from py_trees."""
    meta = getattr(node, "bt_meta", None)
    if meta is not None:
        return meta.type, meta.kind, dict(meta.ports)
    if isinstance(node, py_trees.composites.Composite):
        kind = "Control"
    elif isinstance(node, py_trees.decorators.Decorator):
        kind = "Decorator"
    else:
        kind = getattr(type(node), "KIND", "Action")
    ports: dict[str, str] = {}
    bindings = getattr(node, "ports", None)
    for name, b in getattr(bindings, "bindings", {}).items():
        ports[name] = f"{{{b.key}}}" if b.key is not None else str(b.literal)
    return type(node).__name__, kind, ports


def _label(
    node: Behaviour, type_: str, kind: str, ports: dict[str, str], status: str | None
) -> str:
    title = html.escape(node.name)
    symbol = _CONTROL_SYMBOLS.get(type_, "")
    head = f"{symbol} {title}" if symbol else title
    rows = [f"<TR><TD><B>{head}</B></TD></TR>"]
    if node.name != type_ and kind != "SubTree":
        rows.append(f'<TR><TD><FONT POINT-SIZE="9">{html.escape(type_)}</FONT></TD></TR>')
    for name, value in ports.items():
        rows.append(
            f'<TR><TD ALIGN="LEFT"><FONT POINT-SIZE="9">{html.escape(name)} = '
            f"{html.escape(value)}</FONT></TD></TR>"
        )
    if status is not None:
        rows.append(f'<TR><TD><FONT POINT-SIZE="8">{_STATUS_NAMES[status]}</FONT></TD></TR>')
    return f'<<TABLE BORDER="0" CELLBORDER="0" CELLSPACING="0">{"".join(rows)}</TABLE>>'


_SHAPES = {
    "Control": {"shape": "box"},
    "Decorator": {"shape": "hexagon"},
    "Action": {"shape": "box", "style": "rounded,filled"},
    "Condition": {"shape": "ellipse"},
    "SubTree": {"shape": "box", "style": "dashed,filled"},
}


def to_graph(
    root: Behaviour,
    statuses: Mapping[Behaviour, str] | None = None,
    title: str = "",
    keys: bool = True,
    ids: dict[int, str] | None = None,
) -> graphviz.Digraph:
    """A graphviz.Digraph of the tree; `statuses` maps nodes to S/F/R/- letters. `ids`, when
    given, receives each behaviour's graphviz node id (by `id(behaviour)`), which is also the
    id of its `<g>` element in SVG output."""
    import graphviz

    graph = graphviz.Digraph(
        "tree",
        graph_attr={"rankdir": "TB", "fontname": "Helvetica", "label": title, "labelloc": "t"},
        node_attr={"fontname": "Helvetica", "fontsize": "11"},
        edge_attr={"arrowsize": "0.6"},
    )
    ids = {} if ids is None else ids
    key_edges: list[tuple[str, str, bool]] = []
    counter = [0]

    def add(node: Behaviour, sub: graphviz.Digraph) -> None:
        counter[0] += 1
        nid = f"n{counter[0]}"
        ids[id(node)] = nid
        type_, kind, ports = _meta(node)
        status = statuses.get(node, "-") if statuses is not None else None
        attrs = dict(_SHAPES.get(kind, {"shape": "box"}))
        style = attrs.pop("style", "")
        attrs["style"] = (
            ",".join(s for s in (style, "filled") if s) if "filled" not in style else style
        )
        attrs["fillcolor"] = (
            STATUS_COLOURS[status]
            if status is not None
            else ("#dde8f7" if kind == "Action" else "#f4f4f4" if kind == "SubTree" else "white")
        )
        sub.node(nid, _label(node, type_, kind, ports, status), id=nid, **attrs)
        for name, value in ports.items():
            key = _reference(value)
            if key is not None:
                direction = _direction(node, name)
                key_edges.append((nid, key, direction != "input"))
        if kind == "SubTree":
            counter[0] += 1
            with sub.subgraph(name=f"cluster_{counter[0]}") as cluster:
                cluster.attr(
                    label=f"SubTree {type_ if node.name == type_ else node.name}",
                    style="rounded,dashed",
                    color="#7a8ca8",
                    fontname="Helvetica",
                )
                for child in node.children:
                    add(child, cluster)
        else:
            for child in node.children:
                add(child, sub)
        for child in node.children:
            sub.edge(nid, ids[id(child)])

    add(root, graph)
    if keys:
        for key in sorted({k for _, k, _ in key_edges}):
            graph.node(
                f"key_{key}",
                f"{{{key}}}",
                shape="note",
                style="filled",
                fillcolor="#fff7d6",
                fontsize="10",
            )
        for nid, key, writes in key_edges:
            tail, head = (nid, f"key_{key}") if writes else (f"key_{key}", nid)
            graph.edge(
                tail, head, style="dashed", color="#b59a2a", arrowsize="0.5", constraint="false"
            )
    return graph


def svg_with_ids(root: Behaviour, title: str = "") -> tuple[str, list[str]]:
    """The tree as SVG, uncoloured, and for each node of `root.iterate()` (ticks.json's order)
    the id of its `<g>` element, for a page that colours the drawing by status itself."""
    import graphviz

    ids: dict[int, str] = {}
    graph = to_graph(root, dict.fromkeys(root.iterate(), "-"), title, keys=False, ids=ids)
    try:
        svg = graph.pipe(format="svg").decode("utf-8")
    except graphviz.ExecutableNotFound:
        raise RenderError("graphviz's 'dot' is not installed (apt-get install graphviz)") from None
    return svg, [ids[id(b)] for b in root.iterate()]


def _reference(value: str) -> str | None:
    try:
        return blackboard_reference(value)
    except BtProbeError:
        return None


def _direction(node: Behaviour, port: str) -> str:
    spec = getattr(type(node), "port_spec", None)
    if spec is not None:
        try:
            return spec(port).direction
        except KeyError:
            pass
    return "input"


def to_text(root: Behaviour, statuses: Mapping[Behaviour, str] | None = None) -> str:
    """A unicode tree, one node a line, with ports and (optionally) statuses."""
    marks = {"S": "✓", "F": "✕", "R": "*", "-": "-"}
    lines: list[str] = []

    def walk(node: Behaviour, prefix: str, last: bool, top: bool) -> None:
        type_, _kind, ports = _meta(node)
        branch = "" if top else ("└── " if last else "├── ")
        label = node.name if node.name == type_ else f"{node.name} ({type_})"
        port_text = " ".join(f"{k}={v}" for k, v in ports.items())
        status = f" [{marks[statuses.get(node, '-')]}]" if statuses is not None else ""
        lines.append(f"{prefix}{branch}{label}{status}" + (f"  {port_text}" if port_text else ""))
        kids = list(node.children)
        for i, child in enumerate(kids):
            walk(
                child,
                prefix + ("" if top else ("    " if last else "│   ")),
                i == len(kids) - 1,
                False,
            )

    walk(root, "", True, True)
    return "\n".join(lines) + "\n"


def render(
    root: Behaviour,
    out: Path | None,
    fmt: str,
    statuses: Mapping[Behaviour, str] | None = None,
    title: str = "",
    keys: bool = True,
) -> str | None:
    """Write the picture to `out` in `fmt` (or return text/dot when out is None)."""
    if fmt not in FORMATS:
        raise RenderError(f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
    if fmt == "text":
        text = to_text(root, statuses)
        if out is None:
            return text
        atomic.write_text(out, text)
        return None
    graph = to_graph(root, statuses, title, keys=keys)
    if fmt == "dot":
        if out is None:
            return graph.source
        atomic.write_text(out, graph.source)
        return None
    import graphviz

    try:
        data = graph.pipe(format=fmt)
    except graphviz.ExecutableNotFound:
        raise RenderError("graphviz's 'dot' is not installed (apt-get install graphviz)") from None
    if out is None:
        raise RenderError(f"{fmt} output needs -o FILE")
    atomic.write_bytes(out, data)
    return None


def run_statuses(root: Behaviour, run_dir: Path, tick: int | None) -> tuple[dict, str]:
    """Node statuses at one tick of a recorded run (`ticks.json`), and a title for it."""
    path = run_dir / "ticks.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        names, rows, period = data["nodes"], data["statuses"], float(data["period_s"])
    except FileNotFoundError:
        raise RenderError(f"{path}: no such file (is {run_dir} a run directory?)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RenderError(f"{path}: not a run's tick record ({exc})") from None
    nodes = list(root.iterate())
    if [n.name for n in nodes] != names:
        raise RenderError(
            f"{path}: recorded with a different tree ({len(names)} nodes, "
            f"this one has {len(nodes)})"
        )
    if not rows:
        raise RenderError(f"{path}: the run recorded no ticks")
    index = len(rows) - 1 if tick is None else tick
    if not 0 <= index < len(rows):
        raise RenderError(f"--tick {tick}: the run has ticks 0 to {len(rows) - 1}")
    ticked = data.get("ticked")
    if isinstance(ticked, list) and len(ticked) == len(rows):
        # as BT.CPP shows them: a child keeps its result until its parent's activation ends
        rows = displayed(rows[: index + 1], ticked[: index + 1], parents(nodes))
    row = rows[index]
    return (
        {node: row[i] for i, node in enumerate(nodes)},
        f"tick {index} (t = {index * period:.2f} s) of {run_dir}",
    )


def render_file(
    tree: str | Path,
    out: Path | None,
    fmt: str,
    status_dir: Path | None = None,
    tick: int | None = None,
    keys: bool = False,
) -> str | None:
    """Load a tree file (or shipped tree) and render it, optionally coloured by a run;
    `keys` adds the blackboard keys as notes (off by default: they crowd a walk tree)."""
    from bt_probe.bt.loader import load_tree

    if fmt not in FORMATS:
        raise RenderError(f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
    if tick is not None and status_dir is None:
        raise RenderError("--tick needs --status RUNDIR")
    loaded = load_tree(tree)
    statuses, title = (None, str(loaded.files[0].name))
    if status_dir is not None:
        statuses, title = run_statuses(loaded.root, status_dir, tick)
    return render(loaded.root, out, fmt, statuses, title, keys=keys)
