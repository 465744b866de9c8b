"""A recorded run as a Groot2 replay file (`bt-probe export-btlog RUN`, `run --btlog`)."""

from __future__ import annotations

import json
from pathlib import Path

from bt_probe.bt.btlog import write_btlog
from bt_probe.bt.loader import load_tree
from bt_probe.bt.plugins import default_registry
from bt_probe.errors import BtProbeError
from bt_probe.run.series import load_series


def export_btlog(run_dir: str | Path, out: str | Path | None = None) -> tuple[Path, int]:
    """Write RUN's .btlog (default RUN/walk.btlog) from its ticks.json, series.npz and tree
    file; returns the path and the number of transitions written."""
    run_dir = Path(run_dir)
    path = Path(out) if out is not None else run_dir / "walk.btlog"
    if path.suffix != ".btlog":
        raise BtProbeError(f"{path}: a Groot2 log must end in .btlog")
    try:
        ticks = json.loads((run_dir / "ticks.json").read_text(encoding="utf-8"))
        record = json.loads((run_dir / "record.json").read_text(encoding="utf-8"))
    except FileNotFoundError as e:
        raise BtProbeError(f"{run_dir}: not a run directory (no {Path(e.filename).name})") from None
    except json.JSONDecodeError as e:
        raise BtProbeError(f"{run_dir}: a broken run file ({e})") from None
    times = None
    if (run_dir / "series.npz").is_file():
        times = load_series(run_dir / "series.npz")["t"].tolist()
    tree = load_tree(record["tree_file"])
    try:
        n = write_btlog(path, tree.root, default_registry(), ticks, times, _started_us(run_dir))
    except ValueError as e:
        raise BtProbeError(f"{run_dir}: {e}") from None
    return path, n


def _started_us(run_dir: Path) -> int:
    """When the walk started (µs since the epoch): the run's files are kept identical for
    one seed, so this is read off when result.json was written, less the walk's wall time."""
    result = run_dir / "result.json"
    try:
        wall = float(json.loads(result.read_text(encoding="utf-8")).get("wall_time_s", 0.0))
        return max(0, result.stat().st_mtime_ns // 1000 - round(1e6 * wall))
    except (OSError, ValueError, AttributeError):
        return 0
