"""`bt-probe export-btlog RUN`: a recorded run as a Groot2 replay file (.btlog)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Write a run's tree and node transitions in BT.CPP's FileLogger2 format, for Groot2's "
        "log replay (docs/seeing-a-walk.md)."
    )
    p.add_argument("run", help="a run directory (with ticks.json and record.json)")
    p.add_argument("-o", "--out", default=None, help="the .btlog to write (default RUN/walk.btlog)")
    p.add_argument(
        "--trace",
        metavar="FILE.json",
        default=None,
        help="also write the node activity as a Chrome trace (chrome://tracing, Perfetto), as "
        "BT.CPP's MinitraceLogger does",
    )


def main(args: argparse.Namespace) -> int:
    from bt_probe.run.btlog_export import export_btlog, export_trace

    path, n = export_btlog(args.run, args.out)
    print(f"{n} transitions -> {path}")
    if args.trace:
        path, n = export_trace(args.run, args.trace)
        print(f"{n} trace events -> {path}")
    return 0
