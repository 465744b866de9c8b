"""Falls explained from their records (bt_probe.run.falls): real walks for the kinds a walk
produces here, hand-made records for the rest."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bt_probe.files.toml_check import Table
from bt_probe.model.materials import load_materials
from bt_probe.model.testbed import Testbed as Layout
from bt_probe.model.testbed import load_testbed, parse_testbed
from bt_probe.run.falls import explain_fall
from bt_probe.run.runner import RunSpec, run

DATA = Path(__file__).parent / "data" / "falls"


def _walk(tree: str, testbed: str | Path) -> tuple[dict[str, Any], dict[str, Any], Layout]:
    result, record = run(RunSpec(tree=tree, testbed=testbed), progress=False)
    return result.to_dict(), record, load_testbed(testbed)


def test_a_follower_placed_off_the_tested_point_onto_a_collapsed_patch() -> None:
    # random-7-00013: the paper's FR probe at x=1.43 held 0.8 cm beyond a balsa patch that
    # had given way earlier; MR, 2 cm behind that point, stood on the patch
    result, record, testbed = _walk("paper_walk", DATA / "follower_offset.toml")
    assert result["outcome"] == "fell"
    fall = explain_fall(result, record, testbed)
    assert (fall.kind, fall.leg, fall.region) == ("follower_offset", "MR", "patch-0")
    assert "tested by FR" in fall.text and "2.0 cm from that point" in fall.text
    # the region-aware walk tests MR's spot too, and does not put a foot on the patch
    result, record, _ = _walk("probe_walk", DATA / "follower_offset.toml")
    assert result["outcome"] != "fell", record["reason"]
    assert result["collapses_encountered"] == result["collapses_detected"]


def test_a_walk_without_probes_falls_on_an_untested_foothold() -> None:
    result, record, testbed = _walk("plain_walk", "experiment-a")
    fall = explain_fall(result, record, testbed)
    assert (fall.kind, fall.leg, fall.region) == ("untested", "FR", "foam-1")
    assert "No probe had been made on this patch" in fall.text


def _testbed() -> Layout:
    doc = {
        "name": "t",
        "length": 2.0,
        "width": 1.0,
        "panel_width": 0.09,
        "height": 0.3,
        "goal_x": 1.45,
        "start": {"x": 0.4, "y": 0.0, "yaw": 0.0},
        "region": [
            {"name": "big", "x": 1.2, "y": -0.3, "size_x": 0.4, "size_y": 0.3,
             "material": "styrofoam"},
        ],
    }  # fmt: skip
    return parse_testbed(Table(doc, Path("t.toml"), ""), load_materials())


def _record(**over: Any) -> dict[str, Any]:
    end = [
        {"leg": leg, "x": 0.5, "y": y, "z": 0.0, "stance": True, "foothold": 0, "load_n": 15.0}
        for leg, y in (("FL", 0.3), ("ML", 0.3), ("BL", 0.3), ("MR", -0.3), ("BR", -0.3))
    ]
    end.append({"leg": "FR", "x": 1.1, "y": -0.3, "z": 0.0, "stance": True, "foothold": 1,
                "load_n": 0.0})  # fmt: skip
    record: dict[str, Any] = {
        "reason": "body dropped 4.0 cm (t=50.00 s)",
        "probes": [],
        "footholds": [
            {"id": 0, "x": 0.5, "y": 0.3, "state": "start", "limit_n": None, "probed_by": None},
            {"id": 1, "x": 1.1, "y": -0.3, "state": "tested", "limit_n": 30.0, "probed_by": "FR"},
        ],
        "collapses": [],
        "end": end,
    }
    record.update(over)
    return record


def test_a_patch_giving_way_under_its_tested_load_limit_broken() -> None:
    event = {"time": 40.0, "region": 0, "leg": "FR", "load": 35.0, "probing": False}
    fall = explain_fall({"sim_time_s": 50.0}, _record(collapses=[event]), _testbed())
    assert (fall.kind, fall.leg, fall.region) == ("under_weight", "FR", "big")
    assert "above the tested 30.0 N" in fall.text


def test_a_patch_giving_way_as_a_whole_under_another_feet_probe() -> None:
    probe = {"leg": "MR", "x": 1.35, "y": -0.3, "t_start": 39.0, "t_end": 41.0}
    event = {"time": 40.0, "region": 0, "leg": "MR", "load": 12.0, "probing": True}
    fall = explain_fall({}, _record(collapses=[event], probes=[probe]), _testbed())
    assert (fall.kind, fall.leg) == ("same_patch", "FR")
    assert "MR's probe (25 cm away) found the patch and broke it as a whole" in fall.text
    assert "inside the patch's edge" not in fall.text  # FR stood 10 cm inside it


def test_a_foothold_tested_on_a_patch_edge_and_lost_when_the_patch_broke() -> None:
    """random-7-00177 and -00324 (kinematic): FR's probe point lay 0.8 cm inside a patch's
    edge, its sphere foot leaned on the ground beyond, and the patch held its share of the
    push; MR's probe broke the patch in the period the robot fell, before MR's probe record
    was written."""
    event = {"time": 40.0, "region": 0, "leg": "MR", "load": 12.0, "probing": True}
    record = _record(collapses=[event])
    record["footholds"][1].update(x=1.008)
    record["end"][-1].update(x=1.008)
    fall = explain_fall({}, record, _testbed())
    assert (fall.kind, fall.leg) == ("same_patch", "FR")
    assert "0.8 cm inside the patch's edge" in fall.text and "1.5 cm sphere" in fall.text
    assert "MR's probe (still under way when the robot fell)" in fall.text


def test_a_foot_off_the_platform_and_a_tip_without_a_hole() -> None:
    off = _record()
    off["end"][5].update(x=2.3)
    assert explain_fall({}, off, _testbed()).kind == "off_platform"
    fall = explain_fall({}, _record(reason="tipped over at t=12.00 s (CoM outside)"), _testbed())
    assert (fall.kind, fall.leg) == ("tipped", None)
    assert "t=12.00 s" in fall.text


@pytest.mark.parametrize("stance", [True, False])
def test_a_swinging_foot_over_a_hole_is_not_the_one_that_fell(stance: bool) -> None:
    event = {"time": 40.0, "region": 0, "leg": "FR", "load": 12.0, "probing": True}
    record = _record(collapses=[event])
    record["end"][5]["stance"] = stance
    fall = explain_fall({}, record, _testbed())
    assert fall.kind == ("other" if stance else "tipped")


def test_kinematic_loads_balance_about_the_real_centre_of_mass() -> None:
    """Legs reaching forward move the CoM ahead of the body origin; the ideal robot's loads
    must balance the weight about that CoM (sum f x = W c_x), not about the body origin."""
    from bt_probe.backends.kinematic import KinematicBackend
    from bt_probe.model.leg_set import leg_set
    from bt_probe.model.pose import Pose
    from bt_probe.model.robot_description import load_robot
    from bt_probe.walk.gait import initial_stance

    robot = load_robot("hexapod")
    legs = leg_set(robot)
    body = Pose(0.6, 0.0, robot.stance.body_height)
    # every foot 6 cm ahead of its start spot: the whole leg mass leans forward
    xy = initial_stance(robot, body.xy, body.yaw, robot.gait.default, robot.gait.stance)
    start = body.to_body(np.column_stack([xy, np.zeros(len(robot.legs))]))
    q, err = legs.ik(start + np.array([0.06, 0.0, 0.0]), None, tol=1e-9)
    assert err.max() < 1e-6
    backend = KinematicBackend(load_testbed("flat"))
    backend.start(robot, body, q)
    com = body.to_world(legs.centre_of_mass(q, robot.body.mass))
    assert com[0] - body.x > 0.005  # the CoM is well ahead of the body origin
    loads = backend.truth().foot_loads
    assert loads is not None
    feet = backend.feet_world()
    assert loads.sum() == pytest.approx(robot.weight, rel=1e-9)
    assert float(loads @ feet[:, 0]) / robot.weight == pytest.approx(com[0], abs=1e-9)
    assert float(loads @ feet[:, 1]) / robot.weight == pytest.approx(com[1], abs=1e-9)
