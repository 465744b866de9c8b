"""One control period of a walk, the same everywhere a tree drives a robot.

The runner, the test kit and probe-dataset generation all advance a robot with `tick`, so a
behaviour tested one tick at a time runs exactly as it runs in a walk (DESIGN.md §2).
`Ticker` makes any behaviour or subtree the root of a tree and ticks it that way.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.robot.facade import Robot
from bt_probe.walk.geometry import stability_margin

#: A `Ticker.run` stops after this many ticks unless told otherwise (about 200 s simulated
#: at the hexapod's 20 ms control period: far longer than any single behaviour takes).
DEFAULT_MAX_TICKS = 10_000


def tick(tree: py_trees.trees.BehaviourTree, robot: Robot) -> Status:
    """Tick the tree, send its commands, step the robot; the root's status after.

    During `tree.tick()` the behaviours set the robot's task-space commands (body pose, foot
    targets) and read the loads of the last period; `robot.apply()` levels the loads and
    solves IK, handing joint targets to the backend; `robot.step()` advances the backend one
    control period and reads joint positions and torques back into loads and foot positions.
    """
    tree.tick()
    robot.apply()
    robot.step()
    return tree.root.status


def stability_margin_now(robot: Robot) -> float | None:
    """The CoM's signed distance to the polygon of the stance feet, as the runner measures it.

    Returns None while fewer than three feet stand (no polygon to measure against).
    """
    stance = np.flatnonzero(robot.stance)
    if len(stance) < 3:
        return None
    return float(stability_margin(robot.body.xy, robot.feet[stance, :2]))


class Ticker:
    """One behaviour or subtree as the root of a `py_trees.trees.BehaviourTree`, ticked like
    the runner ticks a walk.

    Construction calls `tree.setup(robot=robot, detector=detector)`, so walking behaviours
    get their robot handle as in a run. Each `tick()` is one control period: `tree.tick()`,
    `robot.apply()`, `robot.step()`. After every tick the ticker appends the root's status
    to `history` and the stability margin (`stability_margin_now`) to `margins`.

    Args:
        root: any py_trees behaviour (a single behaviour or a composite).
        robot: the robot the behaviours command, e.g. from `make_robot`.
        detector: handed to `setup` as `detector=` (ProbeStep's collapse detector; None for
            the default).

    Attributes:
        tree: the py_trees tree around `root`.
        robot: the robot.
        history: the root's status after every tick so far.
        margins: the stability margin after every tick so far (None with < 3 stance feet).
    """

    def __init__(self, root: Behaviour, robot: Robot, detector: Any = None) -> None:
        self.robot = robot
        self.tree = py_trees.trees.BehaviourTree(root)
        self.tree.setup(robot=robot, detector=detector)
        self.history: list[Status] = []
        self.margins: list[float | None] = []

    @property
    def root(self) -> Behaviour:
        return self.tree.root

    @property
    def status(self) -> Status:
        """The root's status after the last tick (INVALID before the first)."""
        return self.tree.root.status

    @property
    def ticks(self) -> int:
        """How many ticks this ticker has run."""
        return len(self.history)

    def tick(self) -> Status:
        """Run one control period (`tick`, as the runner does); the root's status after it."""
        status = tick(self.tree, self.robot)
        self.history.append(status)
        self.margins.append(stability_margin_now(self.robot))
        return status

    def run(
        self,
        max_ticks: int = DEFAULT_MAX_TICKS,
        each: Callable[[Ticker], None] | None = None,
    ) -> list[Status]:
        """Tick until the root's status is not RUNNING, or `max_ticks` ticks have run.

        Args:
            max_ticks: the most ticks to run in this call.
            each: called with this ticker after every tick (after the backend stepped),
                for checks that must hold tick by tick.

        Returns:
            The statuses of the ticks of this call, in order. Its last entry is RUNNING only
            when the limit was hit.
        """
        out: list[Status] = []
        for _ in range(max_ticks):
            status = self.tick()
            out.append(status)
            if each is not None:
                each(self)
            if status != Status.RUNNING:
                break
        return out

    def statuses(self) -> list[tuple[Status, int]]:
        """This ticker's whole `history`, compressed into runs (see `statuses`)."""
        return statuses(self.history)

    def min_margin(self) -> float | None:
        """The smallest stability margin over every tick so far (None if never measured)."""
        measured = [m for m in self.margins if m is not None]
        return min(measured) if measured else None


def statuses(sequence: Iterable[Status]) -> list[tuple[Status, int]]:
    """Compress a status sequence into runs of equal statuses.

    >>> statuses([Status.RUNNING, Status.RUNNING, Status.SUCCESS])
    [(<Status.RUNNING: 'RUNNING'>, 2), (<Status.SUCCESS: 'SUCCESS'>, 1)]
    """
    runs: list[tuple[Status, int]] = []
    for status in sequence:
        if runs and runs[-1][0] == status:
            runs[-1] = (status, runs[-1][1] + 1)
        else:
            runs.append((status, 1))
    return runs
