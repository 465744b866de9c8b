"""`bt-probe report RUN`: one self-contained HTML page showing a walk."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Write RUN's report: the outcome, a plan view of the testbed with footholds, probes and "
        "the CoM path, each leg's load against its limit and the stability margin over time, "
        "the tree coloured by status, and the probe table, all moved by one time cursor. One "
        "HTML file that opens offline (docs/seeing-a-walk.md)."
    )
    p.add_argument("run", help="a run directory (bt-probe run, experiment or campaign)")
    p.add_argument("-o", "--out", default=None, help="the .html to write (default RUN/report.html)")


def main(args: argparse.Namespace) -> int:
    from bt_probe.run.report import write_report

    path = write_report(args.run, args.out)
    print(f"report -> {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0
