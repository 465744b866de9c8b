"""A run directory read back whole, for the report: result, record, ticks, series, testbed,
and the tree loaded again from the run's tree file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from bt_probe.bt.loader import load_tree
from bt_probe.errors import BtProbeError
from bt_probe.model.testbed import Testbed, load_testbed
from bt_probe.run.result import read_run_file
from bt_probe.run.series import load_series


@dataclass
class RunView:
    """Everything a report shows of one run."""

    path: Path
    result: dict[str, Any]
    record: dict[str, Any]
    ticks: dict[str, Any]
    series: dict[str, np.ndarray]
    testbed: Testbed
    tree: py_trees.behaviour.Behaviour


def _testbed(run_dir: Path, result: dict[str, Any], record: dict[str, Any]) -> Testbed:
    """The testbed walked: the copy beside the run (campaigns), the file it was loaded from,
    an experiment's generated one (DIR/testbeds/NAME.toml beside DIR/runs/), or the shipped
    one of that name."""
    name = str(result.get("testbed", ""))
    source = record.get("testbed_file")
    candidates = [
        run_dir / "testbed.toml",
        Path(source) if source else None,
        run_dir.parent.parent / "testbeds" / f"{name}.toml",
    ]
    for path in candidates:
        if path is not None and path.is_file():
            return load_testbed(path)
    return load_testbed(name)


def run_view(run_dir: str | Path) -> RunView:
    """Read RUN; a one-line BtProbeError when something a report needs is missing."""
    run_dir = Path(run_dir)
    result = read_run_file(run_dir / "result.json")
    record = read_run_file(run_dir / "record.json")
    ticks = read_run_file(run_dir / "ticks.json")
    series = load_series(run_dir / "series.npz")
    if len(series["t"]) != len(ticks.get("statuses", [])):
        raise BtProbeError(f"{run_dir}: series.npz and ticks.json disagree on the ticks")
    tree = load_tree(record["tree_file"]).root
    if [b.name for b in tree.iterate()] != ticks.get("nodes"):
        raise BtProbeError(f"{run_dir}: the tree file {record['tree_file']} changed since the run")
    return RunView(run_dir, result, record, ticks, series, _testbed(run_dir, result, record), tree)
