"""Drawing trees: every format from every shipped tree, and a status-coloured picture of a run."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bt_probe.bt.render import STATUS_COLOURS, RenderError, render_file
from bt_probe.files import resources
from bt_probe.run.result import run_files, write_run
from bt_probe.run.runner import RunSpec, run

TREES = resources.shipped_names("trees")
MAGIC = {"svg": b"<svg", "png": b"\x89PNG\r\n\x1a\n", "pdf": b"%PDF-"}

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz's dot missing")


@needs_dot
@pytest.mark.parametrize("tree", TREES)
@pytest.mark.parametrize("fmt", ["svg", "png", "pdf"])
def test_every_shipped_tree_renders(tree: str, fmt: str, tmp_path: Path) -> None:
    out = tmp_path / f"{tree}.{fmt}"
    render_file(tree, out, fmt)
    data = out.read_bytes()
    assert MAGIC[fmt] in data[:400]
    assert len(data) > 2000
    assert not list(tmp_path.glob(".*partial"))


@pytest.mark.parametrize("tree", TREES)
def test_dot_and_text_name_every_node(tree: str, tmp_path: Path) -> None:
    dot = render_file(tree, None, "dot")
    text = render_file(tree, None, "text")
    assert dot.startswith("digraph")
    assert "cluster_" in dot or tree == "plain_walk"  # SubTrees are drawn as clusters
    for name in ("NextSwingLeg", "NonProbeStep", "GoalReached"):
        assert name in dot and name in text
    if tree != "plain_walk":
        assert "foothold = alternative" in dot  # ports are shown
        assert "swing_leg" in dot  # and the blackboard key they use


@needs_dot
def test_status_png_of_a_real_run(tmp_path: Path) -> None:
    result, record = run(RunSpec(tree="probe_walk", testbed="double-collapse"), progress=False)
    ticks = record["ticks"]
    run_dir = tmp_path / "run"
    write_run(run_dir, run_files(result.to_dict(), record))
    statuses = ticks["statuses"]
    # The last tick: StopOnSecondCollapse has just failed, so the walk fails.
    dot = render_file("probe_walk", None, "dot", status_dir=run_dir)
    assert "FAILURE" in dot and "#f08c8c" in dot
    # Some tick while a probe is running shows RUNNING (yellow) nodes.
    running = next(i for i, row in enumerate(statuses) if "R" in row)
    dot = render_file("probe_walk", None, "dot", status_dir=run_dir, tick=running)
    assert "RUNNING" in dot and "#ffd966" in dot
    out = tmp_path / "status.png"
    render_file("probe_walk", out, "png", status_dir=run_dir, tick=len(statuses) // 2)
    assert out.read_bytes().startswith(MAGIC["png"])
    with pytest.raises(RenderError, match="--tick"):
        render_file("probe_walk", None, "dot", status_dir=run_dir, tick=len(statuses) + 5)
    with pytest.raises(RenderError, match="different tree"):
        render_file("plain_walk", None, "dot", status_dir=run_dir)


def test_render_errors_are_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "bt_probe",
            "render",
            "probe_walk",
            "--status",
            str(tmp_path / "nowhere"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "nowhere" in proc.stderr


def test_groot2_style_file_runs_on_the_kinematic_robot() -> None:
    path = Path(__file__).parent / "data" / "trees" / "groot2_walk.xml"
    result, record = run(RunSpec(tree=str(path), testbed="experiment-a"), progress=False)
    assert result.outcome == "crossed", record["reason"]
    assert result.collapses_detected == result.collapses_encountered == 3
    assert json.loads(json.dumps(result.to_dict()))["tree"] == str(path)


@needs_dot
def test_a_failed_child_keeps_its_colour_while_its_fallback_runs(tmp_path: Path) -> None:
    """At a tick where the Fallback is trying the alternative, "probe primary" (which failed
    earlier in the same activation, and which py_trees has reset to INVALID) is drawn as
    FAILURE, as Groot2 shows it; blackboard keys are drawn only on request."""
    result, record = run(RunSpec(tree="probe_walk", testbed="double-collapse"), progress=False)
    ticks = record["ticks"]
    run_dir = tmp_path / "run"
    write_run(run_dir, run_files(result.to_dict(), record))
    names = ticks["nodes"]
    primary, alternative = names.index("probe primary"), names.index("probe alternative")
    k = next(i for i, row in enumerate(ticks["statuses"]) if row[alternative] == "R")
    assert ticks["statuses"][k][primary] == "-"  # what py_trees itself says
    dot = render_file("probe_walk", None, "dot", status_dir=run_dir, tick=k)
    line = next(x for x in dot.splitlines() if "<B>probe primary</B>" in x)
    assert "FAILURE" in line and STATUS_COLOURS["F"] in line
    # before the primary's probe had run in this walk, it is not ticked
    first = next(i for i, row in enumerate(ticks["ticked"]) if row[primary] == "x")
    dot = render_file("probe_walk", None, "dot", status_dir=run_dir, tick=first - 1)
    line = next(x for x in dot.splitlines() if "<B>probe primary</B>" in x)
    assert "not ticked" in line
    assert "key_" not in dot
    assert "key_swing_leg" in render_file("probe_walk", None, "dot", keys=True)
