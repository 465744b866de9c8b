"""The public API (`import bt_probe`) as docs/python-api.md shows it, examples run as written."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from py_trees.common import Status

import bt_probe
from bt_probe.behaviours import probing
from bt_probe.behaviours.manoeuvres import Walker
from bt_probe.testing import Ticker, blackboard, make_robot

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python-api.md"
EXAMPLES = ROOT / "docs" / "examples"


def _code_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("example", ["python_api.py", "probe_two_points.py"])
def test_the_doc_shows_each_example_as_it_is(example: str) -> None:
    assert (EXAMPLES / example).read_text(encoding="utf-8") in _code_blocks(DOC.read_text())


def test_python_api_example_runs_as_written(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "python_api.py")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("ProbeWalk from probe_walk.xml; ")
    # region-aware: each foothold's lead spot, 1.5 cm ahead of its point, broke its patch
    assert [line.split()[:5] for line in lines[1:3]] == [
        ["FR", "primary", "-1.5", "cm", "behind"],
        ["FR", "alternative", "-1.5", "cm", "behind"],
    ]
    assert [line.split()[5] for line in lines[1:3]] == ["collapsed", "collapsed"]
    assert lines[3].startswith("footholds:")
    written = Path(lines[-1].removeprefix("written to "))
    assert sorted(p.name for p in written.iterdir()) == [
        "record.json", "result.json", "series.npz", "ticks.json"
    ]  # fmt: skip


def test_import_is_light_and_every_public_name_resolves() -> None:
    code = (
        "import sys, bt_probe; "
        "heavy = [m for m in ('numpy', 'scipy', 'sklearn', 'pybullet') if m in sys.modules]; "
        "print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stderr
    for name in bt_probe.__all__:
        assert getattr(bt_probe, name) is not None, name
    assert set(bt_probe.__all__) <= set(dir(bt_probe))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = bt_probe.nothing  # type: ignore[attr-defined]


# -- a behaviour of ProbeStep's pieces (docs/examples/probe_two_points.py) --------------------


def _probe_two_points() -> type:
    spec = importlib.util.spec_from_file_location(
        "probe_two_points", EXAMPLES / "probe_two_points.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ProbeTwoPoints


def test_two_point_probe_is_thirty_lines_of_pieces() -> None:
    text = (EXAMPLES / "probe_two_points.py").read_text(encoding="utf-8")
    body = text[text.index("class ProbeTwoPoints") :]
    assert len([line for line in body.splitlines() if line.strip()]) <= 30
    assert "ProbeStep" not in body.replace("ProbeStep's", "")  # composed, not subclassed


def _ready(testbed: str | Path) -> tuple[bt_probe.Robot, object]:
    """Stand up on `testbed` and step BR and MR, as the forward gait does before FR probes."""
    from bt_probe.behaviours import NonProbeStep
    from bt_probe.testing import run_to_end

    robot, ledger, _ = make_robot(str(testbed))
    for leg in ("BR", "MR"):
        assert run_to_end(NonProbeStep(leg=leg), robot).status == Status.SUCCESS
    return robot, ledger


def test_two_point_probe_probes_behind_then_on_the_foothold_and_stands() -> None:
    ProbeTwoPoints = _probe_two_points()
    robot, ledger = _ready("flat")
    i = robot.index("FR")
    target = probing.probe_target(Walker(robot, ledger), "FR")
    t = Ticker(ProbeTwoPoints(leg="FR"), robot)
    t.run(10_000)
    assert t.status == Status.SUCCESS, t.root.feedback_message
    first, second = blackboard("probes")
    assert first.outcome == second.outcome == "held"
    assert second.x - first.x == pytest.approx(0.02, abs=1e-4) and second.t_start > first.t_end
    assert robot.stance[i] and np.allclose(robot.feet[i, :2], target, atol=1e-6)
    standing = ledger.footholds[ledger.on["FR"]]
    assert standing.limit == pytest.approx(min(first.features[0], second.features[0]), abs=1e-3)
    assert min(m for m in t.margins if m is not None) > 0.0


def test_two_point_probe_refuses_a_foothold_whose_near_part_gives_way(tmp_path: Path) -> None:
    ProbeTwoPoints = _probe_two_points()
    robot, ledger = _ready("flat")
    target = probing.probe_target(Walker(robot, ledger), "FR")
    near = target[0] - 0.03  # a 3 cm styrofoam strip under the first push, clear of the second
    flat = (ROOT / "bt_probe" / "data" / "testbeds" / "flat.toml").read_text(encoding="utf-8")
    testbed = tmp_path / "strip.toml"
    testbed.write_text(
        flat.replace('name = "flat"', 'name = "strip"')
        + f'\n[[region]]\nname = "strip"\nx = {near}\ny = {target[1]}\nsize_x = 0.03\n'
        'size_y = 0.06\nmaterial = "styrofoam"\n',
        encoding="utf-8",
    )
    robot, ledger = _ready(testbed)
    t = Ticker(ProbeTwoPoints(leg="FR"), robot)
    t.run(10_000)
    assert t.status == Status.FAILURE
    (only,) = blackboard("probes")
    assert only.outcome == "collapsed" and only.x == pytest.approx(target[0] - 0.02, abs=1e-4)
    assert not robot.stance[robot.index("FR")]  # lifted clear: no weight on the foothold
    truth = robot.backend.truth()
    assert [c.probing for c in truth.collapses] == [True] and truth.fell is None
