"""The pieces a probing step is made of (Sec. III-IV, VI-B), to compose into behaviours.

ProbeStep is these pieces in order; dataset generation and any new probing behaviour
compose the same pieces rather than copy or subclass it:

1. `probe_target`: where this leg probes (its primary foothold, or the alternative).
2. `pose_for_probe`: CoM to the support polygon's centroid, then to the favourable point
   of the allowable region (Eq. 1), with the probing foot still standing.
3. `reachable`, `lift_over`: refuse a point the leg cannot reach, else bring the foot over it.
4. `target_force`, `push`: push down along gravity, hold, and return the force/displacement
   profile.
5. `decide`: the detector's decision, and whether the push tested the foothold at all.
6. `stand_on` or `lift_clear`: put weight on a foothold that held, or lift off one that did
   not (and, lifted, on to wait over the next spot of a region-aware probe); `Walker.unload`
   first takes the push's load off the foot slowly.

`probe_record` turns a probe into the `ProbeRecord` the run keeps. Every move is a generator
over a `Walker` (one yield per control period), as in `bt_probe.behaviours.manoeuvres`.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace

import numpy as np
from py_trees.common import Status

from bt_probe.collapse.give_way import gave_way
from bt_probe.collapse.profile import Decision, Detector, ProbeProfile
from bt_probe.walk.force_model import max_load, push_within_limits
from bt_probe.walk.geometry import favourable_point, support_polygon
from bt_probe.walk.records import ProbeOutcome, ProbeRecord

from .manoeuvres import Task, Walker, on_ground


@dataclass(frozen=True)
class Verdict:
    """What a probe showed: the detector's decision, the outcome, and the largest force."""

    decision: Decision
    outcome: ProbeOutcome
    max_force: float

    @property
    def held(self) -> bool:
        return self.outcome == "held"


def probe_target(w: Walker, leg: str, foothold: str = "primary") -> np.ndarray:
    """The probe point (world xy) of `leg`: its primary foothold or the alternative behind."""
    r, ledger = w.robot, w.ledger
    if ledger.is_leader(leg):
        primary = ledger.primary_target(leg, r.feet_xy())
    else:
        found = ledger.follower_target(leg)
        if found is None:
            raise RuntimeError(f"{leg}: no foothold ahead to probe")
        primary = found[0]
    return ledger.alternative_target(primary) if foothold == "alternative" else primary


def pose_for_probe(w: Walker, index: int, target_xy: np.ndarray) -> Task:
    """Pose the body so that the other legs can carry the robot while leg `index` probes.

    First to the centroid of the support polygon without the leg (posing starts statically
    stable), then to the favourable point nearest `target_xy`. The allowable region takes
    the leg's workspace disc around the probe point (Eq. 1) and, since the foot stands where
    it is until the posing ends, around that foot too. FAILURE when the other legs cannot
    hold the robot (no positive stability margin)."""
    r = w.robot
    legs = w.support(exclude=[index])
    centres, radii = w.workspace(r.feet)
    yield from w.pose_to(w.centroid_goal(legs, centres, radii), w.limits(legs, centres, radii))

    feet = r.feet.copy()
    feet[index] = on_ground(target_xy)
    centres, radii = w.workspace(feet)
    here_c, here_r = w.workspace(r.feet)
    centres, radii = np.vstack([centres, here_c[index]]), np.append(radii, here_r[index])
    lim = w.limits(legs, centres, radii)
    goal = favourable_point(target_xy, support_polygon(r.feet[legs, :2]), centres, radii)
    if goal is not None:
        yield from w.pose_to(goal, lim)
    return Status.SUCCESS if w.margin(legs) > 0.0 else Status.FAILURE


def above(w: Walker, point: np.ndarray) -> np.ndarray:
    """Where the foot waits before a push: the probe clearance over `point`."""
    return point + np.array([0.0, 0.0, w.robot.desc.motion.probe_clearance])


def reachable(w: Walker, index: int, point: np.ndarray) -> bool:
    """Whether leg `index` can reach over `point` and push down to the probe depth there."""
    bottom = point - np.array([0.0, 0.0, w.robot.desc.motion.probe_depth])
    return w.robot.reachable(index, above(w, point)) and w.robot.reachable(index, bottom)


def lift_over(w: Walker, index: int, point: np.ndarray) -> Task:
    """Lift foot `index` and bring it to wait over `point` (over-torque avoidance: only
    after the body is posed)."""
    return w.swing(index, above(w, point))


def target_force(w: Walker, index: int, target_xy: np.ndarray) -> float:
    """How hard to push: what the posed CoM lets this leg carry (a fraction of it), capped,
    and no harder than keeps every other foot within its foothold's limit (less the margin
    posing keeps free): the push moves weight between the other feet too."""
    r = w.robot
    m = r.desc.motion
    legs = w.support(exclude=[index])
    support_feet = np.vstack([r.feet[legs, :2], target_xy])
    capacity = max_load(r.body.xy, support_feet, r.weight, len(legs))
    force = min(m.probe_force, m.probe_load_fraction * capacity)
    limits = np.append(w.ledger.limits()[legs] * (1.0 - m.force_limit_margin), np.inf)
    return push_within_limits(r.body.xy, support_feet, r.weight, len(legs), limits, force)


def push(
    w: Walker, index: int, point: np.ndarray, force: float, speed: float | None = None
) -> Generator[None, None, ProbeProfile]:
    """Lower foot `index` onto `point` and push along gravity at `speed` (default: the
    probe speed); return the recorded profile.

    Pushing stops at `force`, at the probe depth, or when the force has levelled off (the
    body starts to lift off the other feet before the target is reached: pushing on would
    only lift it further). Then the foot holds for the hold time. Displacement is measured
    from where the foot first touched (`ProbeProfile.contact_z`; None if it never did)."""
    r = w.robot
    m = r.desc.motion
    profile = ProbeProfile(noise=r.force_noise)
    contact_z: float | None = None
    bottom = point[2] - m.probe_depth
    t_hold: float | None = None
    peak, t_peak = 0.0, r.time
    t_last = r.time
    speed = m.probe_speed if speed is None else speed
    while True:
        yield
        load = float(r.loads[index])
        z = float(r.feet_measured[index, 2])
        if contact_z is None and load >= m.contact_force:
            contact_z = z
        if contact_z is not None:
            profile.add(r.time, load, contact_z - z)
        if load > peak * (1.0 + m.probe_plateau_rise):
            peak, t_peak = load, r.time
        if t_hold is None:
            at_force = contact_z is not None and load >= force
            levelled = (
                contact_z is not None
                and load >= (1.0 - m.probe_plateau_rise) * peak
                and r.time - t_peak >= m.probe_plateau_time
            )
            if at_force or levelled or r.feet[index, 2] <= bottom:
                t_hold = profile.hold_start = r.time
            else:
                # the backend's own period, which may differ from the nominal one
                step = speed * max(r.time - t_last, 0.0)
                r.set_foot(index, r.feet[index] - np.array([0.0, 0.0, step]))
        elif r.time - t_hold >= m.probe_hold:
            profile.contact_z = contact_z
            return profile
        t_last = r.time


def decide(detector: Detector, profile: ProbeProfile, force: float, min_fraction: float) -> Verdict:
    """The detector's decision on `profile`, overruled where the foot found no ground at all
    down to the probe depth (a hole: a patch that gave way before, e.g. under the primary
    foothold's probe) or where the ground gave way during the push and caught the foot
    again (`collapse.give_way`: partial support, a foot across a patch's edge). A push that
    held but stopped short of `min_fraction` of its target `force`
    (it levelled off: the leg or the body gave out first) has not tested the foothold for the
    load it would carry: outcome "untested"."""
    decision = detector.decide(profile)
    if profile.contact_z is None:
        # down to the probe depth without touching: a hole (a patch that gave way before),
        # whatever the detector makes of a push with no samples
        decision = replace(decision, collapsed=True, detector=f"{decision.detector}+no-ground")
    elif not decision.collapsed and gave_way(profile):
        decision = replace(decision, collapsed=True, detector=f"{decision.detector}+give-way")
    fmax = profile.max_force
    short = not decision.collapsed and fmax < min_fraction * force
    outcome: ProbeOutcome = "collapsed" if decision.collapsed else "untested" if short else "held"
    return Verdict(decision, outcome, fmax)


def stand_on(w: Walker, index: int, point: np.ndarray) -> Task:
    """Lower the probing foot onto `point` at the probe speed and stand on it."""
    r = w.robot
    yield from w.move_foot(
        index, np.array([r.feet[index].copy(), point]), r.desc.motion.probe_speed
    )
    w.land(index, point)
    return Status.SUCCESS


def lift_clear(w: Walker, index: int, point: np.ndarray) -> Task:
    """Lift the probing foot back up over `point`, off a foothold that did not hold: a foot
    down in a hole first gives way sideways (`yield_sideways`), is unloaded gently and rises
    to the rim feeling for an edge above it (`rise_by_the_wall`); then it rises straight up
    at the foot speed and moves over."""
    r = w.robot
    in_hole = bool(r.feet[index, 2] < point[2])
    if in_hole:
        yield from yield_sideways(w, index)
    yield from w.unload(index)
    if in_hole:
        yield from rise_by_the_wall(w, index, float(point[2]))
    here, over = r.feet[index].copy(), above(w, point)
    up = np.array([here[0], here[1], max(here[2], over[2])])  # straight up, off any wall
    yield from w.move_foot(index, np.array([here, up, over]))
    return Status.SUCCESS


#: A foot further than this (m) across from where it is commanded is being pushed sideways.
SIDEWAYS_DEFLECTION = 1e-3
#: ... and is then moved this much further (m) the way it is pushed before it is lifted.
SIDEWAYS_BACK_OFF = 5e-3


def yield_sideways(w: Walker, index: int) -> Task:
    """Let a foot down in a hole give way to whatever pushes it sideways (the leg pressed on the
    hole's wall, seen on PyBullet: 18 N on the shank), before it is lifted: dragged up the wall,
    the leg pulls the body's corner down and overloads the feet beside it. The foot's measured
    position tells: the leg bends away from the wall, so the foot is commanded to where it is
    and a few millimetres further. No move where the foot stands where commanded."""
    r = w.robot
    here = r.feet[index].copy()
    off = r.feet_measured[index, :2] - here[:2]
    gap = float(np.linalg.norm(off))
    if gap <= SIDEWAYS_DEFLECTION:
        return Status.SUCCESS
    to = here.copy()
    to[:2] += off * (1.0 + SIDEWAYS_BACK_OFF / gap)
    yield from w.move_foot(index, np.array([here, to]), r.desc.motion.unload_speed)
    return Status.SUCCESS


#: A foot caught under an edge as it rises out of a hole goes back down this far (m) to come
#: free ...
CAUGHT_DROP = 3e-3
#: ... and this far (m) sideways, the way the catch bends its leg (away from the edge) ...
CAUGHT_STEP = 5e-3
#: ... before it rises again, at most this many times; then it rises on regardless.
CAUGHT_TRIES = 4


def rise_by_the_wall(w: Walker, index: int, rim_z: float) -> Task:
    """Raise a foot down in a hole to the hole's rim (`rim_z`) at the unload speed, feeling
    for the panel's underside: a sphere partly under the panel's edge catches on it, and
    pulled on up it drags the body's corner down onto the feet beside it (PyBullet
    random-7-00095: 46.9 N on ML over its 42.5 N limit). A foot whose load reads below minus
    the contact force is caught (-5.6 N there, 2 mm up from the bottom): it goes back down a
    little and steps away the way the catch bends it before it rises again."""
    r = w.robot
    m = r.desc.motion

    def below_rim() -> bool:
        return bool(r.feet[index, 2] < rim_z)

    for _ in range(CAUGHT_TRIES):
        yield from w.rise_slowly(index, lambda: below_rim() and r.loads[index] >= -m.contact_force)
        if not below_rim():
            return Status.SUCCESS
        here = r.feet[index].copy()  # caught
        bend = r.feet_measured[index, :2] - here[:2]
        down = here - np.array([0.0, 0.0, CAUGHT_DROP])
        away = down.copy()
        gap = float(np.linalg.norm(bend))
        if gap > 0.0:
            away[:2] += bend * (CAUGHT_STEP / gap)
        yield from w.move_foot(index, np.array([here, down, away]), m.unload_speed)
    yield from w.rise_slowly(index, below_rim)
    return Status.SUCCESS


def respot(w: Walker, index: int, point: np.ndarray, touched_z: float) -> Task:
    """Move the probing foot on from a spot that held to wait over the next spot of the same
    foothold: unloaded gently, then at the foot speed to the respot clearance over the higher
    of `touched_z` (where it last touched the ground) and the next spot's ground. The push
    then starts its slow descent a few millimetres over the ground the foot has just found,
    not a whole probe clearance above it (half a second of descent per spot)."""
    yield from w.unload(index)
    r = w.robot
    here = r.feet[index].copy()
    z = max(touched_z, float(point[2])) + r.desc.motion.respot_clearance
    path = [here] if here[2] >= z else [here, np.array([here[0], here[1], z])]
    yield from w.move_foot(index, np.array([*path, [point[0], point[1], z]]))
    return Status.SUCCESS


def probe_record(
    w: Walker,
    leg: str,
    foothold: str,
    xy: np.ndarray,
    force: float,
    verdict: Verdict | None = None,
    profile: ProbeProfile | None = None,
    outcome: ProbeOutcome | None = None,
    behind: float = 0.0,
    test: int | None = None,
) -> ProbeRecord:
    """The run's record of one probe of `xy` to `force`, ending now: from the push's first
    contact (`profile`) or now, the verdict's outcome unless `outcome` says otherwise
    (`verdict` None: nothing was pushed, e.g. "unreachable"); `test` numbers the foothold
    test it is part of (`ProbeRecord.test`)."""
    r = w.robot
    others = r.feet[w.support(exclude=[r.index(leg)]), :2]
    farthest = float(np.linalg.norm(others - xy, axis=1).max()) if len(others) else 0.0
    d = verdict.decision if verdict else None
    t_start = profile.time[0] if profile is not None and profile.time else r.time
    return ProbeRecord(
        leg=leg,
        foothold=foothold,
        x=round(float(xy[0]), 4),
        y=round(float(xy[1]), 4),
        t_start=round(t_start, 4),
        t_end=round(r.time, 4),
        target_force_n=round(force, 3),
        features=[round(float(v), 5) + 0.0 for v in d.features] if d else [],
        collapsed=bool(d and d.collapsed),
        outcome=outcome or (verdict.outcome if verdict else "untested"),
        probability=d.probability if d else None,
        detector=d.detector if d else None,
        com_to_probe_m=round(float(np.linalg.norm(r.body.xy - xy)), 4),
        farthest_support_m=round(farthest, 4),
        behind_m=round(behind, 4),
        test=test,
    )
