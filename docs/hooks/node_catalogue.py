"""mkdocs hook: the behaviour catalogue page, written from the node registry at build time.

The page (`reference/nodes.md`, never a file in docs/) lists every node of
`bt_probe.bt.plugins.default_registry()`, the registry `bt-probe nodes` prints as Groot2's
palette, so the two agree by construction: same nodes, same ports, same descriptions. Nodes
are grouped by where they come from (bt_probe's walking behaviours, BehaviorTree.CPP's
built-ins, any other installed plugin) and then by kind.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import Any

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files

PAGE = "reference/nodes.md"
KIND_ORDER = ("Control", "Decorator", "Action", "Condition", "SubTree")
KIND_TEXT = {
    "Control": ("Controls", "Nodes with children, ticked in an order of their own."),
    "Decorator": (
        "Decorators",
        "Nodes with one child, whose status they change or whose ticks they gate.",
    ),
    "Action": ("Actions", "Leaves that do something, over one tick or many."),
    "Condition": ("Conditions", "Leaves that check something, in one tick."),
    "SubTree": ("Subtrees", ""),
}
ORIGIN_TEXT = {
    "bt_probe": "bt_probe's walking behaviours",
    "builtin": "BehaviorTree.CPP built-ins",
}
# Characters Markdown (and the attr_list extension) would read as syntax in plain text.
_SPECIAL = re.compile(r"([\\`*_{}\[\]<>|#])")
_CODE_SPAN = re.compile(r"(`[^`]*`)")


def on_files(files: Files, *, config: MkDocsConfig) -> Files:
    page = File.generated(config, PAGE, content=catalogue_markdown())
    page.edit_uri = None  # generated: there is no file in docs/ to edit
    files.append(page)
    return files


def catalogue_markdown() -> str:
    """The catalogue page as Markdown, from the registry `bt-probe nodes` prints."""
    from bt_probe.bt.plugins import default_registry

    types = list(default_registry())
    by_origin: dict[str, list[Any]] = defaultdict(list)
    for t in types:
        by_origin[t.origin].append(t)
    origins = sorted(by_origin, key=_origin_rank)
    kinds = [k for k in KIND_ORDER if any(t.kind == k for t in types)]

    out = [
        "# Behaviour catalogue",
        "",
        f"This page lists **{len(types)} nodes**: every node a tree file may use, the same "
        "registry that `bt-probe nodes` prints as Groot2's palette "
        "(`bt_probe.bt.plugins.default_registry()`: BehaviorTree.CPP's built-ins plus every "
        "`bt_probe.behaviours` plugin installed). It is written from that registry each time "
        "the site is built, so it cannot drift from the code: the ports, types, defaults and "
        "descriptions below are the ones the XML loader checks a tree against.",
        "",
        "A port's direction is as BT.CPP names it (`input`, `output`, `inout`), its type is "
        "the BT.CPP type name Groot2 shows, and a port with no default must be given in the "
        "tree. How tree files use these nodes: [Tree files](../xml-trees.md).",
        "",
        "| | " + " | ".join(kinds) + " | all |",
        "|---|" + "---:|" * (len(kinds) + 1),
    ]
    for origin in origins:
        counts = [sum(t.kind == k for t in by_origin[origin]) for k in kinds]
        out.append(
            f"| {_origin_title(origin)} | "
            + " | ".join(str(c) for c in counts)
            + f" | {len(by_origin[origin])} |"
        )
    totals = [sum(t.kind == k for t in types) for k in kinds]
    out += ["| all | " + " | ".join(map(str, totals)) + f" | {len(types)} |", ""]

    for origin in origins:
        out += [f"## {_origin_title(origin)}", ""]
        for kind in kinds:
            group = sorted((t for t in by_origin[origin] if t.kind == kind), key=lambda t: t.name)
            if not group:
                continue
            title, blurb = KIND_TEXT.get(kind, (kind, ""))
            out += [f"### {title}", "", blurb, ""] if blurb else [f"### {title}", ""]
            for t in group:
                out += _node_markdown(t)
    return "\n".join(out) + "\n"


def _origin_rank(origin: str) -> tuple[int, str]:
    return ({"bt_probe": 0, "builtin": 1}.get(origin, 2), origin)


def _origin_title(origin: str) -> str:
    return ORIGIN_TEXT.get(origin, f"From the plugin package {origin}")


def _node_markdown(t: Any) -> list[str]:
    lines = [
        f"#### {t.name} {{ .bt-node }}",
        "",
        f"*{t.kind}*, {_children(t.min_children, t.max_children)}. {_text(t.description)}",
        "",
    ]
    if not t.ports:
        return [*lines, "No ports.", ""]
    lines += [
        "| port | direction | type | default | description |",
        "|---|---|---|---|---|",
    ]
    for p in t.ports:
        lines.append(
            f"| `{p.name}` | {p.direction} | `{_type_name(p.type)}` | {_default(p)} | "
            f"{_port_text(p)} |"
        )
    return [*lines, ""]


def _children(least: int, most: int | None) -> str:
    if most == 0:
        return "no children"
    if most is None:
        return f"{least} or more children"
    if least == most:
        return f"exactly {least} child{'ren' if least != 1 else ''}"
    if most == least + 1:
        return f"{least} or {most} children"
    return f"{least} to {most} children"


def _type_name(kind: type) -> str:
    from bt_probe.bt.ports import type_name

    return type_name(kind)


def _default(port: Any) -> str:
    if port.required:
        return "required"
    d = port.default
    if isinstance(d, bool):
        return "`true`" if d else "`false`"
    return f"`{d}`" if str(d) != "" else '`""`'


def _port_text(port: Any) -> str:
    parts = [_text(port.description)] if port.description.strip() else []
    if port.choices:
        parts.append("One of: " + ", ".join(f"`{c}`" if str(c) else '`""`' for c in port.choices))
    if port.minimum is not None:
        parts.append(f"At least `{port.minimum:g}`.")
    return " ".join(_sentence(p) for p in parts)


def _sentence(text: str) -> str:
    return text if text.endswith((".", "!", "?")) else text + "."


def _text(text: str) -> str:
    """Plain description text made safe for Markdown; `code spans` are kept as they are."""
    return "".join(_escape(piece) for piece in _CODE_SPAN.split(" ".join(text.split())))


def _escape(piece: str) -> str:
    if piece.startswith("`") and piece.endswith("`") and len(piece) > 1:
        return piece
    return _SPECIAL.sub(r"\\\1", piece)
