"""One measurement of bench_speed, in an interpreter that sees one version of bt_probe.

`python -S bench/speed_probe.py PART REPEATS` (bench_speed sets PYTHONPATH to the version)
prints one line, RESULT followed by JSON. PART is walk, tree, svm or pybullet.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from typing import Any


def walk(repeats: int) -> dict[str, Any]:
    """Kinematic experiment-a walks after a warm-up walk (imports, the SVM model)."""
    from bt_probe.run.runner import RunSpec, run

    spec = RunSpec(testbed="experiment-a")
    run(spec, progress=False)
    walls, ticks, result = [], 0, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result, record = run(spec, progress=False)
        walls.append(time.perf_counter() - t0)
        ticks = len(record["ticks"]["statuses"])
    assert result is not None
    return {
        "wall_s": walls,
        "median_wall_s": statistics.median(walls),
        "ticks": ticks,
        "outcome": result.outcome,
        "sim_time_s": result.sim_time_s,
    }


def svm(repeats: int) -> dict[str, Any]:
    """The shipped SVM's decision on every shipped probe's features, timed per probe."""
    import numpy as np

    from bt_probe.collapse.dataset import read_dataset
    from bt_probe.collapse.profile import ProbeProfile
    from bt_probe.collapse.svm import load
    from bt_probe.files.resources import data_dir

    class Row(ProbeProfile):
        """A profile whose features are a dataset row."""

        def __init__(self, row: np.ndarray) -> None:
            super().__init__()
            self.row = row

        def features(self) -> np.ndarray:
            return self.row

    detector = load()
    files = ("probes.csv", "probes_pybullet.csv")
    X = np.vstack([read_dataset(data_dir("probes") / f).X for f in files])
    profiles = [Row(row) for row in X]
    decisions = [detector.decide(p) for p in profiles]  # also the warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for p in profiles:
            detector.decide(p)
        times.append(1e6 * (time.perf_counter() - t0) / len(profiles))
    return {
        "probes": len(profiles),
        "decide_us": times,
        "median_decide_us": statistics.median(times),
        "decisions": [int(d.collapsed) for d in decisions],
        "probabilities": [d.probability for d in decisions],
    }


def main() -> None:
    part, repeats = sys.argv[1], int(sys.argv[2])
    if part == "walk":
        out = walk(repeats)
    elif part == "svm":
        out = svm(repeats)
    elif part == "tree":
        import bench_tree

        out = bench_tree.tick_costs()
    elif part == "pybullet":
        import bench_pybullet

        out = bench_pybullet.overhead("experiment-a")
    else:
        raise SystemExit(f"unknown part {part!r}")
    print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
