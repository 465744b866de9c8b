"""Footholds: where each leg steps next (Sec. VI-C) and what every foothold was tested to.

Each side of the robot walks on one track. Its front leg probes a new foothold a fixed lead
ahead of the other front foot (the alternative is a fixed distance behind it); the middle and
back legs then step, one foothold at a time, onto the footholds tested ahead of them, a small
offset behind the probe point so two feet never share a spot. A tested foothold carries the
largest force it was probed with: posing must never load it harder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bt_probe.model.robot_description import RobotDescription
from bt_probe.walk.gait import lead_distances, leaders, leg_roles
from bt_probe.walk.records import FootholdRecord


@dataclass
class Foothold:
    """A spot on a track: centre (world xy), the force it was tested to, and its state."""

    id: int
    xy: np.ndarray
    side: int
    limit: float = math.inf
    state: str = "start"  # start | tested | collapsed | untested
    probed_by: str | None = None


@dataclass
class FootholdLedger:
    """The walk's record of footholds: per side in walking order, and which leg is on which."""

    robot: RobotDescription
    direction: str
    stance: str
    heading: np.ndarray
    footholds: list[Foothold] = field(default_factory=list)
    track: dict[int, list[int]] = field(default_factory=dict)
    on: dict[str, int] = field(default_factory=dict)
    spot: dict[str, np.ndarray] = field(default_factory=dict)
    _roles: dict = field(default_factory=dict)

    @classmethod
    def start(
        cls, robot: RobotDescription, feet_xy: np.ndarray, yaw: float, direction: str, stance: str
    ) -> FootholdLedger:
        """A ledger with one sound start foothold under each foot."""
        ledger = cls(robot, direction, stance, np.array([math.cos(yaw), math.sin(yaw)]))
        ledger._roles = leg_roles(robot)
        for side in (1, -1):
            ledger.track[side] = []
        order = np.argsort([-(ledger.heading @ p) for p in feet_xy])[::-1]
        for i in order:  # from the back to the front of each track
            name = robot.legs[int(i)].name
            side = ledger._roles[name].side
            fh = ledger._add(feet_xy[int(i)], side, "start")
            ledger.track[side].append(fh.id)
            ledger.on[name] = fh.id
            ledger.spot[name] = fh.xy.copy()
        return ledger

    def _add(self, xy: np.ndarray, side: int, state: str) -> Foothold:
        fh = Foothold(len(self.footholds), np.asarray(xy, dtype=float).copy(), side, state=state)
        self.footholds.append(fh)
        return fh

    def along(self, xy: np.ndarray) -> float:
        """Distance of a point along the direction of travel."""
        return float(self.heading @ xy)

    def is_leader(self, leg: str) -> bool:
        return self._roles[leg].rank == 0

    def limit_of(self, leg: str) -> float:
        """The force limit of the foothold `leg` stands on (inf for start footholds)."""
        return self.footholds[self.on[leg]].limit

    def limits(self) -> np.ndarray:
        """Force limits of every leg's current foothold, in robot leg order."""
        return np.array([self.limit_of(leg.name) for leg in self.robot.legs])

    def primary_target(self, leg: str, feet_xy: np.ndarray) -> np.ndarray:
        """A front leg's probe foothold: a lead ahead of the other front foot, on its track."""
        side = self._roles[leg].side
        other = leaders(self.robot)[-side]
        other_xy = feet_xy[self.robot.leg_index(other)]
        lead = lead_distances(self.robot, self.direction, self.stance)[leg]
        own_xy = feet_xy[self.robot.leg_index(leg)]
        delta = self.along(other_xy) + lead - self.along(own_xy)
        return own_xy + delta * self.heading

    def alternative_target(self, primary: np.ndarray) -> np.ndarray:
        """The fallback foothold, a fixed distance behind the primary one."""
        return primary - self.robot.gait.alternative_offset * self.heading

    def follower_target(self, leg: str) -> tuple[np.ndarray, int] | None:
        """The next foothold ahead of a follower leg on its side, with the FTL offset."""
        role = self._roles[leg]
        track = self.track[role.side]
        pos = track.index(self.on[leg])
        if pos + 1 >= len(track):
            return None
        fh = self.footholds[track[pos + 1]]
        return fh.xy - self.robot.gait.ftl_offset * role.rank * self.heading, fh.id

    def follower_spots(self, leg: str, xy: np.ndarray) -> list[np.ndarray]:
        """Where the followers of front leg `leg` will stand for a foothold at `xy` (world),
        rearmost first: each its FTL offset times its rank behind the point."""
        side = self._roles[leg].side
        ranks = sorted(r.rank for r in self._roles.values() if r.side == side and r.rank > 0)
        offset = self.robot.gait.ftl_offset
        return [np.asarray(xy, float) - offset * rank * self.heading for rank in reversed(ranks)]

    def lead_spots(self, xy: np.ndarray) -> list[np.ndarray]:
        """The spot the gait's lead offset ahead of a foothold at `xy` (world), if that offset
        is not zero: under the front of the foot that will stand on `xy`, whose sphere leans
        on the ground there when `xy` lies just inside a patch's edge."""
        lead = self.robot.gait.lead_offset
        return [np.asarray(xy, float) + lead * self.heading] if lead > 0.0 else []

    def behind(self, xy: np.ndarray, spot: np.ndarray) -> float:
        """How far `spot` lies behind the foothold point `xy` along the heading (m; < 0: ahead)."""
        return float(self.heading @ (np.asarray(xy, float) - np.asarray(spot, float)))

    def record_probe(self, leg: str, xy: np.ndarray, collapsed: bool, force: float) -> Foothold:
        """Enter a probed foothold; a sound one joins the leg's track with its force limit."""
        side = self._roles[leg].side
        fh = self._add(xy, side, "collapsed" if collapsed else "tested")
        fh.probed_by = leg
        if not collapsed:
            fh.limit = force
            self.track[side].append(fh.id)
        return fh

    def record_untested(self, leg: str, xy: np.ndarray) -> Foothold:
        """A front leg stepped without probing (the plain walk): the foothold is untested."""
        side = self._roles[leg].side
        fh = self._add(xy, side, "untested")
        self.track[side].append(fh.id)
        return fh

    def move(self, leg: str, foothold_id: int, spot: np.ndarray) -> None:
        """`leg` now stands on `foothold_id`, its foot at `spot` (world xy)."""
        self.on[leg] = foothold_id
        self.spot[leg] = np.asarray(spot, dtype=float)[:2].copy()

    def summary(self) -> list[FootholdRecord]:
        """Every foothold, as the run record keeps it."""
        return [
            FootholdRecord(
                id=f.id,
                x=round(float(f.xy[0]), 4),
                y=round(float(f.xy[1]), 4),
                state=f.state,  # type: ignore[arg-type]
                limit_n=None if math.isinf(f.limit) else round(f.limit, 2),
                probed_by=f.probed_by,
            )
            for f in self.footholds
        ]
