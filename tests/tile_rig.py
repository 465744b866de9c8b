"""The rig of the tile tests: the hexapod standing on flat wood with one tile by its right
front foot, on either backend, and one foot driven straight down."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bt_probe.backends.kinematic import KinematicBackend
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.model.testbed import load_testbed
from bt_probe.robot.facade import Robot
from bt_probe.walk.gait import initial_stance

if TYPE_CHECKING:  # not at run time: pytest would try to collect a class Test...
    from bt_probe.model.testbed import Testbed

FR = 3  # leg index of the right front foot in the hexapod's file order
FR_X, FR_Y = 0.645, -0.3  # where FR stands in the start stance of `tile_testbed`


def tile_testbed(
    tmp_path: Path,
    x: float = FR_X,
    strength: float | None = None,
    material: str = "styrofoam",
    extra: str = "",
    y: float = FR_Y,
) -> Testbed:
    """Flat wood, the start 0.42 m in, with an 8 x 8 cm tile of `material` centred at
    (`x`, `y`) (under FR's start foot by default), of `strength` N if given; `extra` TOML
    after it."""
    strength_line = "" if strength is None else f"strength_n = {strength}\n"
    path = tmp_path / "tile.toml"
    path.write_text(
        f"""name = "tile"
length = 1.5
width = 1.0
panel_width = 0.09
height = 0.3
start = {{ x = 0.42, y = 0.0, yaw = 0.0 }}
goal_x = 0.95

[[region]]
name = "tile"
x = {x}
y = {y}
size_x = 0.08
size_y = 0.08
material = "{material}"
{strength_line}{extra}""",
        encoding="utf-8",
    )
    return load_testbed(path)


def stand(desc: RobotDescription, testbed: Testbed, backend: str = "pybullet") -> Robot:
    """The hexapod standing in its start stance on `testbed`, on a fresh backend."""
    body = Pose(testbed.start_x, testbed.start_y, desc.stance.body_height, testbed.start_yaw)
    feet = initial_stance(desc, body.xy, body.yaw, desc.gait.default, desc.gait.stance)
    if backend == "pybullet":
        from bt_probe.backends.pybullet_sim import PyBulletBackend

        robot = Robot(desc, PyBulletBackend(testbed))
    else:
        robot = Robot(desc, KinematicBackend(testbed))
    robot.start(body, feet)
    return robot


def push_down(robot: Robot, leg: int, depth: float, speed: float = 0.02) -> Iterator[None]:
    """Drive one foot straight down at `speed` to `depth` below where it stands, then hold."""
    start = robot.feet[leg].copy()
    t0 = robot.time
    while True:
        robot.set_foot(leg, start - np.array([0.0, 0.0, min(speed * (robot.time - t0), depth)]))
        robot.apply()
        robot.step()
        yield
