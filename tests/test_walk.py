"""Whole walks on the kinematic robot, end to end through `bt_probe.run.runner.run`.

Each distinct spec runs once per session (`walk` caches it); the slow walks are marked
`slow` (deselect with `-m "not slow"`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bt_probe.run.runner import RunSpec, run

#: DESIGN.md §5: the fields of result.json, and of each alert in it.
RESULT_KEYS = {
    "outcome",
    "distance_m",
    "steps",
    "probes",
    "collapses_encountered",
    "collapses_detected",
    "min_stability_margin_m",
    "mean_stability_margin_m",
    "alerts",
    "sim_time_s",
    "wall_time_s",
    "seed",
    "tree",
    "testbed",
    "backend",
}
ALERT_KEYS = {"kind", "time_s", "leg", "value", "limit"}

Walk = tuple[dict, dict]


@pytest.fixture(scope="session")
def walk() -> Callable[..., Walk]:
    """`walk(testbed, tree="probe_walk", **spec)` -> (result dict, record), run once per spec."""
    cache: dict[RunSpec, Walk] = {}

    def get(testbed: str, tree: str = "probe_walk", **kw) -> Walk:
        spec = RunSpec(tree=tree, testbed=testbed, backend="kinematic", **kw)
        if spec not in cache:
            result, record = run(spec, progress=False)
            cache[spec] = (result.to_dict(), record)
        return cache[spec]

    return get


@pytest.mark.slow
def test_experiment_a_crosses_detecting_every_collapse(walk):
    result, record = walk("experiment-a")
    assert result["outcome"] == "crossed", record["reason"]
    assert result["collapses_encountered"] == 3
    assert result["collapses_detected"] == 3
    assert result["alerts"] == []
    assert result["mean_stability_margin_m"] is not None
    assert result["mean_stability_margin_m"] > 0.0
    assert result["min_stability_margin_m"] > 0.0
    assert sum(p["collapsed"] for p in record["probes"]) == 3
    assert all(e["probing"] for e in record["collapses"])
    assert {e["leg"] for e in record["collapses"]} == {"FL", "FR"}


@pytest.mark.parametrize("tree", ["probe_walk", "paper_walk"])
def test_double_collapse_stops_safely(walk, tree):
    result, record = walk("double-collapse", tree=tree)
    assert result["outcome"] == "stopped", record["reason"]
    assert result["min_stability_margin_m"] > 0.0
    assert record["final_stability_margin_m"] is not None
    assert record["final_stability_margin_m"] > 0.0
    assert not any(a["kind"] == "fall" for a in result["alerts"])
    assert record["reason"].startswith("FR: ")


def test_double_collapse_paper_walk_detects_both_collapses(walk):
    result, record = walk("double-collapse", tree="paper_walk")
    assert result["outcome"] == "stopped", record["reason"]
    assert result["collapses_encountered"] == result["collapses_detected"] == 2
    collapsed = [p["foothold"] for p in record["probes"] if p["collapsed"]]
    assert collapsed == ["primary", "alternative"]


def test_double_collapse_region_walk_detects_both_collapses(walk):
    """Each patch's near edge lies exactly under the region-aware walk's rearmost spot, where
    the sphere foot would lean on the panel's corner as well and share the push with it. The
    lead spot is pushed first, 5.5 cm further on and wholly on the patch: each patch breaks
    under a push of its own, which the SVM reads as a collapse without the give-way rule.
    Both footholds are rejected at their first push; the walk stops."""
    result, record = walk("double-collapse", tree="probe_walk")
    assert result["outcome"] == "stopped", record["reason"]
    assert result["alerts"] == []
    probes = record["probes"]
    assert [(p["foothold"], p["behind_m"], p["outcome"]) for p in probes] == [
        ("primary", -0.015, "collapsed"),
        ("alternative", -0.015, "collapsed"),
    ]
    assert [p["detector"] for p in probes] == ["svm", "svm"]
    assert result["collapses_encountered"] == result["collapses_detected"] == 2
    assert "1.5 cm ahead of its point" in record["reason"]


def test_flat_crosses_without_a_collapse(walk):
    result, record = walk("flat")
    assert result["outcome"] == "crossed", record["reason"]
    assert result["probes"] > 0 and record["probes"]
    assert not any(p["collapsed"] for p in record["probes"])
    assert result["collapses_encountered"] == 0
    assert result["alerts"] == []
    assert result["distance_m"] >= 0.95 - 0.42 - 1e-9


def test_plain_walk_falls_on_experiment_a(walk):
    result, record = walk("experiment-a", tree="plain_walk")
    assert result["outcome"] == "fell", record["reason"]
    assert result["probes"] == 0
    assert result["collapses_encountered"] >= 1
    assert result["collapses_detected"] == 0
    assert [a["kind"] for a in result["alerts"]] == ["fall"]
    # a stepping foot broke it, not a probing one (the truth tells them apart)
    assert not any(e["probing"] for e in record["collapses"])


@pytest.mark.slow
def test_probe_all_legs_crosses_experiment_a(walk):
    result, record = walk("experiment-a", tree="probe_all_legs")
    assert result["outcome"] == "crossed", record["reason"]
    assert {p["leg"] for p in record["probes"]} == {"FL", "ML", "BL", "FR", "MR", "BR"}
    assert result["collapses_detected"] == result["collapses_encountered"]


def test_same_spec_same_result(walk):
    first, first_record = walk("double-collapse")
    result, record = run(RunSpec(tree="probe_walk", testbed="double-collapse"), progress=False)
    again = result.to_dict()
    assert first["wall_time_s"] > 0.0 and again["wall_time_s"] > 0.0
    first = {k: v for k, v in first.items() if k != "wall_time_s"}
    again = {k: v for k, v in again.items() if k != "wall_time_s"}
    assert again == first
    per_tick = ("ticks", "series")
    assert {k: v for k, v in record.items() if k not in per_tick} == {
        k: v for k, v in first_record.items() if k not in per_tick
    }
    assert record["ticks"] == first_record["ticks"]
    assert record["series"].keys() == first_record["series"].keys()
    for name, column in record["series"].items():
        np.testing.assert_array_equal(column, first_record["series"][name], err_msg=name)


@pytest.mark.parametrize(
    ("testbed", "tree"), [("flat", "probe_walk"), ("experiment-a", "plain_walk")]
)
def test_result_has_exactly_the_design_keys(walk, testbed, tree):
    result, _ = walk(testbed, tree=tree)
    assert set(result) == RESULT_KEYS
    for alert in result["alerts"]:
        assert set(alert) == ALERT_KEYS
    assert result["seed"] == 0 and result["backend"] == "kinematic"
    assert result["tree"] == tree and result["testbed"] == testbed
