"""The example of docs/testing-behaviours.md, run as part of the suite so the doc stays true.

A user's own behaviour, tested with the test kit's fixtures only (bt_robot, bt_tick,
bt_blackboard) and its `assert_statuses` helper.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from py_trees.common import Status

from bt_probe.bt.ports import Port, PortedBehaviour
from bt_probe.testing import assert_statuses


class WaitForLoad(PortedBehaviour):
    """RUNNING until the foot of `leg` carries at least `force` newtons, then SUCCESS;
    FAILURE after `timeout` seconds of the robot's clock."""

    KIND = "Action"
    PORTS = (
        Port("leg", "input", str, description="the leg to watch"),
        Port("force", "input", float, 10.0, "load to wait for (N)", minimum=0.0),
        Port("timeout", "input", float, 1.0, "give up after this long (s)", minimum=0.0),
    )

    def setup(self, **kwargs: Any) -> None:
        self.robot = self.need_robot(kwargs)

    def initialise(self) -> None:
        self.t0 = self.robot.time

    def update(self) -> Status:
        if self.robot.loads[self.robot.index(self.port("leg"))] >= self.port("force"):
            return Status.SUCCESS
        if self.robot.time - self.t0 >= self.port("timeout"):
            return Status.FAILURE
        return Status.RUNNING


def test_a_standing_foot_is_loaded_at_once(bt_robot, bt_tick):
    robot, _, _ = bt_robot("flat")
    ticker = bt_tick(WaitForLoad(leg="FL", force=5.0), robot)
    assert_statuses(ticker.run(), "S")


def test_waits_for_a_scripted_load_ramp(bt_robot, bt_tick):
    def ramp(t: float, feet: np.ndarray, loads: np.ndarray) -> np.ndarray:
        loads[0] = 40.0 * t  # FL's load grows 40 N/s from the start
        return loads

    robot, _, _ = bt_robot("flat", script=ramp)
    ticker = bt_tick(WaitForLoad(leg="FL", force=21.0), robot)
    # Tick k senses the robot at t = (k - 1) * 20 ms: 21 N comes at t = 0.525 s, between two
    # ticks (sensed loads carry round-off, so a threshold met exactly on a tick is a coin
    # toss); the first tick past it is tick 28, at t = 0.54 s.
    assert_statuses(ticker.run(), "R{27}S")


def test_times_out_on_the_robot_clock(bt_robot, bt_tick):
    def never(t: float, feet: np.ndarray, loads: np.ndarray) -> np.ndarray:
        loads[0] = 0.0
        return loads

    robot, _, _ = bt_robot("flat", script=never)
    ticker = bt_tick(WaitForLoad(leg="FL", force=20.0, timeout=0.2), robot)
    assert_statuses(ticker.run(), "R{10}F")  # 0.2 s is 10 periods of 20 ms


def test_reads_its_threshold_from_the_blackboard(bt_robot, bt_tick, bt_blackboard):
    robot, _, _ = bt_robot("flat")
    behaviour = WaitForLoad(leg="FL", force="{needed}", timeout=0.1)
    bt_blackboard.set(needed=500.0)
    assert_statuses(bt_tick(behaviour, robot).run(), "R+F")
    assert bt_blackboard["needed"] == 500.0
