"""`bt-probe run`: walk a robot across a testbed and write the run directory.

The exit status says how the walk ended (`common.EXIT_STATUS`).
"""

from __future__ import annotations

import argparse
import json
import sys

from bt_probe.cli import common
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Walk a robot across a testbed with a behaviour tree and write the run directory: "
        "result.json, record.json, ticks.json.\n\n" + common.EXIT_HELP
    )
    p.add_argument(
        "tree",
        nargs="?",
        default="probe_walk",
        help="walk tree: a file, or a shipped one (probe_walk, paper_walk, plain_walk, "
        "probe_all_legs)",
    )
    p.add_argument("--robot", default="hexapod", help="robot description: name or path")
    p.add_argument("--testbed", default="experiment-a", help="testbed: name or path")
    p.add_argument("--seed", type=int, default=0, help="random seed (recorded in the result)")
    common.add_out(p, "run", "runs/<time>-<tree>-<testbed>")
    p.add_argument(
        "--max-time", type=float, default=1200.0, help="give up after this much robot time (s)"
    )
    p.add_argument(
        "--gait",
        choices=("forward", "backward"),
        default=None,
        help="gait sequence (default: the robot's)",
    )
    p.add_argument(
        "--stance",
        choices=("symmetric", "asymmetric"),
        default=None,
        help="stance (default: the robot's)",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    p.add_argument("--json", action="store_true", help="print result.json to stdout")
    p.add_argument(
        "--groot2",
        nargs="?",
        type=int,
        const=1667,
        default=None,
        metavar="PORT",
        help="serve the running tree to Groot2's monitor on PORT (default 1667; PORT+1 is "
        "bound too, as BT.CPP does)",
    )
    p.add_argument(
        "--btlog",
        metavar="FILE",
        default=None,
        help="also write the walk as a Groot2 replay file (FILE.btlog; see export-btlog)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check the hardware (servo backend: every servo), write nothing, do not walk; "
        "exit 0 when all is ready, 5 when something is not",
    )
    common.add_backend_arguments(p)


def main(args: argparse.Namespace) -> int:
    from bt_probe.run.result import run_files, write_run
    from bt_probe.run.runner import RunSpec, dry_run, run, summary_line

    spec = RunSpec(
        tree=args.tree,
        robot=args.robot,
        testbed=args.testbed,
        backend=args.backend,
        seed=args.seed,
        max_time=args.max_time,
        gait=args.gait,
        stance=args.stance,
        backend_options=common.backend_options(args),
    )
    if args.btlog and not args.btlog.endswith(".btlog"):
        raise BtProbeError(f"--btlog {args.btlog}: a Groot2 log must end in .btlog")
    if args.dry_run:
        ready, report = dry_run(spec)
        print(report)
        return 0 if ready else common.EXIT_STATUS["fault"]
    out = args.out or common.default_run_dir(args.tree, str(args.testbed))
    atomic.claim_dir(out, "result.json", "run", force=args.force)
    result, record = run(spec, progress=args.progress, groot2=args.groot2)
    path = write_run(out, run_files(result.to_dict(), record))
    record = {k: v for k, v in record.items() if k not in ("ticks", "series")}
    if args.btlog:
        from bt_probe.run.btlog_export import export_btlog

        log, n = export_btlog(out, args.btlog)
        print(f"{n} transitions -> {log}")
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    print(summary_line(result, record, path))
    if record.get("backend_fault"):  # the robot stopped on a fault (or Ctrl-C): say so
        print(f"bt-probe: fault: {record['reason']}", file=sys.stderr)
    return common.EXIT_STATUS[result.outcome]
