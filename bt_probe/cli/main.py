"""The `bt-probe` command line: run a walk (and, as they land, the other tools).

A user's mistake (a bad file, an unknown name, a wrong option) is one line on stderr and exit
code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bt_probe import __version__
from bt_probe.cli import classifier as cli_classifier
from bt_probe.cli import trees as cli_trees
from bt_probe.errors import BtProbeError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, like every other user error
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="bt-probe", description="Probe-before-step walking for legged robots.")
    p.add_argument("--version", action="version", version=f"bt-probe {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="walk a robot across a testbed and write DIR/result.json")
    run.add_argument(
        "tree",
        nargs="?",
        default="probe_walk",
        help="walk tree: probe_walk (default), plain_walk or probe_all_legs",
    )
    run.add_argument(
        "--backend", default="kinematic", help="kinematic (default), pybullet or servo"
    )
    run.add_argument(
        "--port", default=None, help="servo backend: the bus's serial port, e.g. /dev/ttyUSB0"
    )
    run.add_argument(
        "--baud", type=int, default=1_000_000, help="servo backend: baud rate (default 1000000)"
    )
    run.add_argument(
        "--bus-margin-ms",
        type=float,
        default=10.0,
        help="servo backend: ms allowed beyond an exchange's wire time before it times out "
        "(default 10; 50-100 against the physics emulator on a busy machine)",
    )
    run.add_argument(
        "--bus-watchdog-ms",
        type=float,
        default=100.0,
        help="servo backend: the servos drop torque when the bus is quiet this long "
        "(default 100; 20-2540)",
    )
    run.add_argument(
        "--dry-run",
        action="store_true",
        help="servo backend: report every servo, write nothing, do not walk",
    )
    run.add_argument("--robot", default="hexapod", help="robot description: name or path")
    run.add_argument("--testbed", default="experiment-a", help="testbed: name or path")
    run.add_argument("--seed", type=int, default=0, help="random seed (recorded in the result)")
    run.add_argument("--out", type=Path, default=Path("runs/latest"), help="run directory")
    run.add_argument(
        "--max-time", type=float, default=1200.0, help="give up after this much robot time (s)"
    )
    run.add_argument(
        "--gait",
        choices=("forward", "backward"),
        default=None,
        help="gait sequence (default: the robot's)",
    )
    run.add_argument(
        "--stance",
        choices=("symmetric", "asymmetric"),
        default=None,
        help="stance (default: the robot's)",
    )
    run.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    run.add_argument("--json", action="store_true", help="print result.json to stdout")

    render = sub.add_parser("render", help="draw a tree as svg, png, pdf, dot or text")
    render.add_argument("tree", help="a tree file or a shipped tree's name")
    render.add_argument(
        "-o",
        "--out",
        type=Path,
        default=None,
        help="output file; its extension picks the format unless --format",
    )
    render.add_argument(
        "--format",
        choices=("svg", "png", "pdf", "dot", "text"),
        default=None,
        help="output format (default: from -o, else text)",
    )
    render.add_argument(
        "--status",
        type=Path,
        default=None,
        metavar="RUNDIR",
        help="colour nodes by their status in this run's record",
    )
    render.add_argument(
        "--tick", type=int, default=None, help="with --status: which tick (default: the last)"
    )
    render.add_argument("--no-keys", action="store_true", help="leave out blackboard keys")

    cli_trees.add_commands(sub)
    cli_classifier.add_commands(sub)

    emulate = sub.add_parser(
        "emulate",
        add_help=False,
        help="emulate the robot's MX-106(2.0) servos on a pty (see emulate --help)",
    )
    emulate.add_argument("rest", nargs=argparse.REMAINDER)

    exp = sub.add_parser("experiment", help="the paper's experiments A, B, C (Sec. VII)")
    exp.add_argument("name", choices=("A", "B", "C"), help="which experiment")
    exp.add_argument("--backend", default="kinematic", help="kinematic (default) or pybullet")
    exp.add_argument(
        "--runs",
        type=int,
        default=5,
        help="runs (A), runs per region (B), runs per gait/stance (C)",
    )
    exp.add_argument(
        "--jitter",
        type=float,
        default=0.0,
        help="A: jitter the start by up to this much (m), seeded",
    )
    exp.add_argument("--seed", type=int, default=0, help="base seed")
    exp.add_argument("--robot", default="hexapod", help="robot description: name or path")
    exp.add_argument("--tree", default="probe_walk", help="walk tree")
    exp.add_argument("--out", type=Path, required=True, help="directory for the summary")
    return p


def cmd_run(args: argparse.Namespace) -> int:
    from bt_probe.errors import RunError
    from bt_probe.run.result import prepare_out_dir, write_run
    from bt_probe.run.runner import RunSpec, dry_run, run, summary_line

    if args.backend == "servo" and not args.port:
        raise RunError("--backend servo needs --port (the servos' serial port, e.g. /dev/ttyUSB0)")
    if args.backend != "servo" and (args.port or args.dry_run):
        raise RunError(f"--{'port' if args.port else 'dry-run'} is for --backend servo")
    if not args.dry_run:
        prepare_out_dir(args.out)
    spec = RunSpec(
        tree=args.tree,
        robot=args.robot,
        testbed=args.testbed,
        backend=args.backend,
        seed=args.seed,
        max_time=args.max_time,
        gait=args.gait,
        stance=args.stance,
        port=args.port,
        baud=args.baud,
        dry_run=args.dry_run,
        bus_margin=args.bus_margin_ms / 1000.0,
        bus_watchdog=args.bus_watchdog_ms / 1000.0,
    )
    if args.dry_run:
        ready, report = dry_run(spec)
        print(report)
        return 0 if ready else 1
    result, record = run(spec, progress=args.progress)
    ticks = record.pop("ticks")
    path = write_run(
        args.out,
        {"result.json": result.to_dict(), "record.json": record, "ticks.json": ticks},
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    print(summary_line(result, record, path))
    fault = record.get("backend_fault")
    if fault:  # the robot stopped on a fault (or Ctrl-C): say so where errors go
        print(f"bt-probe: fault: {record['reason']}", file=sys.stderr)
        return 130 if record["reason"].startswith("interrupted") else 1
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from bt_probe.bt.render import render_file

    fmt = args.format or (args.out.suffix.lstrip(".") if args.out else "text")
    text = render_file(
        args.tree, args.out, fmt, status_dir=args.status, tick=args.tick, keys=not args.no_keys
    )
    if text is not None:
        print(text, end="")
    elif args.out is not None:
        print(f"wrote {args.out}")
    return 0


def cmd_experiment(args: argparse.Namespace) -> int:
    from bt_probe.errors import RunError
    from bt_probe.run.experiments import Settings, run_experiment

    if args.runs < 1:
        raise RunError("--runs must be at least 1")
    settings = Settings(
        backend=args.backend, robot=args.robot, tree=args.tree, seed=args.seed, runs=args.runs
    )
    run_experiment(
        args.name,
        settings,
        args.out,
        jitter=args.jitter,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print((args.out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"summary: {args.out / 'summary.json'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["emulate"]:  # the emulator has its own options; hand them over whole
        from bt_probe.dxl.emulator import main as emulate_main

        return emulate_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            return cmd_run(args)
        if args.command == "experiment":
            return cmd_experiment(args)
        if args.command == "render":
            return cmd_render(args)
        for module in (cli_trees, cli_classifier):
            code = module.handle(args)
            if code is not None:
                return code
    except BtProbeError as exc:
        print(f"bt-probe: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("bt-probe: interrupted; robot left holding its pose", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
