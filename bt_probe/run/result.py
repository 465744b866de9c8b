"""The run result (`result.json`, DESIGN.md §5) and writing a run directory all-or-nothing."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from bt_probe.errors import BtProbeError
from bt_probe.files import atomic
from bt_probe.run.series import save_series

OUTCOMES = ("crossed", "stopped", "fell", "timeout", "fault")


@dataclass
class Alert:
    """Something the paper watched for: `force_limit` (a stance foot's load over its
    foothold's limit, N), `workspace` (an IK miss, m), `over_torque` (a joint's calibrated
    torque at its effort limit, N·m), `fall`; and `fault` (the robot stopped being safe)."""

    kind: str
    time_s: float
    leg: str | None
    value: float | None
    limit: float | None


@dataclass
class RunResult:
    """Exactly the fields of result.json."""

    outcome: str
    distance_m: float
    steps: int
    probes: int
    collapses_encountered: int | None
    #: true collapses whose foothold test rejected the foothold for a collapse (the push that
    #: broke one, or a later spot of the same test, said collapsed); how, in record.json's
    #: collapses ("detected": "push" | "test" | null)
    collapses_detected: int | None
    min_stability_margin_m: float | None
    mean_stability_margin_m: float | None
    alerts: list[Alert] = field(default_factory=list)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    seed: int = 0
    tree: str = ""
    testbed: str = ""
    backend: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunResult:
        """The result a `to_dict` (or a result.json) holds."""
        fields = {**data, "alerts": [Alert(**a) for a in data.get("alerts", [])]}
        return cls(**fields)


def collapses_detected_at_push(record: dict[str, Any]) -> int | None:
    """Of a record's collapses, how many the very push that broke them said collapsed (None:
    no ground truth, or a record written before detections were told apart)."""
    events = record.get("collapses")
    if events is None or any("detected" not in e for e in events):
        return None
    return sum(1 for e in events if e["detected"] == "push")


def read_run_file(path: Path) -> Any:
    """One JSON file of a run directory; a one-line BtProbeError when it is missing or broken."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BtProbeError(f"{path.parent}: not a run directory (no {path.name})") from None
    except (OSError, json.JSONDecodeError) as e:
        raise BtProbeError(f"{path}: a broken run file ({e})") from None


def run_files(result: dict[str, Any], record: dict[str, Any]) -> dict[str, Any]:
    """A run directory's files from a result and the runner's record, whose per-tick parts
    ("ticks", "series") become ticks.json and series.npz beside record.json."""
    record = dict(record)
    ticks, series = record.pop("ticks", None), record.pop("series", None)
    files: dict[str, Any] = {"result.json": result, "record.json": record}
    if ticks is not None:
        files["ticks.json"] = ticks
    if series is not None:
        files["series.npz"] = series
    return files


def write_run(out: Path, files: dict[str, Any]) -> Path:
    """Write `files` into `out` at once: into a sibling temporary directory first, then
    swapped in, so a crash never leaves a half-written run. A `.json` name gets its data as
    JSON, a `.npz` name its arrays (`series.save_series`); any other name (a testbed's TOML
    beside the run) gets its text as it is."""
    atomic.claim_dir(out, "result.json", "run", force=True)  # never a directory of other things
    with atomic.directory(out) as tmp:
        for name, data in files.items():
            if name.endswith(".npz"):
                save_series(tmp / name, data)
                continue
            text = atomic.json_text(data) if name.endswith(".json") else str(data)
            (tmp / name).write_text(text, encoding="utf-8")
    return out / "result.json"
