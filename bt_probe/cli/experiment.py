"""`bt-probe experiment A|B|C`: the paper's experiments (Sec. VII) as many runs and a summary."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from bt_probe.cli import common

#: --runs unless given.
DEFAULT_RUNS = {"A": 5, "B": 20, "C": 5}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Run one of the paper's experiments and write DIR/summary.json, DIR/summary.md and "
        "every run under DIR/runs/. The directory is built aside and put in place when the "
        "experiment ends, so an interrupted one leaves nothing behind. With several trees "
        "(--tree probe_walk,paper_walk) each walks the same experiment into DIR/<tree>/ and "
        "DIR/summary.md puts their figures side by side.\n\n"
        "exit status: 0 done · 2 bad input or usage · 130 interrupted"
    )
    p.add_argument("name", choices=("A", "B", "C"), help="which experiment")
    p.add_argument(
        "--runs",
        type=int,
        default=None,
        help="runs (A, default 5), runs per region (B, default 20), runs per gait/stance "
        "(C, default 5)",
    )
    p.add_argument(
        "--jitter",
        type=float,
        default=None,
        help="A: jitter the start by up to this much (m) in x and y, drawn from the seed, so "
        "that runs are different walks (default 0.02 m; 0: the fixed start)",
    )
    p.add_argument(
        "--regions",
        default="I,II,III",
        help="B: which regions to walk, comma-separated (default I,II,III)",
    )
    p.add_argument("--seed", type=int, default=0, help="base seed")
    p.add_argument("--robot", default="hexapod", help="robot description: name or path")
    p.add_argument(
        "--tree",
        default="probe_walk",
        help="walk tree: a name or a file; several, comma-separated, to compare them",
    )
    common.add_out(p, "experiment", None)
    common.add_backend_arguments(p)
    common.add_engine_arguments(p)
    common.add_reports_argument(p)


def main(args: argparse.Namespace) -> int:
    from bt_probe.errors import RunError
    from bt_probe.files import atomic
    from bt_probe.run.experiments import Settings, run_experiment

    runs = DEFAULT_RUNS[args.name] if args.runs is None else args.runs
    if runs < 1:
        raise RunError("--runs must be at least 1")
    if args.jitter is not None and args.jitter < 0:
        raise RunError("--jitter must not be negative")
    regions = tuple(r.strip() for r in args.regions.split(",") if r.strip())
    if not regions or set(regions) - {"I", "II", "III"}:
        raise RunError(f"--regions: some of I, II, III, comma-separated; got {args.regions!r}")
    trees = [t.strip() for t in args.tree.split(",") if t.strip()]
    if not trees:
        raise RunError(
            f"--tree: a tree name or file, or several comma-separated; got {args.tree!r}"
        )
    labels = [Path(t).stem for t in trees]
    if len(set(labels)) != len(labels):
        raise RunError(f"--tree: two trees would share a directory: {', '.join(trees)}")
    atomic.claim_dir(args.out, "summary.json", "experiment", force=args.force)
    settings = Settings(
        backend=args.backend,
        robot=args.robot,
        tree=trees[0],
        seed=args.seed,
        runs=runs,
        backend_options=tuple(sorted(common.backend_options(args).items())),
        engine=common.engine_spec(args),
    )
    jitter = {} if args.jitter is None else {"jitter": args.jitter}
    with atomic.directory(args.out) as tmp:
        summaries = []
        for tree, label in zip(trees, labels, strict=True):
            prefix = "" if len(trees) == 1 else f"{label}: "
            summaries.append(
                run_experiment(
                    args.name,
                    replace(settings, tree=tree),
                    tmp / label if len(trees) > 1 else tmp,
                    **jitter,
                    progress=partial(_progress, prefix),
                    regions=regions,
                    reports=args.reports,
                )
            )
        if len(trees) > 1:
            write_side_by_side(tmp, list(zip(labels, summaries, strict=True)))
    print((args.out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"summary: {args.out / 'summary.json'}")
    return 0


def _progress(prefix: str, line: str) -> None:
    print(prefix + line, file=sys.stderr, flush=True)


def write_side_by_side(out: Path, labelled: list[tuple[str, dict[str, Any]]]) -> None:
    """DIR/summary.json and summary.md of one experiment walked by several trees."""
    from bt_probe.files import atomic
    from bt_probe.run.experiments.side_by_side import side_by_side

    md = side_by_side(labelled)
    md += ["", *[f"- {label}: [{label}/summary.md]({label}/summary.md)" for label, _ in labelled]]
    atomic.write_json(
        out / "summary.json",
        {
            "experiment": labelled[0][1]["experiment"],
            "trees": {label: f"{label}/summary.json" for label, _ in labelled},
        },
    )
    atomic.write_text(out / "summary.md", "\n".join(md) + "\n")
