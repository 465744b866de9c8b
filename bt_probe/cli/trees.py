"""`bt-probe validate FILE...`, `bt-probe nodes [-o FILE]` and `bt-probe render TREE`.

validate: exit 0 and "ok: N files", or exit 2 with one `file:line: message` line per problem
on stderr. nodes: the Groot2 palette (TreeNodesModel) on stdout or to a file. render: the
tree as a graph or as text, coloured by a run's statuses on request. None of them loads the
numerical stack (numpy, scipy, scikit-learn, PyBullet).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_probe.errors import BtProbeError
from bt_probe.files import atomic


def add_validate_arguments(v: argparse.ArgumentParser) -> None:
    v.description = (
        "Check tree files (and the files they include); report every problem as "
        "file:line: message. Exit status 0 when all are valid, 2 otherwise."
    )
    v.add_argument("files", nargs="+", metavar="FILE", help="tree file (path or shipped name)")


def add_nodes_arguments(n: argparse.ArgumentParser) -> None:
    n.add_argument("-o", "--output", type=Path, default=None, metavar="FILE", help="write here")


def add_render_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("tree", help="a tree file or a shipped tree's name")
    r.add_argument(
        "-o",
        "--out",
        type=Path,
        default=None,
        help="output file; its extension picks the format unless --format",
    )
    r.add_argument(
        "--format",
        choices=("svg", "png", "pdf", "dot", "text"),
        default=None,
        help="output format (default: from -o, else text)",
    )
    r.add_argument(
        "--status",
        type=Path,
        default=None,
        metavar="RUNDIR",
        help="colour nodes by their status in this run's record",
    )
    r.add_argument(
        "--tick", type=int, default=None, help="with --status: which tick (default: the last)"
    )
    r.add_argument(
        "--keys",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="draw the blackboard keys as notes joined to the nodes that read and write them "
        "(default: off; a walk tree's {leg} remappings add a dashed curve per node)",
    )


def validate(args: argparse.Namespace) -> int:
    from bt_probe.bt.loader import validate as check

    errors = check(args.files)
    if errors:
        for e in errors:
            print(str(e).replace("\n", " "), file=sys.stderr)
        return 2
    n = len(args.files)
    print(f"ok: {n} file{'s' if n != 1 else ''}")
    return 0


def nodes(args: argparse.Namespace) -> int:
    from bt_probe.bt.exporter import palette_xml
    from bt_probe.bt.plugins import default_registry

    text = palette_xml(default_registry())
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        atomic.write_text(args.output, text)
    except OSError as e:
        raise BtProbeError(f"{args.output}: cannot write: {e.strerror or e}") from None
    return 0


def render(args: argparse.Namespace) -> int:
    from bt_probe.bt.render import render_file

    fmt = args.format or (args.out.suffix.lstrip(".") if args.out else "text")
    text = render_file(
        args.tree, args.out, fmt, status_dir=args.status, tick=args.tick, keys=args.keys
    )
    if text is not None:
        print(text, end="")
    elif args.out is not None:
        print(f"wrote {args.out}")
    return 0
