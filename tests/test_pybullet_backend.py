"""The PyBullet backend behind the Backend protocol: standing, loads, the force estimate against
contact ground truth, tile release, falls, determinism, and a short physics walk.

Loads here are estimated as the Robot facade does (F = pinv(J^T) tau, vertical load = -F_z in
the world) with the legs' own weights taken out (`gravity_body`), as the facade does for a
physical backend.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pybullet as pb
import pytest
from tile_rig import FR, push_down, stand, tile_testbed

from bt_probe.backends import pybullet_sim
from bt_probe.backends.pybullet_sim import platform_pieces
from bt_probe.model.robot_description import RobotDescription, load_robot
from bt_probe.model.testbed import load_testbed
from bt_probe.robot.facade import Robot
from bt_probe.run.runner import RunSpec, run

if TYPE_CHECKING:  # not imported at run time: pytest would try to collect a class Test...
    pass


@pytest.fixture(scope="module")
def desc() -> RobotDescription:
    return load_robot("hexapod")


def estimated_loads(robot: Robot) -> np.ndarray:
    """Vertical foot loads from the sensed torques, link weights compensated (N, per leg)."""
    s = robot.backend.sense()
    rot = robot.body.rotation()
    g = rot.T @ np.array([0.0, 0.0, -robot.desc.gravity])
    return np.array(
        [
            -(rot @ leg.foot_force(s.q[i], s.tau[i], gravity_body=g))[2]
            for i, leg in enumerate(robot.legs)
        ]
    )


def tick(robot: Robot) -> None:
    robot.apply()
    robot.step()


# -- standing on flat ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def standing(desc: RobotDescription) -> dict[str, np.ndarray | float | str | None]:
    """Three seconds of standing still on `flat`: heights, true and estimated loads."""
    robot = stand(desc, load_testbed("flat"))
    backend = robot.backend
    heights, truth, estimate = [], [], []
    try:
        while robot.time < 3.0:
            tick(robot)
            t = backend.truth()
            heights.append(t.body.z)
            truth.append(t.foot_loads)
            estimate.append(estimated_loads(robot))
        fell = backend.truth().fell
    finally:
        backend.close()
    return {
        "height": np.array(heights),
        "truth": np.array(truth),
        "estimate": np.array(estimate),
        "fell": fell,
    }


def test_stands_still_at_the_stance_height(standing, desc: RobotDescription) -> None:
    assert standing["fell"] is None
    h = standing["height"]
    assert abs(h[-1] - desc.stance.body_height) < 5e-3
    assert np.ptp(h[len(h) // 2 :]) < 1e-3  # still: no drift or bounce in the last 1.5 s


def test_feet_carry_the_body_weight(standing, desc: RobotDescription) -> None:
    total = standing["truth"].sum(axis=1)
    assert np.all(np.abs(total - desc.weight) < 0.03 * desc.weight)
    assert np.all(standing["truth"][-1] > 1.0)  # all six feet bear load


def test_force_estimate_matches_contact_truth(
    standing, desc: RobotDescription, record_property: Callable[[str, object], None]
) -> None:
    err = np.median(np.abs(standing["estimate"] - standing["truth"]), axis=0)
    percent = 100.0 * err / desc.weight
    per_leg = dict(zip(desc.leg_names, percent.round(3).tolist(), strict=True))
    record_property("median_error_percent_of_weight", per_leg)
    assert np.all(percent <= 5.0), per_leg


def test_clock_counts_whole_physics_steps(desc: RobotDescription) -> None:
    robot = stand(desc, load_testbed("flat"))
    backend = robot.backend
    try:
        assert backend.time == 0.0
        assert backend.substeps == round(desc.control_period * pybullet_sim.PHYSICS_HZ)
        for _ in range(3):
            tick(robot)
        assert backend.time == 3 * backend.substeps / pybullet_sim.PHYSICS_HZ
        assert robot.sensed is not None and robot.sensed.time == backend.time
    finally:
        backend.close()
    backend.close()  # idempotent
    assert backend.truth().body.z == pytest.approx(desc.stance.body_height, abs=5e-3)


# -- tiles -------------------------------------------------------------------------------------


def test_tile_releases_when_pushed_past_its_strength(tmp_path: Path, desc) -> None:
    robot = stand(desc, tile_testbed(tmp_path, strength=20.0))
    backend = robot.backend
    try:
        assert backend.truth().collapses == []
        loads = []
        push = push_down(robot, FR, depth=0.02)
        while robot.time < 1.0:
            next(push)
            loads.append(backend.truth().foot_loads[FR])
            if backend.truth().collapses:
                break
        events = backend.truth().collapses
        assert len(events) == 1, max(loads)
        e = events[0]
        assert (e.region, e.leg, e.probing) == (0, "FR", True)
        assert 20.0 < e.load < 26.0
        assert max(loads) < 26.0
        for _ in range(25):  # half a second: the tile is gone and the foot finds nothing
            next(push)
        assert backend.truth().foot_loads[FR] == pytest.approx(0.0, abs=1e-9)
        tile_z = pb.getBasePositionAndOrientation(backend.tiles[0], physicsClientId=backend.client)
        assert tile_z[0][2] < -0.2  # fallen into the pit
        assert backend.truth().fell is None  # a probe through a tile is not a fall
        assert len(backend.truth().collapses) == 1  # latched
    finally:
        backend.close()


def test_tile_holds_below_its_strength(tmp_path: Path, desc) -> None:
    sand = """
[[region]]
name = "sand"
x = 0.345
y = -0.3
size_x = 0.08
size_y = 0.08
material = "sand"
"""
    robot = stand(desc, tile_testbed(tmp_path, strength=60.0, extra=sand))
    backend = robot.backend
    try:
        assert backend.truth().foot_loads[4] > 5.0  # MR stands on the (static, soft) sand tile
        loads = []
        push = push_down(robot, FR, depth=0.01)
        while robot.time < 1.0:
            next(push)
            loads.append(backend.truth().foot_loads[FR])
        assert max(loads) > 25.0  # well past the strength that broke the tile above
        t = backend.truth()
        assert t.collapses == []
        assert t.fell is None
    finally:
        backend.close()


def test_platform_pieces_cut_out_the_regions() -> None:
    tb = load_testbed("experiment-a")
    pieces = np.array(platform_pieces(tb))
    area = float(((pieces[:, 2] - pieces[:, 0]) * (pieces[:, 3] - pieces[:, 1])).sum())
    regions = sum(r.size_x * r.size_y for r in tb.regions)
    assert area == pytest.approx(tb.length * tb.width - regions, abs=1e-9)
    for x0, y0, x1, y1 in tb.region_bounds:  # no piece reaches into a region
        dx = np.minimum(pieces[:, 2], x1) - np.maximum(pieces[:, 0], x0)
        dy = np.minimum(pieces[:, 3], y1) - np.maximum(pieces[:, 1], y0)
        assert not np.any((dx > 1e-9) & (dy > 1e-9))
    flat = platform_pieces(load_testbed("flat"))
    assert len(flat) == math.ceil(tb.length / tb.panel_width - 1e-9)  # one box per panel


# -- falls -------------------------------------------------------------------------------------


def test_a_tilted_body_is_a_fall(desc: RobotDescription) -> None:
    robot = stand(desc, load_testbed("flat"))
    backend = robot.backend
    try:
        tick(robot)
        assert backend.truth().fell is None
        pos, _ = pb.getBasePositionAndOrientation(backend.robot_id, physicsClientId=backend.client)
        tilt = pybullet_sim.FALL_TILT + 0.1
        orn = pb.getQuaternionFromEuler([tilt, 0.0, 0.0])
        pb.resetBasePositionAndOrientation(
            backend.robot_id, [pos[0], pos[1], pos[2] + 0.2], orn, physicsClientId=backend.client
        )
        tick(robot)
        assert backend.truth().fell is not None and "tilted" in backend.truth().fell
    finally:
        backend.close()


def test_weight_on_the_pit_floor_is_a_fall(desc: RobotDescription) -> None:
    robot = stand(desc, load_testbed("flat"))
    backend = robot.backend
    try:
        tick(robot)
        # Carry the standing robot past the far edge, feet just above the pit floor.
        pos, orn = pb.getBasePositionAndOrientation(
            backend.robot_id, physicsClientId=backend.client
        )
        z = pos[2] - backend.testbed.height + 0.002
        far = backend.testbed.length + 0.6
        pb.resetBasePositionAndOrientation(
            backend.robot_id, [far, pos[1], z], orn, physicsClientId=backend.client
        )
        for _ in range(10):
            tick(robot)
        assert backend.truth().fell is not None and "pit" in backend.truth().fell
    finally:
        backend.close()


# -- determinism -------------------------------------------------------------------------------


def _scripted_run(desc: RobotDescription, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """A fixed motion: the body sways while FL lifts and sets down again."""
    robot = stand(desc, load_testbed("flat"))
    backend = robot.backend
    body0, fl0 = robot.body, robot.feet[0].copy()
    qs, taus = [], []
    try:
        for k in range(periods):
            t = k * desc.control_period
            robot.set_body_xy(body0.xy + np.array([0.01 * math.sin(2.0 * t), 0.0]))
            lift = 0.03 * max(0.0, math.sin(math.pi * t / 2.0))
            robot.set_foot(0, fl0 + np.array([0.0, 0.0, lift]))
            tick(robot)
            s = backend.sense()
            qs.append(np.concatenate(s.q))
            taus.append(np.concatenate(s.tau))
    finally:
        backend.close()
    return np.array(qs), np.array(taus)


def test_runs_repeat_bit_for_bit(desc: RobotDescription) -> None:
    q1, tau1 = _scripted_run(desc, 200)
    q2, tau2 = _scripted_run(desc, 200)
    assert np.array_equal(q1, q2)
    assert np.array_equal(tau1, tau2)
    assert np.ptp(q1[:, 2]) > 0.05  # the script really moved the joints


# -- a physics walk ----------------------------------------------------------------------------


@pytest.mark.slow
def test_probe_walk_stops_before_a_double_collapse() -> None:
    result, record = run(
        RunSpec(tree="probe_walk", testbed="double-collapse", backend="pybullet", max_time=60.0),
        progress=False,
    )
    assert result.outcome == "stopped", record["reason"]
    assert (result.collapses_encountered, result.collapses_detected) == (2, 2)
    assert [c["leg"] for c in record["collapses"]] == ["FR", "FR"]
    assert all(c["probing"] for c in record["collapses"])


def _preloaded_error(
    desc: RobotDescription, gain: float, periods: int = 100
) -> tuple[float, float]:
    """|measured - predicted| load (N) on FR after `periods` with FR commanded 3 mm into the
    ground (a foothold 3 mm higher than the model thinks), load levelling at `gain`; and the
    spread (max - min, N) of FR's load over the last 25 periods (an oscillating loop shows)."""
    import dataclasses

    from bt_probe.walk.force_model import predicted_forces

    d = dataclasses.replace(desc, motion=dataclasses.replace(desc.motion, load_levelling_gain=gain))
    robot = stand(d, load_testbed("flat"))
    try:
        robot.feet[FR, 2] = -0.003
        last = []
        for _ in range(periods):
            tick(robot)
            last = [*last[-24:], float(robot.loads[FR])]
        predicted = predicted_forces(robot.body.xy, robot.feet[:, :2], robot.weight)
        return float(abs(robot.loads[FR] - predicted[FR])), max(last) - min(last)
    finally:
        robot.backend.close()


def test_load_levelling_takes_back_a_preload(desc: RobotDescription) -> None:
    # without levelling the 3 mm make FR carry far more than the model's share; with it the
    # error left is a small fraction of that, and the loop has settled
    assert desc.motion.load_levelling_gain > 0.0
    unlevelled, _ = _preloaded_error(desc, 0.0)
    levelled, spread = _preloaded_error(desc, desc.motion.load_levelling_gain)
    assert unlevelled > 3.0, unlevelled
    assert levelled < 0.2 * unlevelled, (levelled, unlevelled)
    assert spread < 0.5, spread  # settled, not oscillating (gain 0.2 gives 0.84 N here)
