"""A recorded run as a Groot2 replay file (`bt-probe export-btlog RUN`, `run --btlog`), or
as a Chrome/Perfetto trace (`export-btlog RUN --trace FILE.json`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from bt_probe.bt.btlog import write_btlog
from bt_probe.bt.loader import load_tree
from bt_probe.bt.plugins import default_registry
from bt_probe.bt.trace import trace_events
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic
from bt_probe.run.result import read_run_file
from bt_probe.run.series import load_series


def _run_parts(run_dir: Path) -> tuple[dict[str, Any], Any, list[float] | None]:
    """RUN's ticks.json, its tree (loaded again from the run's tree file) and its tick times
    (series.npz; None for a run without one)."""
    ticks = read_run_file(run_dir / "ticks.json")
    record = read_run_file(run_dir / "record.json")
    times = None
    if (run_dir / "series.npz").is_file():
        times = load_series(run_dir / "series.npz")["t"].tolist()
    return ticks, load_tree(record["tree_file"]).root, times


def export_btlog(run_dir: str | Path, out: str | Path | None = None) -> tuple[Path, int]:
    """Write RUN's .btlog (default RUN/walk.btlog) from its ticks.json, series.npz and tree
    file; returns the path and the number of transitions written."""
    run_dir = Path(run_dir)
    path = Path(out) if out is not None else run_dir / "walk.btlog"
    if path.suffix != ".btlog":
        raise BtProbeError(f"{path}: a Groot2 log must end in .btlog")
    ticks, root, times = _run_parts(run_dir)
    try:
        n = write_btlog(path, root, default_registry(), ticks, times, _started_us(run_dir))
    except ValueError as e:
        raise BtProbeError(f"{run_dir}: {e}") from None
    return path, n


def export_trace(run_dir: str | Path, out: str | Path) -> tuple[Path, int]:
    """Write RUN's node activity as a Chrome trace JSON (`bt.trace`) at `out`; returns the
    path and the number of events."""
    run_dir, path = Path(run_dir), Path(out)
    ticks, root, times = _run_parts(run_dir)
    if "ticked" not in ticks:
        raise BtProbeError(f"{run_dir}: recorded before runs kept which nodes each tick ticked")
    order = list(root.iterate())
    if [b.name for b in order] != ticks["nodes"]:
        raise BtProbeError(f"{run_dir}: the tree file no longer matches the run's ticks.json")
    rows = ticks["statuses"]
    if times is None:
        times = [k * float(ticks["period_s"]) for k in range(len(rows))]
    times_us = [round(1e6 * (t - times[0])) for t in times]
    events = trace_events(order, rows, ticks["ticked"], times_us)
    atomic.write_json(path, {"traceEvents": events, "displayTimeUnit": "ms"})
    return path, len(events)


def _started_us(run_dir: Path) -> int:
    """When the walk started (µs since the epoch): the run's files are kept identical for
    one seed, so this is read off when result.json was written, less the walk's wall time."""
    result = run_dir / "result.json"
    try:
        wall = float(json.loads(result.read_text(encoding="utf-8")).get("wall_time_s", 0.0))
        return max(0, result.stat().st_mtime_ns // 1000 - round(1e6 * wall))
    except (OSError, ValueError, AttributeError):
        return 0
