"""docs/ros2.md's node, without ROS: what py_trees_ros does to a bt_probe tree.

py_trees_ros's BehaviourTree sets the tree up a second time (its `setup` relays `node=` and
the caller's keywords to every behaviour) and ticks it from a timer, with the robot's apply
and step in a post-tick handler. ROS 2 cannot be installed here, so this test does the same
with py_trees' own BehaviourTree, which py_trees_ros extends, and checks the walk is the one
`run_walk` gives.
"""

from __future__ import annotations

import py_trees
from py_trees.common import Status

import bt_probe
from bt_probe.run.runner import prepare
from bt_probe.walk import blackboard_schema as bb


def test_a_second_setup_and_a_post_tick_handler_walk_as_bt_probe_run_does() -> None:
    expected = bt_probe.run_walk("probe_walk", testbed="experiment-a")
    assert expected.outcome == "crossed"

    walk = prepare(bt_probe.RunSpec(tree="probe_walk", testbed="experiment-a"))
    robot = walk.robot
    tree = py_trees.trees.BehaviourTree(walk.tree.root)
    tree.setup(timeout=15.0, node=object(), robot=robot, clock=lambda: robot.time)
    ended: list[Status] = []

    def one_period(t: py_trees.trees.BehaviourTree) -> None:
        robot.apply()
        robot.step()
        if t.root.status != Status.RUNNING:
            ended.append(t.root.status)

    try:
        for _ in range(20_000):
            tree.tick(post_tick_handler=one_period)
            if ended:
                break
    finally:
        tree.interrupt()
        walk.backend.close()
    assert ended == [Status.SUCCESS]
    assert py_trees.blackboard.Blackboard.get(bb.STEPS) == expected.result.steps
    assert round(robot.time, 6) == round(expected.result.sim_time_s, 6)
    probes = py_trees.blackboard.Blackboard.get(bb.PROBES)
    assert [(p.leg, p.foothold, p.outcome) for p in probes] == [
        (p.leg, p.foothold, p.outcome) for p in expected.probes
    ]
