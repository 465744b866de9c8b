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


# -- the front door: exit statuses, --out, light commands, help ---------------------------------


def test_exit_status_says_how_the_walk_ended(tmp_path: Path) -> None:
    fell = bt_probe("run", "plain_walk", "--testbed", "experiment-a", "--out", "f", cwd=tmp_path)
    assert fell.returncode == 3, fell.stderr  # 3: fell
    assert fell.stdout.startswith("fell:")
    crossed = bt_probe("run", "--testbed", "experiment-a", "--out", "c", cwd=tmp_path)
    assert crossed.returncode == 0, crossed.stderr  # 0: crossed (the demo's walk)
    assert crossed.stdout.startswith("crossed:")
    short = bt_probe("run", "--testbed", "flat", "--max-time", "2", "--out", "t", cwd=tmp_path)
    assert short.returncode == 4, short.stderr  # 4: timeout
    for name, outcome in (("f", "fell"), ("c", "crossed"), ("t", "timeout")):
        assert json.loads((tmp_path / name / "result.json").read_text())["outcome"] == outcome


def test_a_second_run_into_the_same_out_needs_force(tmp_path: Path) -> None:
    args = ("run", "--testbed", "double-collapse", "--out", "r")
    assert bt_probe(*args, cwd=tmp_path).returncode == 1
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    again = bt_probe(*args, "--seed", "4", cwd=tmp_path)
    line = assert_one_line_error(again, "holds an earlier run", "--force")
    assert str(Path("r")) in line
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before
    forced = bt_probe(*args, "--seed", "4", "--force", cwd=tmp_path)
    assert forced.returncode == 1, forced.stderr
    assert json.loads((tmp_path / "r" / "result.json").read_text())["seed"] == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # nothing left aside


def test_a_run_without_out_gets_a_directory_of_its_own(tmp_path: Path) -> None:
    printed = []
    for _ in range(2):
        proc = bt_probe("run", "--testbed", "double-collapse", cwd=tmp_path)
        assert proc.returncode == 1, proc.stderr
        printed.append(proc.stdout.strip().rsplit(" -> ", 1)[1])
    made = sorted((tmp_path / "runs").iterdir())
    assert len(made) == 2 and all("-probe_walk-double-collapse" in d.name for d in made)
    assert sorted(str(Path(p).parent) for p in printed) == [
        str(d.relative_to(tmp_path)) for d in made
    ]
    assert all((d / "result.json").is_file() for d in made)


def test_an_option_of_another_backend_is_a_one_line_error(tmp_path: Path) -> None:
    proc = bt_probe("run", "--port", "/dev/ttyUSB0", "--out", "r", cwd=tmp_path)
    assert_one_line_error(proc, "--port is an option of the servo backend, not kinematic")
    assert not (tmp_path / "r").exists()


LIGHT = (
    "import sys, io, contextlib\n"
    "from bt_probe.cli.main import main\n"
    "with contextlib.redirect_stdout(io.StringIO()):\n"
    "    codes = [main(['validate', 'probe_walk']), main(['nodes']),"
    " main(['render', 'probe_walk']), main(['render', 'probe_walk', '-o', 'walk.svg'])]\n"
    "heavy = [m for m in ('numpy', 'scipy', 'sklearn', 'shapely', 'pybullet', 'matplotlib',"
    " 'skops', 'dynamixel_sdk') if m in sys.modules]\n"
    "print(codes, heavy)\n"
)


def test_validate_render_and_nodes_load_no_numerical_stack(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", LIGHT], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[0, 0, 0, 0] []"
    assert (tmp_path / "walk.svg").read_text().lstrip().startswith("<?xml")


def test_help_shows_defaults_exit_statuses_and_the_version(tmp_path: Path) -> None:
    top = bt_probe("--help", cwd=tmp_path)
    assert top.returncode == 0
    text = " ".join(top.stdout.split())
    assert "0 crossed · 1 stopped (safe, goal not reached)" in text
    assert "2 bad input or usage · 3 fell · 4 timeout 5 fault (robot or backend)" in text
    run = " ".join(bt_probe("run", "--help", cwd=tmp_path).stdout.split())
    assert "--seed SEED random seed (recorded in the result) (default: 0)" in run
    assert "--max-time MAX_TIME give up after this much robot time (s) (default: 1200.0)" in run
    assert "servo backend options: --port STR" in run
    version = bt_probe("--version", cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.startswith("bt-probe ")


def test_verbosity_flags_set_the_log_level_once(tmp_path: Path) -> None:
    code = (
        "import logging, io, contextlib\n"
        "from bt_probe.cli.main import main\n"
        "for flags in ([], ['-v'], ['-vv'], ['-q']):\n"
        "    logging.getLogger().handlers.clear()\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        main([*flags, 'validate', 'probe_walk'])\n"
        "    print(logging.getLevelName(logging.getLogger().level))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.stdout.split() == ["WARNING", "INFO", "DEBUG", "ERROR"], proc.stderr


@pytest.mark.parametrize(("kind", "status"), [("Terminated", 143), ("KeyboardInterrupt", 130)])
def test_a_stop_that_a_library_swallows_still_ends_the_command_as_a_stop(
    kind: str, status: int, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A signal that lands in a C extension's first import comes out as an ImportError, and an
    optional import (plotly's) swallows it: the command still ends as stopped, not as done or
    with a traceback."""
    import bt_probe.cli.trees as trees_cli
    from bt_probe import errors
    from bt_probe.cli.main import main

    monkeypatch.setattr(errors, "_stops", [])
    stop = errors.Terminated if kind == "Terminated" else KeyboardInterrupt

    def swallowed(args: object) -> int:
        try:
            raise ImportError("initialization failed") from errors.request_stop(stop)
        except ImportError:
            return 0  # as `try: import pandas except ImportError: pandas = None` does

    def turned_into_another_error(args: object) -> int:
        raise ImportError("initialization failed") from errors.request_stop(stop)

    for run in (swallowed, turned_into_another_error):
        monkeypatch.setattr(errors, "_stops", [])
        monkeypatch.setattr(trees_cli, "nodes", run)
        assert main(["nodes"]) == status
        assert capsys.readouterr().err.strip().endswith("robot left holding its pose")
    monkeypatch.setattr(errors, "_stops", [])
    monkeypatch.setattr(trees_cli, "nodes", lambda args: 0)
    assert main(["nodes"]) == 0  # no stop asked for: the command's own status
