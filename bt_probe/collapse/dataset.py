"""Probe datasets for the collapse classifier: the CSV format, its checks, and the sampling plan.

One row per probe: which material it pushed on, whether the ground truth saw it collapse, the
features the detectors use (`bt_probe.collapse.features`: the paper's four and `give_way`)
and the randomised parameters of that probe (how the material's numbers were scaled, the
target force, the noise put on the torque-derived force, and where the probed region lies
against the foot). `read_dataset` refuses a file with a missing column, an empty cell or a
NaN, with one line naming the file and the column.

Edge probes: a share of the plan (`edge_share`) pushes with the foot near an edge of the
region instead of on its centre, from just over the edge (part of the disc foot on the
region, the rest on the wooden platform beside it) to just inside it: the partial support a
walk meets where a foothold lands on a patch's rim. `region_dx`, `region_dy` are the
region's centre relative to the probe point (0, 0: a centred probe).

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

from bt_probe.collapse.features import FEATURE_NAMES, GIVE_WAY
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
    "region_dx",
    "region_dy",
)

#: The give-way rule's verdict on the probe as sensed (`bt_probe.collapse.give_way`, with the
#: probe's noise declared, as a calibrated robot declares its own): 1 gave way.
RULE = "gave_way"

COLUMNS = ("material", "collapsed", *FEATURE_NAMES, RULE, *PARAM_NAMES)

#: How far the material's numbers are scaled either way (uniform on [1 - s, 1 + s]).
SCALE_SPREAD = 0.3
#: The probe's target force is drawn uniformly from this range (N): Table I's 22-60 N averages.
TARGET_FORCE_RANGE = (20.0, 60.0)
#: The standard deviation of the noise on the force samples is drawn from [0, this] (N).
NOISE_MAX = 1.5
#: The side of the square region a probe pushes on (m).
PROBE_REGION_SIZE = 0.16
#: Where an edge probe's foot centre lies, inside the region's edge (m; negative: outside
#: it). The hexapod's foot is a 15 mm disc: -10 mm puts a 5 mm sliver of it on the region,
#: +20 mm all of it, 5 mm from the edge.
EDGE_INSETS = (-0.01, -0.005, 0.0, 0.005, 0.01, 0.015, 0.02)
#: The share of probes the `classifier dataset` command makes edge probes by default.
EDGE_SHARE = 0.3
#: The unit directions from the probe point to an edge probe's region centre: the foot is
#: then at the region's back, front, right or left edge.
EDGE_DIRECTIONS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))


#: Columns a dataset made by an earlier bt_probe lacks, and what to do about it.
LATER_COLUMNS = {
    c: " (a dataset made before edge probes and the give_way feature: make it again with "
    "`bt-probe classifier dataset`)"
    for c in (GIVE_WAY, "gave_way", "region_dx", "region_dy")
}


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
    #: the probed region's centre relative to the probe point (m; 0, 0: centred)
    region_dx: float = 0.0
    region_dy: float = 0.0

    @property
    def edge_inset(self) -> float | None:
        """How far inside the region's nearest edge the foot centre is (m), None if centred."""
        if self.region_dx == 0.0 and self.region_dy == 0.0:
            return None
        return PROBE_REGION_SIZE / 2 - max(abs(self.region_dx), abs(self.region_dy))


@dataclass(frozen=True)
class ProbeRow:
    """One generated probe: its parameters, its ground-truth label, its features and whether
    the give-way rule saw the ground give way under it."""

    params: ProbeParams
    collapsed: bool
    features: tuple[float, ...]
    gave_way: bool = False

    def as_csv(self) -> dict[str, str]:
        p = asdict(self.params)
        row = {"material": self.params.material, "collapsed": str(int(self.collapsed))}
        row.update({n: f"{v:.6g}" for n, v in zip(FEATURE_NAMES, self.features, strict=True)})
        row[RULE] = str(int(self.gave_way))
        row.update({n: f"{p[n]:.6g}" for n in PARAM_NAMES})
        return row


def sample_plan(
    n: int, seed: int, materials: tuple[str, ...] = PAPER_MATERIALS, edge_share: float = 0.0
) -> list[ProbeParams]:
    """`n` probes, the materials taking turns (as even as `n` allows), parameters seeded;
    each is an edge probe with probability `edge_share` (at one of `EDGE_INSETS`, towards
    one of `EDGE_DIRECTIONS`).

    The edge geometry is drawn from a stream of its own, so the rest of the plan is the same
    for any `edge_share`: with 0 it is the plan the datasets before edge probes were made by.
    """
    if n < 1:
        raise DatasetError(f"--n must be at least 1 (got {n})")
    if not 0.0 <= edge_share <= 1.0:
        raise DatasetError(f"--edge-share must be between 0 and 1 (got {edge_share})")
    rng = np.random.default_rng(seed)
    edges = np.random.default_rng([seed, 1])
    names = [materials[i % len(materials)] for i in range(n)]
    rng.shuffle(names)
    lo, hi = 1.0 - SCALE_SPREAD, 1.0 + SCALE_SPREAD
    plan = []
    for name in names:
        dx = dy = 0.0
        if edges.uniform() < edge_share:
            ux, uy = EDGE_DIRECTIONS[int(edges.integers(len(EDGE_DIRECTIONS)))]
            reach = PROBE_REGION_SIZE / 2 - EDGE_INSETS[int(edges.integers(len(EDGE_INSETS)))]
            dx, dy = ux * reach + 0.0, uy * reach + 0.0
        plan.append(
            ProbeParams(
                material=str(name),
                stiffness_scale=float(rng.uniform(lo, hi)),
                strength_scale=float(rng.uniform(lo, hi)),
                damping_scale=float(rng.uniform(lo, hi)),
                target_force=float(rng.uniform(*TARGET_FORCE_RANGE)),
                noise_n=float(rng.uniform(0.0, NOISE_MAX)),
                noise_seed=int(rng.integers(0, 2**31 - 1)),
                region_dx=dx,
                region_dy=dy,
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
    """A probe dataset in memory: features X (n x `N_FEATURES`, in `FEATURE_NAMES` order),
    labels y (1 = collapsed), materials, and the give-way rule's verdicts (1 = gave way)."""

    X: np.ndarray
    y: np.ndarray
    materials: np.ndarray
    params: dict[str, np.ndarray]
    source: str
    sha256: str
    gave_way: np.ndarray

    def __len__(self) -> int:
        return len(self.y)

    @property
    def edge(self) -> np.ndarray:
        """True for each edge probe (the foot near the region's edge, not on its centre)."""
        return (self.params["region_dx"] != 0.0) | (self.params["region_dy"] != 0.0)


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
            hint = LATER_COLUMNS.get(col, "")
            raise DatasetError(f"{path}: missing column {col!r}{hint}")
    numeric = (*FEATURE_NAMES, *PARAM_NAMES)
    values: dict[str, list[float]] = {c: [] for c in numeric}
    labels: list[int] = []
    rule: list[int] = []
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
        if row[RULE].strip() not in ("0", "1"):
            raise DatasetError(f"{path}:{lineno}: column {RULE!r}: {row[RULE]!r} is not 0 or 1")
        rule.append(int(row[RULE]))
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
        gave_way=np.array(rule, dtype=int),
    )


def counts(rows: list[ProbeRow]) -> dict[str, dict[str, int]]:
    """Per material: how many probes, how many collapsed."""
    out: dict[str, dict[str, int]] = {}
    for r in rows:
        c = out.setdefault(r.params.material, {"probes": 0, "collapsed": 0})
        c["probes"] += 1
        c["collapsed"] += int(r.collapsed)
    return dict(sorted(out.items()))
