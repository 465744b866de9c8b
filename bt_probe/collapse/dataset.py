"""Probe datasets for the collapse classifier: the CSV format, its checks, and the sampling plan.

One row per probe: which material it pushed on, whether the ground truth saw it collapse, the
four features the detectors use (`bt_probe.collapse.features`) and the randomised
parameters of that probe (how the material's numbers were scaled, the target force and the
noise put on the torque-derived force). `read_dataset` refuses a file with a missing column,
an empty cell or a NaN, with one line naming the file and the column.

This module is core (no behaviour, no backend): generating probes in simulation, which joins
the probe behaviour to a backend, lives in the runner layer, `bt_probe.run.probe_generation`.

Example:
    >>> plan = sample_plan(7, seed=0)
    >>> sorted({p.material for p in plan}) == sorted(PAPER_MATERIALS)
    True
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bt_probe.collapse.features import FEATURE_NAMES
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic

#: The paper's surfaces (Sec. IV-C): three that collapse, four that do not.
PAPER_MATERIALS = ("styrofoam", "peat", "thin_ice", "wood", "hard_ice", "gravel", "sand")

#: The randomised parameters of one probe, in CSV column order.
PARAM_NAMES = (
    "stiffness_scale",
    "strength_scale",
    "damping_scale",
    "target_force",
    "noise_n",
)

COLUMNS = ("material", "collapsed", *FEATURE_NAMES, *PARAM_NAMES)

#: How far the material's numbers are scaled either way (uniform on [1 - s, 1 + s]).
SCALE_SPREAD = 0.3
#: The probe's target force is drawn uniformly from this range (N): Table I's 22-60 N averages.
TARGET_FORCE_RANGE = (20.0, 60.0)
#: The standard deviation of the noise on the force samples is drawn from [0, this] (N).
NOISE_MAX = 1.5


class DatasetError(BtProbeError):
    """A probe dataset file is malformed: names the file and the column."""


@dataclass(frozen=True)
class ProbeParams:
    """One probe to generate: a material and how it is randomised."""

    material: str
    stiffness_scale: float
    strength_scale: float
    damping_scale: float
    target_force: float
    noise_n: float
    #: seed of the force noise of this probe (drawn from the plan's seed)
    noise_seed: int


@dataclass(frozen=True)
class ProbeRow:
    """One generated probe: its parameters, its ground-truth label and its features."""

    params: ProbeParams
    collapsed: bool
    features: tuple[float, float, float, float]

    def as_csv(self) -> dict[str, str]:
        p = asdict(self.params)
        row = {"material": self.params.material, "collapsed": str(int(self.collapsed))}
        row.update({n: f"{v:.6g}" for n, v in zip(FEATURE_NAMES, self.features, strict=True)})
        row.update({n: f"{p[n]:.6g}" for n in PARAM_NAMES})
        return row


def sample_plan(
    n: int, seed: int, materials: tuple[str, ...] = PAPER_MATERIALS
) -> list[ProbeParams]:
    """`n` probes, the materials taking turns (as even as `n` allows), parameters seeded."""
    if n < 1:
        raise DatasetError(f"--n must be at least 1 (got {n})")
    rng = np.random.default_rng(seed)
    names = [materials[i % len(materials)] for i in range(n)]
    rng.shuffle(names)
    lo, hi = 1.0 - SCALE_SPREAD, 1.0 + SCALE_SPREAD
    plan = []
    for name in names:
        plan.append(
            ProbeParams(
                material=str(name),
                stiffness_scale=float(rng.uniform(lo, hi)),
                strength_scale=float(rng.uniform(lo, hi)),
                damping_scale=float(rng.uniform(lo, hi)),
                target_force=float(rng.uniform(*TARGET_FORCE_RANGE)),
                noise_n=float(rng.uniform(0.0, NOISE_MAX)),
                noise_seed=int(rng.integers(0, 2**31 - 1)),
            )
        )
    return plan


def write_dataset(rows: list[ProbeRow], path: str | Path) -> Path:
    """Write the CSV (atomically: a temporary file renamed into place)."""
    path = Path(path)
    with atomic.replacing(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(r.as_csv())
    return path


@dataclass(frozen=True)
class Dataset:
    """A probe dataset in memory: features X (n x 4), labels y (1 = collapsed), materials."""

    X: np.ndarray
    y: np.ndarray
    materials: np.ndarray
    params: dict[str, np.ndarray]
    source: str
    sha256: str

    def __len__(self) -> int:
        return len(self.y)


def read_dataset(path: str | Path) -> Dataset:
    """Read and check a probe CSV.

    Raises:
        DatasetError: a missing file, a missing column, an empty cell, a value that is not a
            number, a NaN or an infinity, a label other than 0/1, or no rows; one line naming
            the file, the column and (for a bad value) the line.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e.strerror or e}") from None
    text = raw.decode("utf-8", errors="replace")
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    for col in COLUMNS:
        if col not in header:
            raise DatasetError(f"{path}: missing column {col!r}")
    numeric = (*FEATURE_NAMES, *PARAM_NAMES)
    values: dict[str, list[float]] = {c: [] for c in numeric}
    labels: list[int] = []
    mats: list[str] = []
    for lineno, row in enumerate(reader, start=2):
        for col in COLUMNS:
            if row.get(col) is None or not str(row[col]).strip():
                raise DatasetError(f"{path}:{lineno}: column {col!r}: empty value")
        mats.append(row["material"].strip())
        if row["collapsed"].strip() not in ("0", "1"):
            raise DatasetError(
                f"{path}:{lineno}: column 'collapsed': {row['collapsed']!r} is not 0 or 1"
            )
        labels.append(int(row["collapsed"]))
        for col in numeric:
            try:
                v = float(row[col])
            except ValueError:
                raise DatasetError(
                    f"{path}:{lineno}: column {col!r}: {row[col]!r} is not a number"
                ) from None
            if not math.isfinite(v):
                raise DatasetError(f"{path}:{lineno}: column {col!r}: {row[col]} (not finite)")
            values[col].append(v)
    if not labels:
        raise DatasetError(f"{path}: no rows")
    X = np.array([values[c] for c in FEATURE_NAMES], dtype=float).T
    return Dataset(
        X=X,
        y=np.array(labels, dtype=int),
        materials=np.array(mats),
        params={c: np.array(values[c]) for c in PARAM_NAMES},
        source=str(path),
        sha256=hashlib.sha256(raw).hexdigest(),
    )


def counts(rows: list[ProbeRow]) -> dict[str, dict[str, int]]:
    """Per material: how many probes, how many collapsed."""
    out: dict[str, dict[str, int]] = {}
    for r in rows:
        c = out.setdefault(r.params.material, {"probes": 0, "collapsed": 0})
        c["probes"] += 1
        c["collapsed"] += int(r.collapsed)
    return dict(sorted(out.items()))
