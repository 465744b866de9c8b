"""The `bt-probe` command line: one parser, a module per command group.

Only the chosen command's module is imported and only its arguments are built, so
`bt-probe validate` loads no numerical code and `bt-probe --help` starts at once. A user's
mistake is one line on stderr and exit status 2, never a traceback; a walk's exit status
says how it ended (`bt_probe.cli.common.EXIT_STATUS`).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass

from bt_probe import __version__
from bt_probe.cli import common
from bt_probe.errors import BtProbeError, Terminated, check_stop, request_stop, stop_requested


@dataclass(frozen=True)
class Command:
    """A subcommand: its module, and that module's functions that add its arguments and
    run it (each named by attribute, imported only when the command is chosen)."""

    module: str
    help: str
    add: str = "add_arguments"
    run: str = "main"


COMMANDS = {
    "run": Command("bt_probe.cli.run", "walk a robot across a testbed and write DIR/result.json"),
    "render": Command(
        "bt_probe.cli.trees",
        "draw a tree as svg, png, pdf, dot or text",
        "add_render_arguments",
        "render",
    ),
    "validate": Command(
        "bt_probe.cli.trees",
        "check BehaviorTree.CPP v4 tree files against the registered nodes",
        "add_validate_arguments",
        "validate",
    ),
    "nodes": Command(
        "bt_probe.cli.trees",
        "print the Groot2 node palette (TreeNodesModel) of every registered node",
        "add_nodes_arguments",
        "nodes",
    ),
    "report": Command("bt_probe.cli.report", "write a run's report: one HTML page, offline"),
    "export-btlog": Command("bt_probe.cli.btlog", "write a run as a Groot2 replay file (.btlog)"),
    "experiment": Command("bt_probe.cli.experiment", "the paper's experiments A, B, C (Sec. VII)"),
    "campaign": Command(
        "bt_probe.cli.campaign", "walk a tree over many terrains on Dask workers, with a summary"
    ),
    "terrain": Command("bt_probe.cli.terrain", "write random terrains as testbed files"),
    "classifier": Command(
        "bt_probe.cli.classifier",
        "collapse classifier: make a probe dataset, train the SVM, evaluate it",
    ),
    "emulate": Command(
        "bt_probe.cli.emulate",
        "emulate the robot's MX-106(2.0) servos on a pty (for the servo backend)",
    ),
}

_GLOBAL_FLAGS = {"-v", "--verbose", "-q", "--quiet", "-h", "--help", "--version"}


def chosen_command(argv: list[str]) -> str | None:
    """The subcommand named in `argv`: the first word that is not a global flag."""
    for arg in argv:
        if arg in _GLOBAL_FLAGS or (arg.startswith("-") and set(arg[1:]) <= {"v", "q"}):
            continue
        return arg if arg in COMMANDS else None
    return None


def build_parser(command: str | None = None) -> tuple[argparse.ArgumentParser, Callable | None]:
    """The parser, with `command`'s arguments built (the others only named), and the
    function that runs `command`."""
    p = common.Parser(
        prog="bt-probe",
        description="Probe-before-step walking for legged robots on ground that may give way.",
        epilog=common.EXIT_HELP,
    )
    p.add_argument("--version", action="version", version=f"bt-probe {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv: debug)")
    p.add_argument("-q", "--quiet", action="count", default=0, help="log errors only")
    sub = p.add_subparsers(
        dest="command", required=True, parser_class=common.Parser, metavar="COMMAND"
    )
    runner = None
    for name, c in COMMANDS.items():
        sp = sub.add_parser(name, help=c.help, description=c.help)
        if name == command:
            module = importlib.import_module(c.module)
            getattr(module, c.add)(sp)
            runner = getattr(module, c.run)
    return p, runner


def _on_signal(signum: int, frame: object) -> None:
    raise request_stop(Terminated if signum == signal.SIGTERM else KeyboardInterrupt)


def _install_signal_handlers() -> None:
    """SIGTERM and Ctrl-C raise their stop, and note it (`bt_probe.errors.request_stop`).
    A Ctrl-C that the shell has us ignore (a background job) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGTERM, _on_signal)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_signal)


def _stopped(exc: KeyboardInterrupt | type[KeyboardInterrupt]) -> int:
    terminated = isinstance(exc, Terminated) or exc is Terminated
    how, code = ("terminated", 143) if terminated else ("interrupted", 130)
    print(f"bt-probe: {how}; robot left holding its pose", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    _install_signal_handlers()
    try:
        parser, run = build_parser(chosen_command(argv))
        args = parser.parse_args(argv)
        common.setup_logging(args.verbose - args.quiet)
        assert run is not None  # argparse has refused any other command
        code = int(run(args))
        check_stop()  # a stop that was swallowed on the way still ends as a stop
        return code
    except BtProbeError as exc:
        print(f"bt-probe: error: {str(exc).replace(chr(10), ' ')}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        return _stopped(exc)
    except Exception:
        kind = stop_requested()
        if kind is None:
            raise
        return _stopped(kind)  # the stop, turned into another error by the code it hit


if __name__ == "__main__":
    sys.exit(main())
