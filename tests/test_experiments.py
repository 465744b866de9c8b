"""The experiment commands' plumbing (kinematic backend, short runs) and one short PyBullet run
repeated bit for bit.

The full experiments on PyBullet run from `make experiments`, not here: these tests check what
the summaries hold and how they are computed, on walks cut short by `Settings.max_time`.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bt_probe.cli.main import main
from bt_probe.errors import RunError
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import load_testbed
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.robot.backend import Capability
from bt_probe.run.experiments import a as exp_a
from bt_probe.run.experiments import b as exp_b
from bt_probe.run.experiments import c as exp_c
from bt_probe.run.experiments import common, run_experiment
from bt_probe.run.result import Alert
from bt_probe.walk.footholds import FootholdLedger
from bt_probe.walk.gait import initial_stance
from bt_probe.walk.records import ProbeRecord

SHORT = common.Settings(backend="kinematic", runs=1, max_time=3.0)


def _probe(**fields: object) -> dict:
    """A probe record's JSON form, with `fields` over a sound probe's defaults."""
    base = ProbeRecord(
        leg="FR",
        foothold="primary",
        x=0.0,
        y=0.0,
        t_start=0.0,
        t_end=1.0,
        target_force_n=30.0,
        features=[30.0, 0.001, 0.001, 30.0],
        collapsed=False,
        outcome="held",
        probability=0.01,
        detector="svm",
        com_to_probe_m=0.45,
        farthest_support_m=0.6,
    ).to_json()
    return {**base, **fields}


def _read(out: Path) -> tuple[dict, str]:
    return (
        json.loads((out / "summary.json").read_text(encoding="utf-8")),
        (out / "summary.md").read_text(encoding="utf-8"),
    )


# -- A -----------------------------------------------------------------------------------------


def test_experiment_a_summary(tmp_path: Path) -> None:
    s = common.Settings(backend="kinematic", runs=2, max_time=4.0, seed=3)
    summary = run_experiment("A", s, tmp_path, jitter=0.02)
    on_disk, md = _read(tmp_path)
    assert on_disk == json.loads(json.dumps(summary))
    assert (summary["experiment"], summary["runs"], summary["jitter_m"]) == ("A", 2, 0.02)
    assert summary["crossed"] == 0  # cut short: both time out
    assert [r["outcome"] for r in summary["per_run"]] == ["timeout", "timeout"]
    assert summary["paper"] == common.PAPER["A"]
    # the jitter is seeded, bounded and different per run
    labels = [r["label"] for r in summary["per_run"]]
    offsets = [tuple(float(v) for v in label.split("start ")[1].split()) for label in labels]
    assert offsets[0] != offsets[1]
    assert all(abs(v) <= 0.02 for off in offsets for v in off)
    again = run_experiment("A", s, tmp_path / "again", jitter=0.02)
    assert [r["label"] for r in again["per_run"]] == labels
    # each run kept, with its record
    runs = sorted((tmp_path / "runs").iterdir())
    assert len(runs) == 2
    for d in runs:
        assert json.loads((d / "result.json").read_text())["backend"] == "kinematic"
        assert "ticks" not in json.loads((d / "record.json").read_text())
    # the force estimate: every leg, the same walk as run 0; the ideal robot's is exact
    force = summary["force_estimate"]
    assert force["same_walk_as_run"] is True
    assert force["walk"] == labels[0]
    assert set(force["per_leg"]) == set(load_robot("hexapod").leg_names)
    assert all(d["stance_ticks"] > 100 for d in force["per_leg"].values())
    assert force["max_percent_of_weight"] == pytest.approx(0.0, abs=1e-6)
    assert force["within_bound"] is True
    assert "| crossed | 0/2 | 5/5 |" in md
    assert "start jittered ±2 cm" in md
    assert "Every leg within 5 %: yes" in md
    for label in labels:
        assert f"| {label} | timeout |" in md


def test_load_errors_per_leg_medians() -> None:
    errors = exp_a.LoadErrors(["A", "B"], weight=100.0)
    truth = SimpleNamespace(foot_loads=None)
    robot = SimpleNamespace(time=0.0, loads=np.zeros(2), stance=np.ones(2, dtype=bool))
    backend = SimpleNamespace(truth=lambda: truth, CAPABILITIES=(Capability.GROUND_TRUTH,))
    walk = SimpleNamespace(robot=robot, backend=backend)
    for k, (est, true, stance) in enumerate(
        [
            ((50.0, 10.0), (49.0, 10.0), (True, False)),  # B swings: not a stance tick
            ((52.0, 30.0), (50.0, 33.0), (True, True)),
            ((51.0, 29.0), (50.0, 30.0), (True, True)),
            ((20.0, 31.0), (30.0, 30.0), (False, True)),  # A probes at t = 0.3
        ]
    ):
        robot.time, robot.loads = 0.1 * k, np.array(est)
        robot.stance = np.array(stance)
        truth.foot_loads = np.array(true)
        errors(walk)
    out = errors.summary([ProbeRecord.from_json(_probe(leg="A", t_start=0.25, t_end=0.35))])
    a, b = out["per_leg"]["A"], out["per_leg"]["B"]
    assert (a["stance_ticks"], b["stance_ticks"]) == (3, 3)
    assert a["median_abs_error_n"] == pytest.approx(1.0)
    assert b["median_abs_error_n"] == pytest.approx(1.0)
    assert a["percent_of_weight"] == pytest.approx(1.0)
    assert a["probing"] == {"ticks": 1, "median_abs_error_n": 10.0}
    assert b["probing"]["ticks"] == 0
    assert out["ticks"] == 4 and out["within_bound"] is True
    no_truth = exp_a.LoadErrors(["A"], 100.0)
    truth.foot_loads = None
    no_truth(walk)
    assert no_truth.summary() == {
        "ticks": 0,
        "per_leg": {},
        "max_percent_of_weight": None,
        "within_bound": None,
    }


# -- B -----------------------------------------------------------------------------------------


def test_b_regions_are_the_papers() -> None:
    s, d, t = 0.30, 0.05, 0.07
    assert exp_b.region_bounds() == {
        "I": pytest.approx((s - d, s)),
        "II": pytest.approx((s - (d + t), s - d)),
        "III": pytest.approx((0.0, s - (d + t))),
    }
    ks = exp_b.b_positions(200, seed=3)
    for name, (lo, hi) in exp_b.region_bounds().items():
        lo = max(lo, FOOT_RADIUS)  # III starts past the start foot's edge
        assert len(ks[name]) == 200
        assert all(lo < k <= hi for k in ks[name])
        # uniform over the whole interval: both ends' tenths are visited, near the edges too
        width = hi - lo
        assert min(ks[name]) < lo + 0.1 * width and max(ks[name]) > hi - 0.1 * width
        assert abs(np.mean(ks[name]) - (lo + hi) / 2) < 0.1 * width
    assert exp_b.b_positions(5, seed=3) != exp_b.b_positions(5, seed=4)
    assert exp_b.b_positions(5, seed=3) == exp_b.b_positions(5, seed=3)
    # picking regions leaves the others' k where they were
    assert exp_b.b_positions(5, 3, ("II",)) == {"II": exp_b.b_positions(5, 3)["II"]}


def test_b_region_sits_k_ahead_of_the_probing_foot_where_fig7_says() -> None:
    """Region I: the first probe lands on the region; II: it misses, but the followers'
    footholds (the FTL offset behind the probe point) can reach it; III: all of them miss."""
    desc = load_robot("hexapod")
    for region, ks in exp_b.b_positions(5).items():
        lo, hi = exp_b.region_bounds()[region]
        for k in [*ks, lo + 0.011, hi - 0.011]:  # drawn, and a foot radius inside each end
            tb, doc = exp_b.b_testbed(k, "hexapod")
            body = np.array([tb.start_x, tb.start_y])
            feet = initial_stance(desc, body, 0.0, desc.gait.default, desc.gait.stance)
            fr = desc.leg_index("FR")
            (r,) = tb.regions
            near, far = r.x - r.size_x / 2, r.x + r.size_x / 2
            assert near == pytest.approx(feet[fr, 0] + k, abs=1e-6)
            assert r.size_x == pytest.approx(0.05) and r.material.name == "balsa"
            assert r.y == pytest.approx(feet[fr, 1])
            assert tb.goal_x > far
            ledger = FootholdLedger.start(desc, feet, 0.0, desc.gait.default, desc.gait.stance)
            probe = ledger.primary_target("FR", feet)
            lowest_follower = probe[0] - 2 * desc.gait.ftl_offset
            if region == "I":
                assert near <= probe[0] <= far
            else:
                assert probe[0] > far
            if region == "III":
                assert lowest_follower > far
            assert doc["name"] == tb.name


def test_experiment_b_summary_and_testbeds(tmp_path: Path) -> None:
    summary = run_experiment("B", SHORT, tmp_path)
    on_disk, md = _read(tmp_path)
    assert on_disk == json.loads(json.dumps(summary))
    assert set(summary["regions"]) == {"I", "II", "III"}
    assert all(d["runs"] == 1 for d in summary["regions"].values())
    rows = summary["per_run"]
    drawn = exp_b.b_positions(1, SHORT.seed)
    assert [r["k_m"] for r in rows] == [drawn[n][0] for n in ("I", "II", "III")]
    for row in rows:
        assert row["why"].startswith("nothing broke the region")  # cut short before it
        path = tmp_path / "testbeds" / f"{row['testbed']}.toml"
        written = load_testbed(path)
        generated, _ = exp_b.b_testbed(row["k_m"], "hexapod")
        assert written.regions[0].x == pytest.approx(generated.regions[0].x)
        assert written.goal_x == pytest.approx(generated.goal_x)
    assert "| I | 25–30 | 0/1 | 5/5 | 0/1 | 0 |" in md
    assert "| II | 18–25 | 0/1 | 1/5 | 0/1 | 0 |" in md
    assert summary["k_sampling"].startswith("uniform over each whole interval")
    only = run_experiment("B", SHORT, tmp_path / "two", regions=("I", "III"))
    assert set(only["regions"]) == {"I", "III"}
    assert [r["k_m"] for r in only["per_run"]] == [drawn["I"][0], drawn["III"][0]]
    with pytest.raises(RunError, match="regions must be some of I, II, III"):
        run_experiment("B", SHORT, tmp_path / "bad", regions=("IV",))


def _result(
    outcome: str, encountered: int | None, detected: int | None, alerts: tuple = ()
) -> SimpleNamespace:
    return SimpleNamespace(
        outcome=outcome,
        collapses_encountered=encountered,
        collapses_detected=detected,
        alerts=list(alerts),
    )


def test_b_success_is_the_papers() -> None:
    """Every leg passed the region without falling through it: crossed, every collapse met
    found by a probe. A follower that broke through counts even when the robot crossed."""
    assert exp_b.b_success(_result("crossed", 0, 0))
    assert exp_b.b_success(_result("crossed", 1, 1))  # the probe found it
    assert not exp_b.b_success(_result("crossed", 1, 0))  # a follower broke through, 5 legs held
    assert exp_b.b_fell_through(_result("crossed", 1, 0))
    assert not exp_b.b_success(_result("fell", 1, 0))
    assert not exp_b.b_success(_result("fault", 1, 1))
    assert exp_b.b_success(_result("crossed", None, None))  # no ground truth: the outcome alone
    # the paper's runs raised no alert: one over-torque or force-limit alert is no success
    alert = Alert("force_limit", 3.0, "ML", 41.0, 38.0)
    assert not exp_b.b_success(_result("crossed", 1, 1, (alert,)))


def test_b_explain_tells_a_probe_from_a_follower_step() -> None:
    tb, _ = exp_b.b_testbed(0.2, "hexapod")
    r = tb.regions[0]
    near = r.x - r.size_x / 2
    probe = _probe(leg="FR", x=near + 0.08, y=r.y, t_start=10.0, t_end=12.0)
    follower = {
        "probes": [{**probe, "collapsed": False}],
        "collapses": [{"time": 30.0, "leg": "BR", "load": 10.4, "probing": False}],
    }
    why = exp_b.b_explain(follower, tb, {"FL", "FR"})
    assert why.startswith("BR broke it stepping onto it: a follower foot")
    assert "FR probe at +8.0 cm" in why
    probed = {
        "probes": [{**probe, "x": near + 0.02, "collapsed": True}],
        "collapses": [{"time": 11.0, "leg": "FR", "load": 10.2, "probing": True}],
    }
    assert exp_b.b_explain(probed, tb, {"FL", "FR"}).startswith("FR broke it under its probe")
    assert "(collapsed)" in exp_b.b_explain(probed, tb, {"FL", "FR"})
    assert exp_b.b_explain({"probes": [], "collapses": []}, tb, {"FR"}).startswith("nothing broke")


def test_testbed_toml_round_trip() -> None:
    _, doc = exp_b.b_testbed(0.21, "hexapod")
    back = tomllib.loads(common.to_toml(doc))
    assert back["region"] == doc["region"]
    assert {k: v for k, v in back.items() if k != "region"} == {
        k: v for k, v in doc.items() if k != "region"
    }


# -- C -----------------------------------------------------------------------------------------


def _table(forces: dict[str, tuple[float | None, float | None]]) -> dict:
    def side(f: float | None) -> dict:
        return {"probes": 0 if f is None else 3, "mean_force_n": f, "mean_distance_m": 0.5}

    return {
        f"{g} {s}": {
            "outcomes": [],
            "left": side(forces[f"{g} {s}"][0]),
            "right": side(forces[f"{g} {s}"][1]),
        }
        for g, s in exp_c.COMBOS
    }


PAPER_FORCES = {k: v["force"] for k, v in common.PAPER["C"].items()}


def test_c_checks_on_the_papers_table() -> None:
    assert all(exp_c.c_checks(_table(PAPER_FORCES)).values())


EVEN = "forward asymmetric left/right within 10%"
SYM = "forward above backward (symmetric)"
ASYM = "forward above backward (asymmetric)"


@pytest.mark.parametrize(
    ("change", "failing"),
    [
        ({"forward symmetric": (70.0, 60.0)}, set()),  # "the highest" is not the paper's claim
        ({"forward asymmetric": (60.0, 50.0)}, {EVEN}),
        ({"backward symmetric": (50.0, 40.0)}, {SYM}),
        ({"backward asymmetric": (60.0, 59.0)}, {ASYM}),
        ({"backward asymmetric": (60.44, 58.27)}, {ASYM}),  # a tie is not "above"
    ],
)
def test_c_checks_each_claim(change: dict, failing: set[str]) -> None:
    checks = exp_c.c_checks(_table({**PAPER_FORCES, **change}))
    assert set(checks) == {EVEN, SYM, ASYM}
    assert {name for name, ok in checks.items() if not ok} == failing


def test_c_checks_fail_without_figures() -> None:
    checks = exp_c.c_checks(_table({k: (None, None) for k in PAPER_FORCES}))
    assert not any(checks.values())
    one_side = exp_c.c_checks(_table({**PAPER_FORCES, "forward asymmetric": (60.0, None)}))
    assert not one_side["forward asymmetric left/right within 10%"]


def test_c_table_means_per_side() -> None:
    def probe(leg: str, force: float, dist: float, collapsed: bool = False) -> dict:
        return _probe(
            leg=leg,
            features=[force, 0.0, 0.0, 0.0],
            target_force_n=force + 1.0,
            com_to_probe_m=dist,
            farthest_support_m=1.0,
            collapsed=collapsed,
            outcome="collapsed" if collapsed else "held",
        )

    results = [
        (
            "forward asymmetric run 0",
            "crossed",
            {"probes": [probe("FL", 40, 0.4), probe("FR", 50, 0.5)]},
        ),
        (
            "forward asymmetric run 1",
            "crossed",
            {
                "probes": [
                    probe("FL", 60, 0.6),
                    probe("FR", 5, 0.5, True),
                    # refused before the foot lifted: no features, counted apart
                    {**probe("FR", 0, 0.64), "features": [], "outcome": "unreachable"},
                ]
            },
        ),
        ("forward symmetric run 0", "timeout", {"probes": [probe("FR", 30, 0.3)]}),
    ]
    table = exp_c.c_table(results, "FL", "FR", weight=100.0)
    fa = table["forward asymmetric"]
    assert fa["outcomes"] == ["crossed", "crossed"]
    assert fa["left"] == {
        "probes": 2,
        "unreachable": 0,
        "mean_force_n": 50.0,
        "mean_target_force_n": 51.0,
        "mean_distance_m": 0.5,
        # W (1 - d / D) with D = 1 m: 60 N and 40 N at 0.4 and 0.6 m; 53 N at the paper's 47 cm
        "mean_bound_n": 50.0,
        "mean_bound_at_paper_distance_n": 53.0,
    }
    assert fa["right"]["probes"] == 1 and fa["right"]["mean_force_n"] == 50.0  # collapsed out
    assert fa["right"]["unreachable"] == 1
    assert table["forward symmetric"]["left"]["mean_force_n"] is None
    assert table["backward asymmetric"]["outcomes"] == []


def _bound_table(bounds: dict[str, tuple[float | None, float | None]]) -> dict:
    return {
        key: {
            side: {"mean_bound_at_paper_distance_n": b}
            for side, b in zip(("left", "right"), v, strict=True)
        }
        for key, v in bounds.items()
    }


def test_c_bound_checks() -> None:
    even = {k: (50.0, 50.0) for k in PAPER_FORCES}
    checks = exp_c.c_bound_checks(_bound_table({**even, "forward asymmetric": (61.0, 59.0)}))
    assert checks == {
        "forward asymmetric has the highest bound": True,
        "the paper's forward asymmetric forces fit under that bound": True,
    }
    # 60.44 N does not fit under a 55 N bound; a higher bound elsewhere beats forward asymmetric
    checks = exp_c.c_bound_checks(
        _bound_table({**even, "forward asymmetric": (55.0, 59.0), "forward symmetric": (70, 60)})
    )
    assert not any(checks.values())
    assert not any(exp_c.c_bound_checks(_bound_table({k: (None, 1.0) for k in even})).values())


def test_experiment_c_summary(tmp_path: Path) -> None:
    summary = run_experiment("C", SHORT, tmp_path)
    on_disk, md = _read(tmp_path)
    assert on_disk == json.loads(json.dumps(summary))
    assert list(summary["table"]) == [f"{g} {s}" for g, s in exp_c.COMBOS]
    assert all(row["outcomes"] == ["timeout"] for row in summary["table"].values())
    assert not any(summary["checks"].values())  # no probe yet: no claim holds
    assert len(load_testbed(tmp_path / "testbeds" / "exp-c-flat.toml").regions) == 0
    assert "| forward asymmetric | – / – | 60.44 / 58.27 |" in md
    assert "- forward above backward (symmetric): NO" in md


def test_unknown_experiment(tmp_path: Path) -> None:
    with pytest.raises(RunError, match="unknown experiment"):
        run_experiment("D", SHORT, tmp_path)


# -- several trees side by side -----------------------------------------------------------------


def _b_summary(tree: str, success: dict[str, tuple[int, int]]) -> dict:
    regions = {
        r: {"success": ok, "runs": n, "fell_through": n - ok} for r, (ok, n) in success.items()
    }
    return {"experiment": "B", "backend": "pybullet", "tree": tree, "regions": regions}


def test_side_by_side_puts_each_tree_in_its_own_column() -> None:
    from bt_probe.run.experiments.side_by_side import headline, side_by_side

    region = _b_summary("probe_walk", {"I": (20, 20), "II": (19, 20), "III": (20, 20)})
    paper = _b_summary("paper_walk", {"II": (7, 20)})
    md = side_by_side([("probe_walk", region), ("paper_walk", paper)])
    assert md[2] == "| | probe_walk | paper_walk | paper |"
    assert "| region II: success | 19/20 | 7/20 | 1/5 |" in md
    assert "| region I: success | 20/20 | – | 5/5 |" in md  # the paper walk did not walk I
    assert "| region II: a leg fell through | 1 | 13 |  |" in md
    assert dict(headline(region))["region III: success"] == "20/20"
    with pytest.raises(RunError, match="one experiment at a time"):
        side_by_side([("a", region), ("b", {"experiment": "A"})])
    with pytest.raises(RunError, match="not an experiment summary"):
        headline({"experiment": "D"})


def test_experiment_with_two_trees_writes_both_and_the_comparison(tmp_path: Path, capsys) -> None:
    out = tmp_path / "A"
    argv = ["experiment", "A", "--runs", "1", "--tree", "probe_walk,paper_walk", "--out", str(out)]
    assert main(argv) == 0
    for tree in ("probe_walk", "paper_walk"):
        summary, _ = _read(out / tree)
        assert summary["tree"] == tree and summary["crossed"] == 1
    top, md = _read(out)
    assert top["trees"] == {t: f"{t}/summary.json" for t in ("probe_walk", "paper_walk")}
    assert "| crossed | 1/1 | 1/1 | 5/5 |" in md
    times = next(line for line in md.splitlines() if line.startswith("| mean crossing time"))
    region_s, paper_s = (float(c.strip().rstrip(" s")) for c in times.split("|")[2:4])
    assert region_s > paper_s  # the region-aware walk tests more spots
    assert "probe_walk: [probe_walk/summary.md](probe_walk/summary.md)" in md
    assert main([*argv[:5], "probe_walk,x/probe_walk.xml", "--out", str(tmp_path / "b")]) == 2
    assert "two trees would share a directory" in capsys.readouterr().err


# -- determinism on PyBullet ---------------------------------------------------------------------


def test_pybullet_run_repeats_exactly(tmp_path: Path) -> None:
    """Two `bt-probe run --backend pybullet` of the same walk (through the first collapse):
    identical result.json apart from wall_time_s, and identical record and ticks."""
    files = []
    for name in ("one", "two"):
        out = tmp_path / name
        argv = ["run", "--backend", "pybullet", "--testbed", "experiment-a", "--max-time", "16"]
        assert main([*argv, "--out", str(out)]) == 4  # exit status 4: timeout
        result = json.loads((out / "result.json").read_text())
        assert result.pop("wall_time_s") > 0.0
        files.append((result, (out / "record.json").read_text(), (out / "ticks.json").read_text()))
    (r1, rec1, ticks1), (r2, rec2, ticks2) = files
    assert r1 == r2
    assert rec1 == rec2 and ticks1 == ticks2
    assert r1["collapses_encountered"] == 1 and r1["outcome"] == "timeout"
    assert math.isclose(r1["sim_time_s"], 16.0, abs_tol=0.03)


def test_pybullet_imports_quietly() -> None:
    """pybullet's "pybullet build time: ..." (printed from C at import) is kept off both
    descriptors, also where sys.stdout is a StringIO without a fileno."""
    code = (
        "import io, sys; sys.stdout = io.StringIO(); "
        "import bt_probe.backends.pybullet_sim; sys.__stdout__.write('done')"
    )
    for argv in (["-c", "import bt_probe.backends.pybullet_sim"], ["-c", code]):
        done = subprocess.run([sys.executable, *argv], capture_output=True, text=True, check=True)
        assert "build time" not in done.stdout + done.stderr
    assert done.stdout == "done"


def test_experiment_on_two_workers_gives_the_same_summary(tmp_path: Path) -> None:
    import dataclasses

    from bt_probe.run.engine import EngineSpec

    serial = run_experiment("B", SHORT, tmp_path / "one")
    parallel = run_experiment(
        "B", dataclasses.replace(SHORT, engine=EngineSpec(workers=2)), tmp_path / "two"
    )
    assert parallel == serial
    assert (tmp_path / "one" / "summary.md").read_text() == (
        tmp_path / "two" / "summary.md"
    ).read_text()
