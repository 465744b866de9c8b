"""ProbeStep: the probing step of a front leg (Sec. III-IV, Fig. 2-3).

XML: `<ProbeStep leg="{swing_leg}" foothold="primary"/>`
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.collapse import svm as collapse_svm
from bt_probe.collapse.profile import ProbeProfile, ThresholdDetector
from bt_probe.walk import blackboard_schema as bb
from bt_probe.walk.force_model import max_load
from bt_probe.walk.geometry import favourable_point, stability_margin, support_polygon

from .base import Task, WalkBehaviour


@cache
def _shipped_svm() -> collapse_svm.SVMDetector:
    """The shipped SVM, loaded once per process (every ProbeStep of a tree shares it)."""
    return collapse_svm.load()


class ProbeStep(WalkBehaviour):
    """Test a foothold with the leg before committing weight to it.

    1. CoM to the centroid of the support polygon without this leg (within the allowable
       region), so posing starts statically stable.
    2. CoM to the favourable point: the point of AR = SP ∩ W_ci nearest the probe point,
       the probing leg's workspace disc taken around the probe point (Eq. 1) and, since the
       foot still stands where it is while the body moves, around that foot as well.
    3. Only then lift the foot and bring it over the probe point (over-torque avoidance).
    4. Push down along gravity until the target force (what the CoM position lets this leg
       carry, capped), the probe depth, or a collapse; hold; decide with the detector.

    SUCCESS: the foothold held; the leg stands on it and the largest probing force becomes
    that foothold's force limit. FAILURE: it collapsed; the foot is lifted clear and the
    robot stands stable on the other legs. The decision rule is the `detector` port (the
    shipped SVM by default, or the threshold rule); `setup(detector=...)` overrides it with any
    object that has `decide(ProbeProfile) -> Decision` (tests, dataset generation).
    """

    PORTS = (
        Port("leg", "input", str, description="the probing leg"),
        Port(
            "foothold",
            "input",
            str,
            "primary",
            "which foothold to probe: the primary one, or the alternative behind it",
            choices=("primary", "alternative"),
        ),
        Port(
            "detector",
            "input",
            str,
            "svm",
            "how a collapse is decided: the shipped SVM, or the paper's threshold rule",
            choices=("svm", "threshold"),
        ),
    )
    READS = (bb.FOOTHOLDS,)
    WRITES = (bb.FOOTHOLDS, bb.PROBES, bb.STEPS)

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        self.given_detector = kwargs.get("detector")
        if self.given_detector is None and self.ports.bindings["detector"].literal != "threshold":
            # Load the model now, not at the first probe's decision: on a robot the bus must
            # not fall quiet for the second that loading takes (the servos' watchdog).
            _shipped_svm()

    @property
    def detector(self) -> Any:
        """The detector deciding this probe: the one handed to setup, else the port's."""
        if self.given_detector is not None:
            return self.given_detector
        if self.port("detector") == "threshold":
            return ThresholdDetector()
        return _shipped_svm()

    def target(self, leg: str) -> np.ndarray:
        """The probe point (world xy) for this leg and foothold choice."""
        r = self._r()
        ledger = self.ledger
        if ledger.is_leader(leg):
            primary = ledger.primary_target(leg, r.feet_xy())
        else:
            found = ledger.follower_target(leg)
            if found is None:
                raise RuntimeError(f"{leg}: no foothold ahead to probe")
            primary = found[0]
        if self.port("foothold") == "alternative":
            return ledger.alternative_target(primary)
        return primary

    def push(self, i: int, point: np.ndarray, f_target: float, profile: ProbeProfile) -> Task:
        """Lower foot `i` onto `point` and push along gravity, recording the profile.

        Pushing stops at the target force, at the probe depth, or when the force has levelled
        off (the body starts to lift off the other feet before the target is reached: pushing
        on would only lift it further). Then the foot holds for the hold time. Returns the
        height at which the foot first touched (None if it never did).
        """
        r = self._r()
        m = r.desc.motion
        contact_z: float | None = None
        bottom = point[2] - m.probe_depth
        t_hold: float | None = None
        peak, t_peak = 0.0, r.time
        t_last = r.time
        while True:
            yield
            load = float(r.loads[i])
            z = float(r.feet_measured[i, 2])
            if contact_z is None and load >= m.contact_force:
                contact_z = z
            if contact_z is not None:
                profile.add(r.time, load, contact_z - z)
            if load > peak * (1.0 + m.probe_plateau_rise):
                peak, t_peak = load, r.time
            if t_hold is None:
                at_force = contact_z is not None and load >= f_target
                levelled = (
                    contact_z is not None
                    and load >= (1.0 - m.probe_plateau_rise) * peak
                    and r.time - t_peak >= m.probe_plateau_time
                )
                if at_force or levelled or r.feet[i, 2] <= bottom:
                    t_hold = r.time
                else:
                    # the backend's own period, which may differ from the nominal one
                    step = m.probe_speed * max(r.time - t_last, 0.0)
                    r.set_foot(i, r.feet[i] - np.array([0.0, 0.0, step]))
            elif r.time - t_hold >= m.probe_hold:
                return contact_z
            t_last = r.time

    def _record(
        self,
        leg: str,
        xy: np.ndarray,
        t_start: float,
        t_end: float,
        f_target: float,
        decision: Any,
        outcome: str,
    ) -> dict:
        """One probe as it goes into the run record (bb.PROBES)."""
        r = self._r()
        others = r.feet[self.support(exclude=[r.index(leg)]), :2]
        farthest = float(np.linalg.norm(others - xy, axis=1).max()) if len(others) else 0.0
        return {
            "leg": leg,
            "foothold": self.port("foothold"),
            "x": round(float(xy[0]), 4),
            "y": round(float(xy[1]), 4),
            "t_start": round(t_start, 4),
            "t_end": round(t_end, 4),
            "target_force_n": round(f_target, 3),
            "features": [round(float(v), 5) + 0.0 for v in decision.features] if decision else [],
            "collapsed": bool(decision and decision.collapsed),
            "outcome": outcome,
            "probability": decision.probability if decision else None,
            "detector": decision.detector if decision else None,
            "com_to_probe_m": round(float(np.linalg.norm(r.body.xy - xy)), 4),
            # for force_model.load_bound: what a CoM distance allows this probe at best
            "farthest_support_m": round(farthest, 4),
        }

    def run(self) -> Task:
        r = self._r()
        m = r.desc.motion
        leg = self.port("leg")
        i = r.index(leg)
        target_xy = self.target(leg)
        probe_point = np.array([target_xy[0], target_xy[1], 0.0])
        legs = self.support(exclude=[i])

        # 1. to the SP centroid, with the leg still standing where it is
        centres, radii = self.workspace(r.feet)
        lim = self._limits(legs, centres, radii)
        yield from self.pose_to(self.centroid_goal(legs, centres, radii), lim)

        # 2. to the favourable point, the probing leg's disc around the probe point
        feet = r.feet.copy()
        feet[i] = probe_point
        centres, radii = self.workspace(feet)
        # The probing foot stands where it is until the posing is done (Sec. VI-B), so the
        # body must keep that foot in reach too, not only the probe point.
        here_c, here_r = self.workspace(r.feet)
        centres, radii = np.vstack([centres, here_c[i]]), np.append(radii, here_r[i])
        lim = self._limits(legs, centres, radii)
        sp = support_polygon(r.feet[legs, :2])
        goal = favourable_point(target_xy, sp, centres, radii)
        if goal is not None:
            yield from self.pose_to(goal, lim)
        if stability_margin(r.body.xy, r.feet[legs, :2]) <= 0.0:
            self.feedback_message = f"{leg}: the other legs cannot hold the robot"
            return Status.FAILURE

        # 3. foot over the probe point, if the leg can reach it and push to the probe depth
        above = probe_point + np.array([0.0, 0.0, m.probe_clearance])
        bottom = probe_point - np.array([0.0, 0.0, m.probe_depth])
        if not (r.reachable(i, above) and r.reachable(i, bottom)):
            self.feedback_message = (
                f"{leg}: probe point ({target_xy[0]:.3f}, {target_xy[1]:.3f}) out of reach"
            )
            self.blackboard.get(bb.PROBES).append(
                self._record(leg, target_xy, r.time, r.time, 0.0, None, "unreachable")
            )
            return Status.FAILURE
        yield from self.swing(i, above)

        # 4. push, hold, decide
        support_feet = np.vstack([r.feet[legs, :2], target_xy])
        capacity = max_load(r.body.xy, support_feet, r.weight, len(legs))
        f_target = min(m.probe_force, m.probe_load_fraction * capacity)
        profile = ProbeProfile()
        yield from self.push(i, probe_point, f_target, profile)
        decision = self.detector.decide(profile)
        fmax = profile.max_force
        # A push that stopped well short of its target (it levelled off: the leg or the body
        # gave out first) has not tested the foothold for the load it would carry.
        short = not decision.collapsed and fmax < m.probe_min_fraction * f_target
        outcome = "collapsed" if decision.collapsed else "untested" if short else "held"
        t0 = profile.time[0] if profile.time else r.time
        record = self._record(leg, target_xy, t0, r.time, f_target, decision, outcome)
        self.blackboard.get(bb.PROBES).append(record)
        ledger = self.ledger
        if outcome != "held":
            if short:
                self.feedback_message = (
                    f"{leg}: the push levelled off at {fmax:.1f} N of {f_target:.1f} N: untested"
                )
            ledger.record_probe(leg, target_xy, collapsed=True, force=fmax)
            yield from self.move_foot(i, np.array([r.feet[i].copy(), above]))
            return Status.FAILURE
        stand = probe_point  # the stance height of the support plane, like every other foot
        yield from self.move_foot(i, np.array([r.feet[i].copy(), stand]), m.probe_speed)
        r.stance[i] = True
        r.plan_foot(i, stand)
        fh = ledger.record_probe(leg, target_xy, collapsed=False, force=fmax)
        ledger.move(leg, fh.id, target_xy)
        self.count_step()
        return Status.SUCCESS
