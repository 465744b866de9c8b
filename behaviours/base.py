"""What every walking behaviour shares: the robot handle, ticked motions, safe termination.

A walking behaviour writes its work as a generator (`run`): each `yield` hands control back
for one control period, so `update` never blocks and the robot advances one tick at a time.
The generator's return value is the behaviour's final status. Shared manoeuvres (pose the
CoM along a safe path, swing a foot, put a foot back where it stood) live here once.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from bt_probe.bt.ports import PortedBehaviour
from bt_probe.robot.facade import Robot
from bt_probe.walk import blackboard_schema as bb
from bt_probe.walk.footholds import FootholdLedger
from bt_probe.walk.geometry import (
    favourable_point,
    polygon_centroid,
    support_polygon,
    workspace_circles,
)
from bt_probe.walk.motion import PolylineMove, swing_path
from bt_probe.walk.posing import PosingLimits, pose_path

Task = Generator[None, None, Status]


class WalkBehaviour(PortedBehaviour):
    """Base of the walking behaviours: `setup(robot=...)`, then `run()` ticked to completion."""

    READS: tuple[str, ...] = (bb.FOOTHOLDS,)
    WRITES: tuple[str, ...] = ()

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.robot: Robot | None = None
        self._task: Task | None = None

    def setup(self, **kwargs: Any) -> None:
        """Take the robot handle (`robot=`); a tree without one can still be built and drawn."""
        self.robot = self.need_robot(kwargs)

    def initialise(self) -> None:
        self._task = self.run()

    def update(self) -> Status:
        assert self._task is not None
        try:
            next(self._task)
        except StopIteration as done:
            return done.value
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        """Drop the task. Interrupted mid-motion, the robot simply holds its last command."""
        self._task = None

    def run(self) -> Task:  # pragma: no cover - abstract
        raise NotImplementedError
        yield

    # -- helpers ---------------------------------------------------------------------------

    @property
    def ledger(self) -> FootholdLedger:
        return self.blackboard.get(bb.FOOTHOLDS)

    def _r(self) -> Robot:
        if self.robot is None:
            raise RuntimeError(f"{self.name}: not set up with a robot")
        return self.robot

    def support(self, exclude: Iterable[int] = ()) -> np.ndarray:
        """Indices of the stance legs, less `exclude`."""
        r = self._r()
        skip = set(exclude)
        return np.array([i for i in range(r.n) if r.stance[i] and i not in skip], dtype=int)

    def workspace(self, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Workspace discs W_ci for feet at `feet` (n x 3, world)."""
        r = self._r()
        return workspace_circles(feet[:, :2], r.shoulders_xy(), r.workspace_radii(feet))

    def limits(self, legs: np.ndarray) -> PosingLimits:
        """Posing constraints with `legs` supporting and the feet as they are now."""
        r = self._r()
        centres, radii = self.workspace(r.feet)
        return self._limits(legs, centres, radii)

    def _limits(self, legs: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> PosingLimits:
        r = self._r()
        m = r.desc.motion
        limits = self.ledger.limits()
        standing = np.array([i for i in range(r.n) if r.stance[i] and i not in set(legs)], int)
        return PosingLimits(
            feet_xy=r.feet[legs, :2],
            limits=limits[legs],
            standing_xy=r.feet[standing, :2],
            standing_limits=limits[standing],
            weight=r.weight,
            centres=centres,
            radii=radii,
            min_margin=m.stability_margin,
            limit_margin=m.force_limit_margin,
        )

    def centroid_goal(self, legs: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """The SP centroid, or the point of the allowable region nearest to it."""
        r = self._r()
        sp = support_polygon(r.feet[legs, :2])
        goal = polygon_centroid(sp)
        fp = favourable_point(goal, sp, centres, radii)
        return goal if fp is None else fp

    def pose_to(self, goal: np.ndarray, lim: PosingLimits) -> Task:
        """Move the CoM along a safe posing path towards `goal`, one control period a yield."""
        r = self._r()
        path = pose_path(r.body.xy, goal, lim, r.desc.motion.posing_step)
        yield from self.follow_body(path.points)
        r.reposition_feet(r.desc.motion.reposition_gain)
        return Status.SUCCESS

    def follow_body(self, points: np.ndarray) -> Task:
        r = self._r()
        move = PolylineMove(points, r.desc.motion.body_speed)
        t0 = r.time
        while True:
            r.set_body_xy(move.at(r.time - t0))
            if move.done(r.time - t0):
                return Status.SUCCESS
            yield

    def move_foot(self, index: int, points: np.ndarray, speed: float | None = None) -> Task:
        """Drive foot `index` along `points` (world, m) at the foot speed."""
        r = self._r()
        move = PolylineMove(points, speed or r.desc.motion.foot_speed)
        t0 = r.time
        while True:
            r.set_foot(index, move.at(r.time - t0))
            if move.done(r.time - t0):
                return Status.SUCCESS
            yield

    def swing(self, index: int, target: np.ndarray) -> Task:
        """Lift foot `index` off the ground, carry it over `target` and set it down there."""
        r = self._r()
        r.stance[index] = False
        yield from self.move_foot(
            index, swing_path(r.feet[index].copy(), target, r.desc.gait.swing_height)
        )
        return Status.SUCCESS

    def return_foot(self, index: int, leg: str) -> Task:
        """Put a lifted foot back on the spot it stood on, stand on all legs, re-centre."""
        r = self._r()
        spot = self.ledger.spot[leg]
        yield from self.swing(index, np.array([spot[0], spot[1], 0.0]))
        r.stance[index] = True
        r.plan_foot(index, r.feet[index].copy())
        legs = self.support()
        centres, radii = self.workspace(r.feet)
        goal = self.centroid_goal(legs, centres, radii)
        yield from self.pose_to(goal, self._limits(legs, centres, radii))
        return Status.SUCCESS

    def count_step(self) -> None:
        self.blackboard.set(bb.STEPS, self.blackboard.get(bb.STEPS) + 1, overwrite=True)


def status_of(value: bool) -> Status:
    return Status.SUCCESS if value else Status.FAILURE


__all__ = ["Task", "WalkBehaviour", "py_trees", "status_of"]
