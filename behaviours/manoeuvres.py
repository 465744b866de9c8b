"""The walk's shared manoeuvres: pose the CoM safely, swing a foot, put a foot back.

A `Walker` is a robot and the walk's foothold ledger, with the moves every walking behaviour
makes. Each move is a generator: one `yield` per control period, the behaviour's status as
its return value, so a behaviour composes them with `yield from` and never blocks.

This is where the numerical stack comes in (numpy, the geometry, posing): behaviour modules
import it when a walk first runs, not when a tree is loaded, drawn or validated.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterable

import numpy as np
from py_trees.common import Status

from bt_probe.robot.facade import Robot
from bt_probe.walk.footholds import FootholdLedger
from bt_probe.walk.geometry import (
    favourable_point,
    polygon_centroid,
    stability_margin,
    support_polygon,
    workspace_circles,
)
from bt_probe.walk.motion import PolylineMove, swing_path
from bt_probe.walk.posing import PosingLimits, pose_path

#: A manoeuvre: one control period per yield, a py_trees status at the end.
Task = Generator[None, None, Status]


def on_ground(xy: np.ndarray) -> np.ndarray:
    """The point (world, m) on the support plane under `xy`."""
    return np.array([xy[0], xy[1], 0.0])


class Walker:
    """A robot and its foothold ledger, and the manoeuvres walking behaviours share."""

    def __init__(self, robot: Robot, ledger: FootholdLedger) -> None:
        self.robot = robot
        self.ledger = ledger

    # -- where the robot stands -----------------------------------------------------------

    def support(self, exclude: Iterable[int] = ()) -> np.ndarray:
        """Indices of the stance legs, less `exclude`."""
        r = self.robot
        skip = set(exclude)
        return np.array([i for i in range(r.n) if r.stance[i] and i not in skip], dtype=int)

    def margin(self, legs: np.ndarray | None = None) -> float:
        """The CoM's stability margin (m) over `legs` (default: every stance leg)."""
        r = self.robot
        legs = self.support() if legs is None else legs
        return float(stability_margin(r.body.xy, r.feet[legs, :2]))

    def workspace(self, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Workspace discs W_ci for feet at `feet` (n x 3, world)."""
        r = self.robot
        return workspace_circles(feet[:, :2], r.shoulders_xy(), r.workspace_radii(feet))

    def limits(self, legs: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> PosingLimits:
        """Posing constraints with `legs` supporting, within the discs `centres`, `radii`."""
        r = self.robot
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
        sp = support_polygon(self.robot.feet[legs, :2])
        goal = polygon_centroid(sp)
        fp = favourable_point(goal, sp, centres, radii)
        return goal if fp is None else fp

    # -- moves ------------------------------------------------------------------------------

    def pose_to(self, goal: np.ndarray, lim: PosingLimits) -> Task:
        """Move the CoM along a safe posing path towards `goal`, then re-position the feet."""
        r = self.robot
        path = pose_path(r.body.xy, goal, lim, r.desc.motion.posing_step)
        yield from self.follow_body(path.points)
        r.reposition_feet(r.desc.motion.reposition_gain)
        return Status.SUCCESS

    def follow_body(self, points: np.ndarray) -> Task:
        """Carry the body origin along `points` (world xy) at the body speed."""
        r = self.robot
        move = PolylineMove(points, r.desc.motion.body_speed)
        t0 = r.time
        while True:
            r.set_body_xy(move.at(r.time - t0))
            if move.done(r.time - t0):
                return Status.SUCCESS
            yield

    def move_foot(self, index: int, points: np.ndarray, speed: float | None = None) -> Task:
        """Drive foot `index` along `points` (world, m) at `speed` (default: the foot speed)."""
        r = self.robot
        move = PolylineMove(points, speed or r.desc.motion.foot_speed)
        t0 = r.time
        while True:
            r.set_foot(index, move.at(r.time - t0))
            if move.done(r.time - t0):
                return Status.SUCCESS
            yield

    def rise_slowly(self, index: int, going: Callable[[], bool]) -> Task:
        """Raise a foot at the unload speed, a control period a step, for as long as
        `going()`."""
        r = self.robot
        dt = r.desc.control_period
        while going():
            step = np.array([0.0, 0.0, r.desc.motion.unload_speed * dt])
            r.set_foot(index, r.feet[index] + step)
            t = r.time
            yield
            dt = max(r.time - t, 0.0)  # the backend's own period, which may differ
        return Status.SUCCESS

    def unload(self, index: int) -> Task:
        """Raise foot `index` at the unload speed until it carries less than the contact
        force (at most the probe depth): a loaded foot lifted at swing speed drops the body
        onto the other feet, and that jolt loads them past what the force model gives them
        (seen on PyBullet: 50 N on a foot the model gives 40, over its foothold's 48 N
        limit)."""
        r = self.robot
        m = r.desc.motion
        z0 = float(r.feet[index, 2])

        def loaded() -> bool:
            rise = r.feet[index, 2] - z0
            return bool(r.loads[index] >= m.contact_force and rise < m.probe_depth)

        yield from self.rise_slowly(index, loaded)
        return Status.SUCCESS

    def swing(self, index: int, target: np.ndarray) -> Task:
        """Lift foot `index` off the ground, carry it over `target` and set it down there;
        with the robot's `motion.unload_before_swing`, unloaded first."""
        r = self.robot
        if r.desc.motion.unload_before_swing:
            yield from self.unload(index)
        r.stance[index] = False
        yield from self.move_foot(
            index, swing_path(r.feet[index].copy(), target, r.desc.gait.swing_height)
        )
        return Status.SUCCESS

    def land(self, index: int, point: np.ndarray) -> None:
        """Foot `index` now stands at `point`: in stance, and planned there."""
        self.robot.stance[index] = True
        self.robot.plan_foot(index, point)

    def return_foot(self, index: int, leg: str) -> Task:
        """Put a lifted foot back on the spot it stood on, stand on all legs, re-centre."""
        r = self.robot
        spot = self.ledger.spot[leg]
        yield from self.swing(index, np.array([spot[0], spot[1], 0.0]))
        self.land(index, r.feet[index].copy())
        legs = self.support()
        centres, radii = self.workspace(r.feet)
        goal = self.centroid_goal(legs, centres, radii)
        yield from self.pose_to(goal, self.limits(legs, centres, radii))
        return Status.SUCCESS

    def step_to(self, index: int, target: np.ndarray) -> Task:
        """A non-probing step: CoM to the SP centroid without the leg (within the allowable
        region, the leg's disc around `target`), then swing the foot onto `target`.

        FAILURE, with the foot still standing, when the other legs cannot hold the robot."""
        r = self.robot
        legs = self.support(exclude=[index])
        feet = r.feet.copy()
        feet[index] = target
        centres, radii = self.workspace(feet)
        lim = self.limits(legs, centres, radii)
        yield from self.pose_to(self.centroid_goal(legs, centres, radii), lim)
        if self.margin(legs) <= 0.0:
            return Status.FAILURE
        yield from self.swing(index, target)
        self.land(index, target)
        return Status.SUCCESS
