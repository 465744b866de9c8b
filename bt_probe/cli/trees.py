"""`bt-probe validate FILE...` and `bt-probe nodes [-o FILE]`.

`add_commands(subparsers)` adds both to the main parser and `handle(args)` runs them (None for
any other command). validate: exit 0 and "ok: N files", or exit 2 with one `file:line: message`
line per problem on stderr. nodes: the Groot2 palette (TreeNodesModel) on stdout or to a file.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from bt_probe.errors import BtProbeError

COMMANDS = ("validate", "nodes")


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    v = subparsers.add_parser(
        "validate",
        help="check BehaviorTree.CPP v4 tree files against the registered nodes",
        description="Check tree files (and the files they include); report every problem "
        "as file:line: message.",
    )
    v.add_argument("files", nargs="+", metavar="FILE", help="tree file (path or shipped name)")
    n = subparsers.add_parser(
        "nodes",
        help="print the Groot2 node palette (TreeNodesModel) of every registered node",
    )
    n.add_argument("-o", "--output", type=Path, default=None, metavar="FILE", help="write here")


def _write_atomic(path: Path, text: str) -> None:
    """Write `text` to `path` via a temporary file, so nothing is left half-written."""
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cmd_validate(args: argparse.Namespace) -> int:
    from bt_probe.bt.loader import validate

    errors = validate(args.files)
    if errors:
        for e in errors:
            print(str(e).replace("\n", " "), file=sys.stderr)
        return 2
    n = len(args.files)
    print(f"ok: {n} file{'s' if n != 1 else ''}")
    return 0


def cmd_nodes(args: argparse.Namespace) -> int:
    from bt_probe.bt.exporter import palette_xml
    from bt_probe.bt.plugins import default_registry

    text = palette_xml(default_registry())
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        _write_atomic(args.output, text)
    except OSError as e:
        print(f"{args.output}: cannot write: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


def handle(args: argparse.Namespace) -> int | None:
    """The exit code of a validate/nodes command; None for any other command."""
    command = getattr(args, "command", None)
    if command not in COMMANDS:
        return None
    try:
        return cmd_validate(args) if command == "validate" else cmd_nodes(args)
    except BtProbeError as e:  # e.g. a behaviour plugin that fails to import
        print(str(e).replace("\n", " "), file=sys.stderr)
        return e.exit_code


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (`python -m bt_probe.cli.trees`), same commands as `bt-probe`."""

    class _Parser(argparse.ArgumentParser):
        def error(self, message: str) -> None:
            self.exit(2, f"{self.prog}: error: {message}\n")

    parser = _Parser(prog="bt-probe")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_commands(sub)
    args = parser.parse_args(argv)
    code = handle(args)
    return 2 if code is None else code


if __name__ == "__main__":
    sys.exit(main())
