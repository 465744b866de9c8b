"""Random terrains and campaigns: the generator's promises, restarts, and a real Dask cluster.

The cluster tests start Dask as a user would: a LocalCluster through `--workers`, and a
`dask scheduler` with two `dask worker` processes beside it for `--scheduler`.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import load_testbed
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.run.terrains import TerrainParameters, random_terrain, terrain_set
from bt_probe.walk.gait import initial_stance, start_pose

DATA = Path(__file__).parent / "data"
BIN = Path(sys.executable).parent


def bt_probe(*args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "bt_probe", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


# -- random terrains -------------------------------------------------------------------------


def test_random_terrains_keep_their_promises() -> None:
    robot, p = load_robot("hexapod"), TerrainParameters()
    counts = []
    for terrain in terrain_set("random:200:11"):
        tb = terrain.testbed
        counts.append(len(tb.regions))
        feet = initial_stance(
            robot, np.array([tb.start_x, tb.start_y]), tb.start_yaw, "forward", "asymmetric"
        )
        assert p.start_x[0] <= tb.start_x <= p.start_x[1] and abs(tb.start_yaw) <= p.start_yaw
        start_pose(robot, tb)  # the walk's own start checks pass: on the platform, sound ground
        assert feet[:, 0].min() >= FOOT_RADIUS and np.abs(feet[:, 1]).max() <= 0.5 - FOOT_RADIUS
        for r in tb.regions:
            assert r.collapsible and p.min_size - 1e-4 <= min(r.size_x, r.size_y)
            assert max(r.size_x, r.size_y) <= p.width + 1e-4
            x0, y0, x1, y1 = r.bounds
            assert x0 > feet[:, 0].max()  # ahead of the start stance
            for f in feet:  # never under a start foot's disc
                dx, dy = max(x0 - f[0], 0, f[0] - x1), max(y0 - f[1], 0, f[1] - y1)
                assert np.hypot(dx, dy) >= FOOT_RADIUS
        boxes = [r.bounds for r in tb.regions]
        for i, a in enumerate(boxes):  # never overlapping
            for b in boxes[i + 1 :]:
                assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])
    assert set(counts) == set(range(p.max_patches + 1))  # 0 to k patches, each seen


def test_patches_are_checked_for_overlap_as_the_file_gives_them() -> None:
    """A patch is checked against the others with its centre and size rounded as its testbed
    file gives them (0.1 mm): terrain 111 of this set drew two patches that touched, and
    written rounded they overlapped by 0.05 mm, a testbed the loader refused ("overlaps
    region[3]"), which stopped a campaign over the set before it began."""
    mixed = ("styrofoam", "balsa", "peat", "thin_ice", "hard_ice", "sand", "gravel")
    p = TerrainParameters(max_patches=8, materials=mixed)
    for i in (110, 111, 112):
        terrain = random_terrain(i, 12, p)  # parsed as a testbed: raised at 111 before
        boxes = [r.bounds for r in terrain.testbed.regions]
        assert len(boxes) == len(terrain.doc.get("region", []))
        for j, a in enumerate(boxes):
            for b in boxes[j + 1 :]:
                assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])
        for r in terrain.doc.get("region", []):  # what the file says is what was checked
            assert all(round(r[k], 4) == r[k] for k in ("x", "y", "size_x", "size_y"))


def test_a_terrain_depends_only_on_its_set_and_number() -> None:
    short = [t.doc for t in terrain_set("random:3:5")]
    long = [t.doc for t in terrain_set("random:6:5")]
    assert short == long[:3]
    assert random_terrain(4, 5).doc == long[4]
    assert random_terrain(4, 6).doc != long[4]


def test_terrain_command_writes_files_that_load(tmp_path: Path) -> None:
    proc = bt_probe("terrain", "random", "--n", "4", "--seed", "2", "--out", "t", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    files = sorted((tmp_path / "t").glob("*.toml"))
    assert [f.stem for f in files] == [f"random-2-{i:05d}" for i in range(4)]
    loaded = [t.doc for t in terrain_set(str(tmp_path / "t"))]
    assert len(loaded) == 4
    again = bt_probe("terrain", "random", "--n", "4", "--seed", "2", "--out", "t", cwd=tmp_path)
    assert again.returncode == 2 and "--force" in again.stderr


def test_terrains_may_have_patches_of_ground_that_gives_but_holds(tmp_path: Path) -> None:
    """--materials takes any material of the table, the soft ones that hold too (a check
    that a walk does not take sand for a collapse); a name not in the table is one line."""
    args = ("terrain", "random", "--n", "12", "--seed", "4", "--max-patches", "6")
    proc = bt_probe(*args, "--materials", "sand,gravel,balsa", "--out", "t", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    regions = [r for t in terrain_set(str(tmp_path / "t")) for r in t.testbed.regions]
    assert {r.material.name for r in regions} == {"sand", "gravel", "balsa"}
    assert {r.material.name: r.material.collapsible for r in regions} == {
        "sand": False, "gravel": False, "balsa": True
    }  # fmt: skip
    bad = bt_probe(*args, "--materials", "sand,mud", "--out", "u", cwd=tmp_path)
    assert bad.returncode == 2 and not (tmp_path / "u").exists()
    (line,) = bad.stderr.strip().splitlines()
    assert line.startswith("bt-probe: error: --materials: no material 'mud' in the table (")
    assert "sand" in line and "wood" in line


def test_a_collapsible_region_under_a_start_foot_is_refused(tmp_path: Path) -> None:
    path = DATA / "unwalkable" / "region_under_start_foot.toml"
    proc = bt_probe("run", "--testbed", str(path), "--out", "r", cwd=tmp_path)
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"bt-probe: error: {path}: region[0] ('foam-under-fr', styrofoam)")
    assert "the start foot FR" in line and "Traceback" not in proc.stderr
    assert not (tmp_path / "r").exists()


# -- campaigns -------------------------------------------------------------------------------

CAMPAIGN = ("campaign", "--terrains", "random:4:3", "--max-time", "40", "--no-progress")


def _results(out: Path) -> dict[str, dict]:
    """Every run's result (less its wall time) and record, by run."""
    got = {}
    for d in sorted((out / "runs").iterdir()):
        result = json.loads((d / "result.json").read_text())
        result.pop("wall_time_s")
        got[d.name] = {"result": result, "record": json.loads((d / "record.json").read_text())}
    return got


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("local") / "c"
    proc = bt_probe(*CAMPAIGN, "--workers", "2", "--out", str(out), cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_local_cluster_campaign_writes_every_run_and_a_summary(local_campaign: Path) -> None:
    summary = json.loads((local_campaign / "summary.json").read_text())
    assert summary["runs"] == summary["finished"] == summary["walked_now"] == 4
    assert summary["engine"] == "dask LocalCluster of 2 worker processes"
    assert summary["workers"] == 2 and summary["walks_per_minute"] > 0
    kinematic = summary["by_backend"]["kinematic"]
    outcomes = kinematic["outcomes"]
    assert sum(outcomes.values()) == 4
    # both counts of detections: by the foothold test, and by the push that broke the patch
    runs = _results(local_campaign).values()
    how = [c["detected"] for r in runs for c in r["record"]["collapses"]]
    assert kinematic["collapses_encountered"] == len(how)
    assert kinematic["collapses_detected"] == sum(h is not None for h in how)
    assert kinematic["collapses_detected_at_push"] == how.count("push")
    reports = summary["reports"]
    md = (local_campaign / "summary.md").read_text()
    assert len(reports) == 4
    (plotly_js,) = local_campaign.glob("plotly-*.min.js")  # one copy, shared by the reports
    for d in (local_campaign / "runs").iterdir():
        # every run has its report, linked from the summary
        assert {p.name for p in d.iterdir()} == {
            "result.json", "record.json", "ticks.json", "series.npz", "testbed.toml", "report.html"
        }  # fmt: skip
        link = f"runs/{d.name}/report.html"
        assert link in reports and f"]({link})" in md
        assert f'<script src="../../{plotly_js.name}">' in (d / "report.html").read_text()
        # the terrain beside its run is a testbed file the run can be walked on again
        walked_on = json.loads((d / "result.json").read_text())["testbed"]
        assert load_testbed(d / "testbed.toml").name == walked_on
    assert (local_campaign / "outcomes.png").stat().st_size > 1000
    md = (local_campaign / "summary.md").read_text()
    assert "| kinematic | 4 |" in md


def test_a_campaign_started_again_skips_its_finished_runs(local_campaign: Path) -> None:
    before = _results(local_campaign)
    proc = bt_probe(*CAMPAIGN, "--workers", "2", "--out", str(local_campaign), cwd=local_campaign)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((local_campaign / "summary.json").read_text())
    assert (summary["walked_now"], summary["skipped_as_finished"]) == (0, 4)
    assert _results(local_campaign) == before
    other = bt_probe(
        "campaign", "--terrains", "random:5:3", "--out", str(local_campaign), cwd=local_campaign
    )
    assert other.returncode == 2 and "holds another campaign" in other.stderr


def test_a_campaign_walked_by_other_code_is_not_resumed(
    local_campaign: Path, tmp_path: Path
) -> None:
    """campaign.json keeps the code that walked the runs; a campaign started again with other
    code (an upgrade) refuses to mix the two, and --force walks it afresh."""
    from bt_probe.files.code_fingerprint import code_identity

    code = code_identity()
    marker = json.loads((local_campaign / "campaign.json").read_text())
    assert marker["code"] == code
    assert all(
        s["code"] == code["code"]
        for s in json.loads((local_campaign / "sessions.json").read_text())
    )
    assert (
        f"Walked by bt_probe {code['version']}, code {code['code']}."
        in (local_campaign / "summary.md").read_text()
    )
    out = tmp_path / "c"
    shutil.copytree(local_campaign, out)
    marker["code"] = {"version": "0.1.0", "code": "0123456789ab"}
    (out / "campaign.json").write_text(json.dumps(marker))
    before = _results(out)
    proc = bt_probe(*CAMPAIGN, "--workers", "2", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"bt-probe: error: {out}: its runs were walked by other bt_probe code (0.1.0, code "
        f"0123456789ab; this is {code['version']}, code {code['code']}); give --force to start "
        "this one afresh there, or another --out"
    ]
    assert _results(out) == before  # nothing walked, nothing removed
    # a campaign directory from before codes were recorded is just as unknown
    del marker["code"]
    (out / "campaign.json").write_text(json.dumps(marker))
    proc = bt_probe(*CAMPAIGN, "--workers", "2", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2 and "other bt_probe code (not recorded;" in proc.stderr
    proc = bt_probe(*CAMPAIGN, "--workers", "2", "--force", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["walked_now"], summary["skipped_as_finished"]) == (4, 0)
    assert json.loads((out / "campaign.json").read_text())["code"] == code


def test_a_run_walked_by_a_worker_with_other_code_is_not_kept(tmp_path: Path) -> None:
    """A worker whose install differs from the client's (a cluster half upgraded) has its
    answer refused, as a failure of that run, and no run directory is written."""
    from bt_probe.files.code_fingerprint import code_fingerprint
    from bt_probe.run.campaign import CampaignProgress, _keep

    failures: dict[str, str] = {}
    progress = CampaignProgress(total=1, skipped=0)
    answer = {"id": "t--kinematic", "result": {}, "record": {}, "code": "0123456789ab"}
    task = {"id": "t--kinematic"}
    _keep(tmp_path, task, None, answer, failures, progress)
    assert failures == {
        "t--kinematic": "its worker runs other bt_probe code (code 0123456789ab; this is code "
        f"{code_fingerprint()}): not kept"
    }
    assert (progress.done, progress.failures) == (1, 1)
    assert not (tmp_path / "t--kinematic").exists()


def test_the_code_fingerprint_covers_the_walk_s_code_trees_and_model() -> None:
    """Every installed file that decides a walk is in the fingerprint, under the name it has
    inside the package (the same in an editable and a wheel install); caches are not."""
    import bt_probe as bt_probe_package
    from bt_probe.files.code_fingerprint import code_files, code_fingerprint, code_identity

    files = code_files()
    for name in (
        "bt_probe/behaviours/probe_step.py",
        "bt_probe/backends/pybullet_sim.py",
        "bt_probe/trees/probe_walk.xml",
        "bt_probe/data/robots/hexapod.toml",
        "bt_probe/data/materials.toml",
        "bt_probe/data/models/collapse_svm.skops",
        "bt_probe/walk/gait.py",
    ):
        assert name in files and files[name].is_file(), name
    assert not [n for n in files if "__pycache__" in n or n.endswith(".pyc")]
    assert len(code_fingerprint()) == 12 and int(code_fingerprint(), 16) >= 0
    assert code_identity() == {"version": bt_probe_package.__version__, "code": code_fingerprint()}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_scheduler_and_two_workers_give_the_same_runs(
    local_campaign: Path, tmp_path: Path
) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        subprocess.Popen(
            [
                str(BIN / "dask"),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        time.sleep(2)
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        str(BIN / "dask"),
                        "worker",
                        address,
                        "--nworkers",
                        "1",
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                    ],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        _wait_for_workers(address, 2)
        out = tmp_path / "c"
        proc = bt_probe(*CAMPAIGN, "--scheduler", address, "--out", str(out), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["engine"] == f"dask scheduler {address}" and summary["workers"] == 2
        assert _results(out) == _results(local_campaign)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(20)


def _wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="20s") as client:
        client.wait_for_workers(n, timeout=timeout)


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_campaign_killed_halfway_finishes_without_walking_again(
    tmp_path: Path, sig: signal.Signals, status: int
) -> None:
    out = tmp_path / "c"
    args = [sys.executable, "-m", "bt_probe", "campaign", "--terrains", "random:6:8",
            "--max-time", "40", "--no-progress", "--out", str(out)]  # fmt: skip
    # a test run started in the background of a shell script inherits SIGINT ignored, and
    # Python then keeps it ignored: give the campaign the default, as a terminal would
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    runs = out / "runs"
    deadline = time.monotonic() + 300

    def written() -> set[str]:
        """Run directories in place (not the hidden one a run is being written into)."""
        return {p.parent.name for p in runs.glob("*/result.json")} - {
            p.parent.name for p in runs.glob(".*/result.json")
        }

    while not (runs.is_dir() and len(written()) >= 2):
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, "no run finished"
        time.sleep(0.2)
    proc.send_signal(sig)
    assert proc.wait(60) == status
    assert proc.stderr is not None and "Traceback" not in proc.stderr.read()
    finished = written()
    assert 2 <= len(finished) < 6
    assert all(not p.name.startswith(".") for p in runs.iterdir())  # nothing half-written
    again = bt_probe("campaign", "--terrains", "random:6:8", "--max-time", "40",
                     "--no-progress", "--out", str(out), cwd=tmp_path)  # fmt: skip
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["skipped_as_finished"] == len(finished)
    assert summary["walked_now"] == 6 - len(finished) and summary["finished"] == 6
    walked = [s["walked"] for s in json.loads((out / "sessions.json").read_text())]
    assert walked == [len(finished), 6 - len(finished)]  # the stopped session counted too
    assert summary["all_sessions"]["walked"] == 6
    assert os.path.isfile(out / "summary.md")


# Hides Dask from one interpreter (an import of it fails as on a machine without the extra).
_NO_DASK = "import sys; sys.modules['distributed'] = None; from bt_probe.cli.main import main; "


def test_without_dask_workers_are_local_processes_and_a_scheduler_is_refused(
    tmp_path: Path,
) -> None:
    out = tmp_path / "c"
    argv = ["campaign", "--terrains", "random:2:7", "--max-time", "30", "--no-progress"]
    code = _NO_DASK + f"sys.exit(main({[*argv, '--workers', '2', '--out', str(out)]!r}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["engine"] == "a pool of 2 local processes (Dask not installed)"
    assert summary["finished"] == 2
    refused = [*argv, "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "d")]
    code = _NO_DASK + f"sys.exit(main({refused!r}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("install it)") and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "d").exists()


def test_a_campaign_whose_scheduler_cannot_be_reached_leaves_nothing(tmp_path: Path) -> None:
    out = tmp_path / "c"
    proc = bt_probe("campaign", "--terrains", "random:2:7", "--scheduler", f"tcp://127.0.0.1:{_free_port()}",
                    "--no-progress", "--out", str(out), cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 2 and "cannot reach it" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not out.exists()
