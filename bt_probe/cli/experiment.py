"""`bt-probe experiment A|B|C`: the paper's experiments (Sec. VII) as many runs and a summary."""

from __future__ import annotations

import argparse
import sys

from bt_probe.cli import common


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Run one of the paper's experiments and write DIR/summary.json, DIR/summary.md and "
        "every run under DIR/runs/. The directory is built aside and put in place when the "
        "experiment ends, so an interrupted one leaves nothing behind.\n\n"
        "exit status: 0 done · 2 bad input or usage · 130 interrupted"
    )
    p.add_argument("name", choices=("A", "B", "C"), help="which experiment")
    p.add_argument(
        "--runs",
        type=int,
        default=5,
        help="runs (A), runs per region (B), runs per gait/stance (C)",
    )
    p.add_argument(
        "--jitter",
        type=float,
        default=0.0,
        help="A: jitter the start by up to this much (m), seeded",
    )
    p.add_argument("--seed", type=int, default=0, help="base seed")
    p.add_argument("--robot", default="hexapod", help="robot description: name or path")
    p.add_argument("--tree", default="probe_walk", help="walk tree")
    common.add_out(p, "experiment", None)
    common.add_backend_arguments(p)
    common.add_engine_arguments(p)


def main(args: argparse.Namespace) -> int:
    from bt_probe.errors import RunError
    from bt_probe.files import atomic
    from bt_probe.run.experiments import Settings, run_experiment

    if args.runs < 1:
        raise RunError("--runs must be at least 1")
    atomic.claim_dir(args.out, "summary.json", "experiment", force=args.force)
    settings = Settings(
        backend=args.backend,
        robot=args.robot,
        tree=args.tree,
        seed=args.seed,
        runs=args.runs,
        backend_options=tuple(sorted(common.backend_options(args).items())),
        engine=common.engine_spec(args),
    )
    with atomic.directory(args.out) as tmp:
        run_experiment(
            args.name,
            settings,
            tmp,
            jitter=args.jitter,
            progress=lambda line: print(line, file=sys.stderr, flush=True),
        )
    print((args.out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"summary: {args.out / 'summary.json'}")
    return 0
