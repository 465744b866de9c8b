"""The run result (`result.json`, DESIGN.md §5) and writing a run directory all-or-nothing."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from bt_probe.errors import RunError

OUTCOMES = ("crossed", "stopped", "fell", "timeout", "fault")


@dataclass
class Alert:
    """Something the paper watched for: force limit, workspace, over-torque, fall."""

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


def prepare_out_dir(out: Path) -> None:
    """Refuse an output directory that holds something other than an earlier run."""
    if out.exists() and not out.is_dir():
        raise RunError(f"{out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / "result.json").exists():
        raise RunError(f"{out}: not empty and not a bt_probe run directory; choose another --out")


def write_run(out: Path, files: dict[str, Any]) -> Path:
    """Write `files` (name -> JSON-able data) into `out` at once: into a sibling temporary
    directory first, then swapped in, so a crash never leaves a half-written run."""
    prepare_out_dir(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; a run directory is not
    try:
        for name, data in files.items():
            (tmp / name).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out / "result.json"
