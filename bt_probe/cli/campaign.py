"""`bt-probe campaign`: a walk tree over a set of terrains, on one or more backends, on Dask.

Started again with the same --out, a campaign skips the runs it has finished. The exit
status is 0 when every run was walked (whatever its outcome), 5 when some could not be.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from bt_probe.cli import common
from bt_probe.errors import RunError

if TYPE_CHECKING:
    from bt_probe.run.campaign import CampaignProgress


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Walk a tree over a terrain set (a directory of testbeds, or random:N:SEED) on one or "
        "more backends: every (terrain, backend) is a run, walked by Dask workers and written "
        "by this process to DIR/runs/<terrain>--<backend>/; DIR/summary.json, summary.md and "
        "plots at the end. Started again with the same --out, it skips finished runs.\n\n"
        "exit status: 0 every run walked · 2 bad input or usage · 5 a run could not be walked"
    )
    p.add_argument("tree", nargs="?", default="probe_walk", help="walk tree: a file or a name")
    p.add_argument(
        "--terrains",
        required=True,
        metavar="SET",
        help="a directory of testbed TOML files, or random:N:SEED",
    )
    p.add_argument("--robot", default="hexapod", help="robot description: name or path")
    p.add_argument("--seed", type=int, default=0, help="every run's seed")
    p.add_argument(
        "--max-time", type=float, default=600.0, help="give a run up after this robot time (s)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="campaign directory (default: runs/campaign-<time>); an unfinished campaign "
        "there is resumed",
    )
    p.add_argument(
        "--force", action="store_true", help="start afresh where --out holds another campaign"
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    p.add_argument(
        "--backend",
        dest="backends",
        action="append",
        metavar="NAME",
        help="a backend to walk on; give it again for several (default: kinematic)",
    )
    common.add_backend_arguments(p, flag=None)
    common.add_engine_arguments(p)
    common.add_reports_argument(p)


def main(args: argparse.Namespace) -> int:
    from bt_probe.robot import backend_table
    from bt_probe.run.campaign import RUNS, CampaignSpec, open_campaign, run_campaign

    backends = tuple(dict.fromkeys(args.backends or ["kinematic"]))
    for backend in backends:
        backend_table.entry(backend)  # an unknown name is one line now, not on a worker
    options = common.options_by_backend(args, backends)
    spec = CampaignSpec(
        terrains=args.terrains,
        tree=args.tree,
        robot=args.robot,
        backends=backends,
        seed=args.seed,
        max_time=args.max_time,
        backend_options=tuple((b, tuple(sorted(o.items()))) for b, o in options.items()),
    )
    out = args.out or common.default_run_dir("campaign", Path(args.terrains).name)
    engine = common.engine_spec(args)
    resumed = open_campaign(out, spec, force=args.force)
    bar = _bar(args.progress)
    try:
        summary = run_campaign(spec, out, engine, on_progress=bar, reports=args.reports)
    except RunError:
        if not resumed and not (out / RUNS).is_dir():  # an engine that never ran: no trace
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        if bar is not None:
            bar.close()
    print((out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"summary: {out / 'summary.json'}")
    return 5 if summary["errors"] else 0


class _Bar:
    """tqdm: runs done of all, failures so far (not crossed, or not walked), an ETA."""

    def __init__(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(desc="campaign", unit="run", file=sys.stderr, dynamic_ncols=True)

    def __call__(self, progress: CampaignProgress) -> None:
        self.bar.total = progress.total
        self.bar.n = progress.skipped + progress.done
        self.bar.set_postfix(failures=progress.failures, skipped=progress.skipped, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


def _bar(progress: bool | None) -> _Bar | None:
    if progress is None:
        progress = sys.stderr.isatty()
    return _Bar() if progress else None
