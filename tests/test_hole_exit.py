"""A foot lifted out of the hole its push broke, in PyBullet: the sphere, partly under the
panel's edge at the bottom, must not catch on the panel's underside and drag the body down.

FR is brought over a balsa tile 8 mm inside its side edge (less than the foot's 1.5 cm radius)
and driven 4 cm down through it, then `probing.lift_clear` takes it out, as after a collapsed
probe. Lifted straight up at the foot speed (before the careful rise) it pulled 8 N down on
the panel's underside and the foot beside it took 16 N more; rising at the unload speed and
backing off when it feels the pull, it comes out with the others within a few newtons.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tile_rig import FR, FR_X, FR_Y, stand, tile_testbed

from bt_probe.behaviours import probing
from bt_probe.behaviours.manoeuvres import Task, Walker
from bt_probe.model.robot_description import load_robot
from bt_probe.robot.facade import Robot
from bt_probe.walk.footholds import FootholdLedger

#: Where FR pushes: 3 cm ahead of where it stands.
AHEAD = 0.03


def drive(robot: Robot, task: Task, loads: list[np.ndarray]) -> None:
    """Run one manoeuvre to its end, a control period a yield, keeping the true foot loads."""
    for _ in task:
        robot.apply()
        robot.step()
        truth = robot.backend.truth()
        assert truth.foot_loads is not None
        loads.append(truth.foot_loads.copy())


@pytest.mark.parametrize("inside", [0.008, 0.011])
def test_a_foot_lifted_out_of_a_hole_by_a_panels_edge_does_not_drag_the_body(
    tmp_path: Path, inside: float
) -> None:
    desc = load_robot("hexapod")
    point = np.array([FR_X + AHEAD, FR_Y, 0.0])
    # the tile's side edge `inside` beyond the point, across the track
    tile = tile_testbed(tmp_path, x=point[0], material="balsa", y=FR_Y + inside - 0.04)
    robot = stand(desc, tile, "pybullet")
    try:
        w = Walker(robot, FootholdLedger.start(desc, robot.feet_xy(), 0.0, "forward", "symmetric"))
        before: list[np.ndarray] = []
        for _ in range(50):  # settle on six feet
            robot.apply()
            robot.step()
        robot.stance[FR] = False
        here, over = robot.feet[FR].copy(), probing.above(w, point)
        up = here + np.array([0.0, 0.0, 0.01])
        drive(robot, w.move_foot(FR, np.array([here, up, over])), before)
        down = point - np.array([0.0, 0.0, desc.motion.probe_depth])
        drive(robot, w.move_foot(FR, np.array([over, down]), desc.motion.probe_speed), before)
        truth = robot.backend.truth()
        assert len(truth.collapses) == 1 and robot.feet_measured[FR, 2] < -0.02  # in the hole
        others = [i for i in range(robot.n) if i != FR]
        standing = float(before[-1][others].max())
        lifting: list[np.ndarray] = []
        drive(robot, probing.lift_clear(w, FR, point), lifting)
        lift = np.array(lifting)
        assert robot.feet_measured[FR, 2] > 0.0  # out, over the point
        assert lift[:, FR].min() > -7.0  # a brief tug on the underside at most (-8.3 N before)
        assert lift[:, others].max() < standing + 10.0  # +4.8 N (+15.9 N before)
        assert robot.backend.truth().fell is None
    finally:
        robot.backend.close()
