"""ProbeStep: the probing step of a front leg (Sec. III-IV, Fig. 2-3).

XML: `<ProbeStep leg="{swing_leg}" foothold="primary"/>`
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING, Any

from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.walk import blackboard_schema as bb

from .base import Task, WalkBehaviour

if TYPE_CHECKING:
    import numpy as np

    from bt_probe.collapse.profile import Detector
    from bt_probe.collapse.svm import SVMDetector


@cache
def _shipped_svm() -> SVMDetector:
    """The shipped SVM, loaded once per process (every ProbeStep of a tree shares it)."""
    from bt_probe.collapse import svm

    return svm.load()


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
    object that has `decide(ProbeProfile) -> Decision` (tests, dataset generation). Each step
    is a piece of `bt_probe.behaviours.probing`, for other probing behaviours to reuse.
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
        Port(
            "spots",
            "input",
            str,
            "point",
            "what is tested: the probe point alone (the paper), or the whole foothold region: "
            "the ground under the front of the foot that will stand on the point, then every "
            "spot a foot of this gait will stand on for it, rearmost first",
            choices=("point", "region"),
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
    def detector(self) -> Detector:
        """The detector deciding this probe: the one handed to setup, else the port's."""
        if self.given_detector is not None:
            return self.given_detector
        if self.port("detector") == "threshold":
            from bt_probe.collapse.threshold import ThresholdDetector

            return ThresholdDetector()
        return _shipped_svm()

    def target(self, leg: str) -> np.ndarray:
        """The probe point (world xy) for this leg and foothold choice."""
        from . import probing

        return probing.probe_target(self.walker, leg, self.port("foothold"))

    def spots(self, leg: str, target_xy: np.ndarray) -> list[np.ndarray]:
        """The spots to test for the foothold at `target_xy`, the point itself last. For a
        region, the lead spot ahead of the point first, then the followers' spots, rearmost
        first: the first spot on a patch is the one that breaks it, and this order makes it
        the deepest one inside, whether the patch lies ahead of the point (the lead spot) or
        ends just behind it (the back foot's spot), so its push is not one shared with the
        sound ground across the patch's edge."""
        if self.port("spots") == "region" and self.ledger.is_leader(leg):
            lead, followers = self.ledger.lead_spots(target_xy), self.ledger.follower_spots
            return [*lead, *followers(leg, target_xy), target_xy]
        return [target_xy]

    def run(self) -> Task:
        from . import probing as p
        from .manoeuvres import on_ground

        w, leg = self.walker, self.port("leg")
        r, i, which = w.robot, w.robot.index(leg), self.port("foothold")
        m = r.desc.motion
        target_xy = self.target(leg)
        if (yield from p.pose_for_probe(w, i, target_xy)) != Status.SUCCESS:
            self.feedback_message = f"{leg}: the other legs cannot hold the robot"
            return Status.FAILURE
        spots = self.spots(leg, target_xy)
        probes = self.blackboard.get(bb.PROBES)
        test = len(probes)  # this foothold test's number: the index of its first push
        tested: list[float] = []
        touched_z = 0.0  # where the foot last touched the ground (m, world)
        for k, spot_xy in enumerate(spots):
            spot = on_ground(spot_xy)
            behind = self.ledger.behind(target_xy, spot_xy)
            if not p.reachable(w, i, spot):
                self.feedback_message = (
                    f"{leg}: probe point ({spot_xy[0]:.3f}, {spot_xy[1]:.3f}) out of reach"
                )
                record = p.probe_record(
                    w, leg, which, spot_xy, 0.0, outcome="unreachable", behind=behind, test=test
                )
                probes.append(record)
                return Status.FAILURE  # standing, or lifted clear over the last spot tested
            # the first spot from where the foot stands; the next ones from the last, held one
            if k == 0:
                yield from p.lift_over(w, i, spot)
            else:
                yield from p.respot(w, i, spot, touched_z)
            force = p.target_force(w, i, spot_xy)
            # the point itself as the paper pushes it; the spots around it faster
            speed = m.probe_speed if k == len(spots) - 1 else m.spot_push_speed
            profile = yield from p.push(w, i, spot, force, speed)
            verdict = p.decide(self.detector, profile, force, m.probe_min_fraction)
            record = p.probe_record(
                w, leg, which, spot_xy, force, verdict, profile, behind=behind, test=test
            )
            probes.append(record)
            if not verdict.held:
                if verdict.outcome == "untested":
                    self.feedback_message = (
                        f"{leg}: the push levelled off at {verdict.max_force:.1f} N "
                        f"of {force:.1f} N: untested"
                    )
                # one spot that fails rejects the whole foothold
                self.ledger.record_probe(leg, target_xy, collapsed=True, force=verdict.max_force)
                yield from p.lift_clear(w, i, spot)
                return Status.FAILURE
            if behind >= 0.0:  # the lead spot is under no foot's centre: it sets no limit
                tested.append(verdict.max_force)
            touched_z = profile.contact_z if profile.contact_z is not None else float(spot[2])
        point = on_ground(target_xy)
        yield from p.stand_on(w, i, point)  # at the support plane's height, like every foot
        # the foothold is good for what every spot a foot stands on was tested to
        foothold = self.ledger.record_probe(leg, target_xy, collapsed=False, force=min(tested))
        self.ledger.move(leg, foothold.id, target_xy)
        self.count_step()
        return Status.SUCCESS
