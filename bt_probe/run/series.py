"""A walk's time series: what the robot did every control period, kept for looking at later.

The runner computes loads, limits and margins every tick to watch for alerts; `SeriesRecorder`
keeps them, one row per tick, in arrays that grow by doubling, so a tick costs a few row
assignments and no allocation. `save_series` writes them as NumPy's `.npz` (one compressed
array per column): NumPy is already a dependency, `.npz` is columnar, and `load_series` reads
it with `allow_pickle=False`, so a run directory handed to us cannot run code. The columns,
their units and shapes are `SCHEMA` (docs/run-record.md prints it).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.errors import BtProbeError

#: Bumped when a column changes meaning; a reader refuses a file of another version.
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Column:
    """One column of series.npz: its per-tick shape (after the tick axis), dtype, unit."""

    shape: tuple[int | str, ...]
    dtype: str
    unit: str
    meaning: str


#: Per-tick columns (`T` ticks, `L` legs, `J` joints per leg, padded with NaN).
SCHEMA: dict[str, Column] = {
    "t": Column((), "float64", "s", "backend time when the tick's commands went out"),
    "body": Column((4,), "float64", "m, m, m, rad", "commanded body pose: x, y, z, yaw (world)"),
    "com": Column((3,), "float32", "m", "whole-robot centre of mass from the joint angles (world)"),
    "margin": Column(
        (),
        "float32",
        "m",
        "stability margin: body centre's distance inside the stance feet's polygon (NaN: <3 feet)",
    ),
    "feet": Column(("L", 3), "float32", "m", "commanded foot positions (world)"),
    "q": Column(("L", "J"), "float32", "rad", "joint angles as sensed"),
    "stance": Column(("L",), "bool", "", "whether each leg is in stance"),
    "load": Column(("L",), "float32", "N", "each foot's vertical load, estimated from torques"),
    "limit": Column(
        ("L",), "float32", "N", "the force limit of the foothold each foot stands on (inf: none)"
    ),
    "true_load": Column(("L",), "float32", "N", "the simulator's foot loads (NaN: no truth)"),
    "torque": Column(("L", "J"), "float32", "N·m", "calibrated joint torques, absolute"),
    "node": Column((), "int32", "", "index into `paths` of the deepest running node"),
}
#: Columns that are not per tick.
STATIC: dict[str, str] = {
    "legs": "leg names, in the order of every L axis",
    "effort": "joint effort limits (L, J), N·m (inf: padding)",
    "paths": "node paths (root/.../node) that `node` indexes; '' when nothing runs",
    "schema_version": "SCHEMA_VERSION of the writer",
}


class SeriesRecorder:
    """Rows of `SCHEMA`, one `add` per tick; `arrays()` gives the columns cut to length."""

    def __init__(self, legs: list[str], joints: int, effort: np.ndarray, capacity: int = 4096):
        self.legs = list(legs)
        self.effort = np.asarray(effort, dtype=np.float32)
        self.paths: dict[str, int] = {"": 0}
        self.n = 0
        dims = {"L": len(legs), "J": joints}
        self._cols = {
            name: np.zeros(
                (capacity, *(dims[d] if isinstance(d, str) else d for d in c.shape)), c.dtype
            )
            for name, c in SCHEMA.items()
        }

    def path_index(self, path: str) -> int:
        """The index of `path` in the path table (added when new)."""
        index = self.paths.get(path)
        if index is None:
            index = self.paths[path] = len(self.paths)
        return index

    def add(self, *row: Any) -> None:
        """One tick's values, one per column of `SCHEMA`, in its order."""
        if self.n == len(self._cols["t"]):
            for name, col in self._cols.items():
                self._cols[name] = np.concatenate([col, np.zeros_like(col)])
        i = self.n
        for col, value in zip(self._cols.values(), row, strict=True):
            col[i] = value
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column cut to the ticks recorded, and the static ones."""
        out = {name: col[: self.n].copy() for name, col in self._cols.items()}
        out["legs"] = np.array(self.legs)
        out["effort"] = self.effort
        out["paths"] = np.array(sorted(self.paths, key=self.paths.__getitem__))
        out["schema_version"] = np.array(SCHEMA_VERSION)
        return out


def save_series(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write `arrays` as a compressed `.npz` at `path`."""
    columns: dict[str, Any] = dict(arrays)
    with path.open("wb") as f:
        np.savez_compressed(f, **columns)


def load_series(path: str | Path) -> dict[str, np.ndarray]:
    """Read a run's series.npz (no pickles); one-line BtProbeError if it is not one."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise BtProbeError(f"{path}: no such file (a run recorded before series.npz?)") from None
    except (OSError, ValueError, zipfile.BadZipFile) as e:
        raise BtProbeError(f"{path}: not a series file ({e})") from None
    version = arrays.get("schema_version")
    if version is None or int(version) != SCHEMA_VERSION:
        raise BtProbeError(f"{path}: series schema {version}, this bt-probe reads {SCHEMA_VERSION}")
    missing = sorted(set(SCHEMA) - set(arrays))
    if missing:
        raise BtProbeError(f"{path}: series has no column {missing[0]!r}")
    return arrays


def schema_markdown() -> str:
    """SCHEMA as a Markdown table (docs/run-record.md)."""
    rows = ["| column | shape | dtype | unit | meaning |", "|---|---|---|---|---|"]
    for name, c in SCHEMA.items():
        shape = ", ".join(["T", *(str(d) for d in c.shape)])
        rows.append(f"| `{name}` | ({shape}) | {c.dtype} | {c.unit} | {c.meaning} |")
    for name, meaning in STATIC.items():
        rows.append(f"| `{name}` | | | | {meaning} |")
    return "\n".join(rows) + "\n"
