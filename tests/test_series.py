"""The per-tick time series a run keeps (series.npz): columns, agreement with the rest of the
run's record, and a reader that refuses what is not a series file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bt_probe.errors import BtProbeError
from bt_probe.run.runner import run_walk
from bt_probe.run.series import SCHEMA, load_series, schema_markdown


@pytest.fixture(scope="module")
def walked(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A kinematic walk over double-collapse (two probes collapse, the walk stops)."""
    out = tmp_path_factory.mktemp("series") / "run"
    run_walk("probe_walk", "double-collapse", out=out)
    return out


def test_every_column_has_one_row_per_tick(walked: Path) -> None:
    series = load_series(walked / "series.npz")
    ticks = json.loads((walked / "ticks.json").read_text())
    n = len(ticks["statuses"])
    assert n > 100
    for name, column in SCHEMA.items():
        assert series[name].shape[0] == n, name
        assert str(series[name].dtype) == column.dtype, name
    assert list(series["legs"]) == ["FL", "ML", "BL", "FR", "MR", "BR"]
    assert np.all(np.diff(series["t"]) > 0)
    period = ticks["period_s"]
    np.testing.assert_allclose(np.diff(series["t"]), period, rtol=1e-6)


def test_series_agrees_with_the_result_and_the_end_stance(walked: Path) -> None:
    series = load_series(walked / "series.npz")
    result = json.loads((walked / "result.json").read_text())
    record = json.loads((walked / "record.json").read_text())
    margin = series["margin"]
    assert np.nanmin(margin) == pytest.approx(result["min_stability_margin_m"], abs=1e-4)
    assert np.nanmean(margin) == pytest.approx(result["mean_stability_margin_m"], abs=1e-4)
    end = record["end"]
    np.testing.assert_allclose(series["load"][-1], [e["load_n"] for e in end], atol=1e-3)
    np.testing.assert_array_equal(series["stance"][-1], [e["stance"] for e in end])
    np.testing.assert_allclose(series["feet"][-1, :, 0], [e["x"] for e in end], atol=1e-4)
    # the kinematic robot has ground truth, and its loads are the model's own
    np.testing.assert_allclose(series["true_load"][-1], [e["true_load_n"] for e in end], atol=1e-3)
    # a probe's push is a load on a leg out of stance: its peak is the probe's largest force
    probe = record["probes"][0]
    leg = list(series["legs"]).index(probe["leg"])
    during = (series["t"] >= probe["t_start"]) & (series["t"] <= probe["t_end"])
    assert not series["stance"][during, leg].any()
    assert series["load"][during, leg].max() == pytest.approx(probe["features"][0], abs=0.05)


def test_node_path_is_a_running_node_of_that_tick(walked: Path) -> None:
    series = load_series(walked / "series.npz")
    ticks = json.loads((walked / "ticks.json").read_text())
    names, statuses = ticks["nodes"], ticks["statuses"]
    paths = series["paths"]
    assert paths[0] == ""
    seen = set()
    assert "R" not in statuses[-1]  # the last tick ends the walk: the path names the node it
    assert str(paths[series["node"][-1]]) == "walk/crossed?"  # ended in, nothing runs
    for k in range(0, len(statuses) - 1, 7):
        path = str(paths[series["node"][k]])
        if not path:
            continue
        leaf = path.split("/")[-1]
        running = {names[i] for i, s in enumerate(statuses[k]) if s == "R"}
        assert leaf in running, (k, path)
        seen.add(leaf)
    assert {"probe primary", "probe alternative", "NonProbeStep"} <= seen


def test_torques_are_within_the_effort_limits_and_legs_carry_the_weight(walked: Path) -> None:
    series = load_series(walked / "series.npz")
    torque, effort = series["torque"], series["effort"]
    assert torque.shape[1:] == effort.shape
    assert np.all(np.isfinite(torque)) and np.all(torque >= 0.0)
    assert np.all(torque <= effort[None])
    standing = series["stance"].sum(axis=1) == 6
    total = series["load"][standing].sum(axis=1)
    assert np.median(total) == pytest.approx(np.median(series["load"].sum(axis=1)), rel=0.05)


def test_reader_refuses_what_is_not_a_series(tmp_path: Path) -> None:
    junk = tmp_path / "series.npz"
    junk.write_bytes(b"not a zip file")
    with pytest.raises(BtProbeError, match="not a series file"):
        load_series(junk)
    # an object array needs a pickle to read: refused, never unpickled
    np.savez(tmp_path / "objects.npz", t=np.array([{"a": 1}], dtype=object), schema_version=1)
    with pytest.raises(BtProbeError, match="not a series file"):
        load_series(tmp_path / "objects.npz")
    np.savez(tmp_path / "old.npz", t=np.zeros(3), schema_version=99)
    with pytest.raises(BtProbeError, match="schema 99"):
        load_series(tmp_path / "old.npz")
    with pytest.raises(BtProbeError, match="no such file"):
        load_series(tmp_path / "missing.npz")


def test_schema_table_names_every_column() -> None:
    table = schema_markdown()
    for name in SCHEMA:
        assert f"`{name}`" in table


def test_docs_print_the_schema_the_code_has() -> None:
    doc = Path(__file__).resolve().parents[1] / "docs" / "run-record.md"
    assert schema_markdown() in doc.read_text(encoding="utf-8")


def test_centre_of_mass_rows_are_the_robots_own(walked: Path) -> None:
    """The CoM column (derived for every row at the end of the walk) is what the robot model
    gives for that row's joint angles and body pose."""
    from bt_probe.model.leg_set import leg_set
    from bt_probe.model.pose import Pose
    from bt_probe.model.robot_description import load_robot

    desc = load_robot("hexapod")
    legs = leg_set(desc)
    series = load_series(walked / "series.npz")
    for k in (0, len(series["t"]) // 2, len(series["t"]) - 1):
        q = [row.astype(float) for row in series["q"][k]]
        body = Pose(*series["body"][k].tolist())
        com = body.to_world(legs.centre_of_mass(q, desc.body.mass))
        np.testing.assert_allclose(series["com"][k], com, atol=1e-5)
    # and the robot stays over its feet: the CoM's height is near the body's
    assert np.all(np.abs(series["com"][:, 2] - series["body"][:, 2]) < 0.05)
