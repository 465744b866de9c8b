"""The paper's experiments (Sec. VII) as commands: many runs, one summary beside the paper's.

- A: walking on collapsible terrain (experiment-a): crossings, collapses detected of
  encountered, alerts, stability margins. Paper: 5/5, mean margin 15.1 cm. Where the backend
  has contact ground truth, one more walk of run 0's spec compares the estimated foot loads
  (`robot.loads`, from joint torques) with the true ones each tick: the median absolute error
  per leg while it stands, against a bound of 5 % of body weight.
- B: one collapsible balsa region met at different points of the probing stride
  (s = 30, d = 5, t = 7 cm), k drawn uniformly in each region: successful traversals per
  region I, II, III (crossed, no collapse missed, no alert). Paper: 5/5, 1/5, 5/5.
- C: the four gait/stance combinations on flat ground, probing at each front step: mean probe
  force and CoM-to-probe distance per side. Paper: Table I.

Each run's result.json and record.json are kept under DIR/runs/; the generated testbeds of
B and C are written as TOML beside them, so every run can be repeated by hand.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any

from bt_probe.errors import RunError
from bt_probe.files import atomic
from bt_probe.run.experiments.a import experiment_a
from bt_probe.run.experiments.b import REGIONS, experiment_b
from bt_probe.run.experiments.c import experiment_c
from bt_probe.run.experiments.common import PAPER, START_JITTER, Progress, Settings
from bt_probe.run.report.per_run import DEFAULT_POLICY, reports_markdown, write_reports


def run_experiment(
    name: str,
    s: Settings,
    out: Path,
    jitter: float = START_JITTER,
    progress: Progress | None = None,
    regions: Collection[str] = REGIONS,
    reports: str = DEFAULT_POLICY,
) -> dict[str, Any]:
    """Run experiment A, B or C; writes DIR/summary.json and DIR/summary.md. `jitter` (m) is
    A's seeded start jitter; `regions` are B's regions to walk; `reports` which runs get a
    report.html (`bt_probe.run.report.per_run`), linked from the summary."""
    if name == "A":
        summary = experiment_a(s, out, jitter, progress)
    elif name == "B":
        summary = experiment_b(s, out, progress, regions)
    elif name == "C":
        summary = experiment_c(s, out, progress)
    else:
        raise RunError(f"unknown experiment {name!r} (A, B or C)")
    run_dirs = sorted((out / "runs").iterdir()) if (out / "runs").is_dir() else []
    written = write_reports(run_dirs, reports, out)
    summary["reports"] = [p.relative_to(out).as_posix() for p in written]
    atomic.write_json(out / "summary.json", summary)
    md = (out / "summary.md").read_text(encoding="utf-8").rstrip("\n").split("\n")
    atomic.write_text(
        out / "summary.md", "\n".join(md + reports_markdown(out, written, reports)) + "\n"
    )
    return summary


__all__ = ["PAPER", "Settings", "run_experiment"]
