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
from bt_probe.run.experiments.a import experiment_a
from bt_probe.run.experiments.b import REGIONS, experiment_b
from bt_probe.run.experiments.c import experiment_c
from bt_probe.run.experiments.common import PAPER, START_JITTER, Progress, Settings


def run_experiment(
    name: str,
    s: Settings,
    out: Path,
    jitter: float = START_JITTER,
    progress: Progress | None = None,
    regions: Collection[str] = REGIONS,
) -> dict[str, Any]:
    """Run experiment A, B or C; writes DIR/summary.json and DIR/summary.md. `jitter` (m) is
    A's seeded start jitter; `regions` are B's regions to walk."""
    if name == "A":
        return experiment_a(s, out, jitter, progress)
    if name == "B":
        return experiment_b(s, out, progress, regions)
    if name == "C":
        return experiment_c(s, out, progress)
    raise RunError(f"unknown experiment {name!r} (A, B or C)")


__all__ = ["PAPER", "Settings", "run_experiment"]
