"""Hardware in the loop: the servo backend walks the simulated robot through the emulator.

Two processes, as on the robot: `bt-probe emulate --physics pybullet` serves 30 emulated
MX-106 servos on a pty whose joints are the PyBullet hexapod's (one control period of physics
per goal-position sync write), and `bt-probe run --backend servo --port PTY` walks
experiment-a over the real dynamixel-sdk. The emulator's ground truth (collapses, falls) is
written on exit and checked against the walk's probe records; the outcome must be the one
`--backend pybullet` gives. About two minutes of wall time.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from dxl_helpers import start_emulator, stop_emulator

from bt_probe.run.runner import RunSpec, run
from bt_probe.walk.records import ProbeRecord

#: The paper's walk: the servo path does not depend on the tree, and this is the walk that
#: crosses experiment-a on physics with no alert. The region-aware probe_walk raises one
#: force-limit alert there (MR carries 48-50 N on a foothold tested to 47.7 N, between FR's
#: last pushes): issue 13, open.
TREE = "paper_walk"


def _detected(collapse: dict, probes: list[ProbeRecord]) -> bool:
    leg, time = collapse["leg"], collapse["time"]
    return any(p.leg == leg and p.collapsed and p.spans(time) for p in probes)


@pytest.mark.slow
def test_servo_backend_crosses_experiment_a_through_the_physics_emulator(tmp_path: Path):
    truth_file = tmp_path / "truth.json"
    proc, pty = start_emulator(
        "--physics", "pybullet", "--testbed", "experiment-a", "--truth-out", str(truth_file)
    )
    try:
        walk = subprocess.run(
            [
                str(Path(sys.executable).parent / "bt-probe"), "run", TREE,
                "--backend", "servo", "--port", pty, "--testbed", "experiment-a",
                # this machine is shared: generous bus timeouts, a watchdog over the worst
                # cycle (a robot keeps the defaults, 10 ms and 100 ms)
                "--bus-margin-ms", "80", "--bus-watchdog-ms", "1000",
                "--out", str(tmp_path / "run"), "--no-progress",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )  # fmt: skip
    finally:
        stop_emulator(proc)
    assert walk.returncode == 0, walk.stderr
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    record = json.loads((tmp_path / "run" / "record.json").read_text())
    truth = json.loads(truth_file.read_text())

    assert result["backend"] == "servo" and result["outcome"] == "crossed", record["reason"]
    assert result["alerts"] == []
    assert truth["fell"] is None
    # every collapse the physics saw happened under a probe that said so
    assert len(truth["collapses"]) == 3
    assert all(c["probing"] for c in truth["collapses"])
    probes = [ProbeRecord.from_json(p) for p in record["probes"]]
    assert all(_detected(c, probes) for c in truth["collapses"]), truth["collapses"]

    # the same outcome as the PyBullet backend driven directly
    direct, direct_record = run(
        RunSpec(tree=TREE, backend="pybullet", testbed="experiment-a"), False
    )
    assert direct.outcome == result["outcome"]
    assert direct.steps == result["steps"] and direct.probes == result["probes"]
    assert direct.collapses_detected == len(truth["collapses"])
    assert [p["outcome"] for p in direct_record["probes"]] == [
        p["outcome"] for p in record["probes"]
    ]
