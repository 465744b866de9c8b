"""What the paper's experiments share: its figures, the run settings, running and writing runs,
and the small formatting of their summaries.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.errors import BtProbeError, RunError
from bt_probe.files import atomic
from bt_probe.model.testbed import Testbed, testbed_toml
from bt_probe.run.engine import Engine, EngineSpec, TaskError
from bt_probe.run.result import RunResult, collapses_detected_at_push, run_files, write_run
from bt_probe.run.runner import RunSpec, run

PAPER: dict[str, Any] = {
    "A": {"crossed": "5/5", "mean_stability_margin_cm": 15.1, "alerts": 0},
    "B": {"I": "5/5", "II": "1/5", "III": "5/5", "s_cm": 30, "d_cm": 5, "t_cm": 7},
    "C": {  # Table I: probe force (N) and CoM-to-probe distance (cm), left / right
        "forward symmetric": {"force": (47.80, 34.97), "distance": (44.7, 54.1)},
        "forward asymmetric": {"force": (60.44, 58.27), "distance": (47.0, 47.4)},
        "backward symmetric": {"force": (31.50, 21.92), "distance": (50.8, 56.2)},
        "backward asymmetric": {"force": (38.06, 31.23), "distance": (52.9, 53.1)},
    },
}


@dataclass(frozen=True)
class Settings:
    """What every experiment run shares."""

    backend: str = "kinematic"
    robot: str = "hexapod"
    tree: str = "probe_walk"
    seed: int = 0
    runs: int = 5
    max_time: float = 1200.0
    #: The backend's settings (its OPTIONS), the same for every run, as (name, value) pairs.
    backend_options: tuple[tuple[str, Any], ...] = ()
    #: Where the runs are walked: here, or on Dask (`--workers`, `--scheduler`).
    engine: EngineSpec = field(default_factory=EngineSpec)

    def spec(self, testbed: str | Testbed, run: int, **more: Any) -> RunSpec:
        """The RunSpec of run number `run` of an experiment (its seed is the base + run)."""
        return RunSpec(
            tree=self.tree,
            robot=self.robot,
            testbed=testbed,
            backend=self.backend,
            seed=self.seed + run,
            max_time=self.max_time,
            backend_options=self.backend_options,
            **more,
        )


Progress = Callable[[str], None]


def run_all(
    specs: list[tuple[str, RunSpec]], out: Path, progress: Progress | None, engine: EngineSpec
) -> list[tuple[str, RunResult, dict]]:
    """Walk every spec on the engine; write each run's directory as it comes back; the
    results in the order of `specs` (the same whichever worker walked which)."""
    results: list[tuple[str, RunResult, dict] | None] = [None] * len(specs)
    done = 0
    with Engine(engine) as eng:
        for i, answer in eng.map(walk_spec, [spec for _, spec in specs]):
            label = specs[i][0]
            if isinstance(answer, TaskError):
                raise RunError(f"{label}: {answer}")
            if "error" in answer:
                raise RunError(f"{label}: {answer['error']}")
            result, record = RunResult.from_dict(answer["result"]), answer["record"]
            write_run(out / "runs" / f"{i:03d}-{slug(label)}", run_files(answer["result"], record))
            record = {k: v for k, v in record.items() if k not in ("ticks", "series")}
            results[i] = (label, result, record)
            done += 1
            if progress:
                progress(f"[{done}/{len(specs)}] {label}")
    return [r for r in results if r is not None]


def walk_spec(spec: RunSpec) -> dict[str, Any]:
    """One experiment run (on a worker): result and record as plain data, or the error."""
    try:
        result, record = run(spec, progress=False)
    except BtProbeError as e:
        return {"error": str(e)}
    return {"result": result.to_dict(), "record": record}


def slug(text: str) -> str:
    """A directory name for a run label; signs kept as p/m ("start +0.005 -0.009" ->
    "start-p0-005-m0-009")."""
    signs = {"+": "p", "-": "m"}
    return "".join(c if c.isalnum() else signs.get(c, "-") for c in text).strip("-")


#: How far (m, in x and y) a start is jittered unless told otherwise: a few centimetres,
#: drawn from the seed, so that runs of one experiment are different walks.
START_JITTER = 0.02


def start_jitter(seed: int, n: int, amplitude: float) -> list[tuple[float, float]]:
    """`n` seeded start offsets (m), each coordinate uniform in +/- `amplitude`."""
    rng = np.random.default_rng(seed)
    return [tuple(v) for v in rng.uniform(-amplitude, amplitude, size=(n, 2))]


def detected_words(detected: int | None, met: int | None, at_push: int | None) -> str:
    """'3/3', or '3/3 (2 at the push)' where a later spot of a foothold test found what its
    push had broken (`bt_probe.run.result.collapses_detected_at_push`)."""
    text = f"{detected}/{met}"
    if at_push is not None and detected is not None and at_push < detected:
        text += f" ({at_push} at the push)"
    return text


def every_collapse_at_push(r: RunResult, record: dict[str, Any]) -> bool:
    """Whether the push that broke each collapse met said so itself."""
    at_push = collapses_detected_at_push(record)
    return at_push is not None and at_push == (r.collapses_encountered or 0)


def percent(v: float | None) -> str:
    return "–" if v is None else f"{v:.2f} %"


def rounded(v: float | None, nd: int) -> float | None:
    return None if v is None else round(v, nd)


def finish(out: Path, summary: dict[str, Any], md: list[str]) -> dict[str, Any]:
    """Write DIR/summary.json and DIR/summary.md, each whole or not at all."""
    atomic.write_json(out / "summary.json", summary)
    atomic.write_text(out / "summary.md", "\n".join(md) + "\n")
    return summary


def mean(values: Iterable[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return round(float(np.mean(v)), 4) if v else None


def cm(v: float | None, unit: bool = True) -> str:
    return "–" if v is None else f"{100 * v:.1f}" + (" cm" if unit else "")


def newtons(v: float | None) -> str:
    return "–" if v is None else f"{v:.2f}"


def pair(
    row: dict[str, Any] | tuple, field: str | None = None, fmt: Callable[[Any], str] = newtons
) -> str:
    """The "L / R" cell of a table row's `field` per side, or of a (left, right) pair."""
    if isinstance(row, dict):
        left, right = row["left"][field], row["right"][field]
    else:
        left, right = row
    return f"{fmt(left)} / {fmt(right)}"


def cm_plain(v: float | None) -> str:
    return cm(v, unit=False)


def yes_no(checks: dict[str, bool]) -> list[str]:
    return [f"- {name}: {'yes' if ok else 'NO'}" for name, ok in checks.items()]


def to_toml(doc: dict[str, Any]) -> str:
    """A testbed document as TOML, as the experiments write it beside their runs."""
    return testbed_toml(doc, "bt-probe experiment")
