"""The command line as a user meets it: one-line errors, exit code 2, nothing left half-written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"

BROKEN_ROBOTS = {
    "broken_missing_key.toml": "leg[1].joint[1].upper: missing required key",
    "broken_wrong_type.toml": "body.length: expected a number",
    "broken_unknown_key.toml": "motion.body_sped: unknown key",
    "broken_lower_above_upper.toml": "leg[2].joint[1].lower",
}
BROKEN_TESTBEDS = {
    "missing_goal.toml": "goal_x: missing required key",
    "wrong_type_length.toml": "length: expected a number",
    "unknown_material.toml": "region[1].material: unknown material 'foam'",
    "region_off_platform.toml": "region[0]: off the platform",
}


def bt_probe(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run the CLI as a user would, in its own process."""
    return subprocess.run(
        [sys.executable, "-m", "bt_probe", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("name", sorted(BROKEN_ROBOTS))
def test_broken_robot_file_is_one_line_exit_2_and_no_run_dir(name: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = bt_probe(
        "run",
        "--robot",
        str(DATA / "robots" / name),
        "--testbed",
        "flat",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert_one_line_error(proc, name, BROKEN_ROBOTS[name])
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", sorted(BROKEN_TESTBEDS))
def test_broken_testbed_file_is_one_line_exit_2_and_no_run_dir(name: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = bt_probe(
        "run", "--testbed", str(DATA / "testbeds" / name), "--out", str(out), cwd=tmp_path
    )
    assert_one_line_error(proc, name, BROKEN_TESTBEDS[name])
    assert not out.exists()


def test_unknown_names_are_one_line_errors(tmp_path: Path) -> None:
    assert_one_line_error(
        bt_probe("run", "--testbed", "nowhere", "--out", "r", cwd=tmp_path), "nowhere", "shipped"
    )
    assert_one_line_error(
        bt_probe("run", "no_such_tree", "--out", "r", cwd=tmp_path), "no_such_tree"
    )
    assert_one_line_error(bt_probe("run", "--backend", "warp", "--out", "r", cwd=tmp_path), "warp")
    assert_one_line_error(bt_probe("run", "--seed", "x", cwd=tmp_path), "seed")
    assert not (tmp_path / "r").exists()


def test_out_dir_that_is_not_a_run_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "precious"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    proc = bt_probe("run", "--testbed", "flat", "--out", str(out), cwd=tmp_path)
    assert_one_line_error(proc, "precious")
    assert (out / "thesis.tex").read_text() == "keep me"


def test_run_writes_result_and_summary_line(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = bt_probe(
        "run", "--testbed", "double-collapse", "--out", str(out), "--seed", "3", cwd=tmp_path
    )
    assert proc.returncode == 1, proc.stderr  # exit status 1: stopped, safely
    assert proc.stdout.startswith("stopped:"), proc.stdout
    assert str(out / "result.json") in proc.stdout
    result = json.loads((out / "result.json").read_text())
    assert result["outcome"] == "stopped"
    assert result["seed"] == 3
    assert result["testbed"] == "double-collapse"
    assert json.loads((out / "record.json").read_text())["final_stability_margin_m"] > 0
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "run"]
    assert leftovers == []
