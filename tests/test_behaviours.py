"""Each walking behaviour on its own, ticked against the kinematic robot: statuses tick by
tick, what it writes to the blackboard and the ledger, where it leaves the robot."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from bt_probe.behaviours import (
    CollapseFallback,
    GoalReached,
    IsProbeLeg,
    NextSwingLeg,
    NonProbeStep,
    ProbeStep,
    StopOnSecondCollapse,
)
from bt_probe.bt.loader import load_tree
from bt_probe.bt.ports import PortError
from bt_probe.files import resources
from bt_probe.robot.facade import Robot
from bt_probe.run.runner import detected_at_push, detected_by_test
from bt_probe.testing import (
    Ticker,
    blackboard,
    make_robot,
    run_to_end,
    set_blackboard,
    stability_margin_now,
    statuses,
)
from bt_probe.walk import blackboard_schema as bb
from bt_probe.walk.gait import leg_roles
from bt_probe.walk.geometry import (
    favourable_point,
    polygon_centroid,
    support_polygon,
    workspace_circles,
)
from bt_probe.walk.records import ProbeRecord

FORWARD = ["BR", "MR", "FR", "BL", "ML", "FL"]
BACKWARD = ["FR", "MR", "BR", "FL", "ML", "BL"]
LEGS = ["FL", "ML", "BL", "FR", "MR", "BR"]


@dataclass
class Sample:
    """The robot after one tick, as far as a probing or stepping leg is concerned."""

    body: np.ndarray
    stance: bool
    foot: np.ndarray
    load: float
    time: float = 0.0


def record(leg_index: int, log: list[Sample]):
    def each(t: Ticker) -> None:
        r = t.robot
        i = leg_index
        log.append(
            Sample(r.body.xy.copy(), bool(r.stance[i]), r.feet[i].copy(), float(r.loads[i]), r.time)
        )

    return each


def probe(robot, foothold: str = "primary", leg: str = "FR") -> tuple[Ticker, list[Sample]]:
    """Tick a ProbeStep to its end, logging the probing leg every tick."""
    log: list[Sample] = []
    t = Ticker(ProbeStep(leg=leg, foothold=foothold), robot)
    t.run(5000, each=record(robot.index(leg), log))
    return t, log


def assert_running_then(t: Ticker, final: Status, at_least: int = 50) -> None:
    runs = t.statuses()
    assert len(runs) == 2, runs
    assert runs[0][0] == Status.RUNNING and runs[0][1] >= at_least, runs
    assert runs[1] == (final, 1), runs


def assert_margin_positive_every_tick(t: Ticker) -> None:
    assert t.margins, "no ticks"
    assert all(m is not None for m in t.margins), "fewer than three stance feet on some tick"
    assert min(t.margins) > 0.0, f"stability margin {min(t.margins):.4f} m"


# --- NextSwingLeg ----------------------------------------------------------------------------


def test_next_swing_leg_forward_sequence(kinematic_robot, ticker):
    t = ticker(NextSwingLeg(leg="{swing_leg}"))
    seen = []
    for step in range(1, 8):
        assert t.tick() == Status.SUCCESS
        seen.append(blackboard("swing_leg"))
        assert blackboard("gait_step") == step
    assert seen == [*FORWARD, "BR"]
    assert Status.RUNNING not in t.history


def test_next_swing_leg_backward_literal(kinematic_robot, ticker):
    t = ticker(NextSwingLeg(leg="{swing_leg}", gait="backward"))
    seen = []
    for _ in range(7):
        assert t.tick() == Status.SUCCESS
        seen.append(blackboard("swing_leg"))
    assert seen == [*BACKWARD, "FR"]
    assert blackboard(bb.GAIT_STEP) == 7


def test_next_swing_leg_default_follows_the_walk_direction(ticker):
    robot, _, _ = make_robot("flat", direction="backward")
    t = ticker(NextSwingLeg(leg="{swing_leg}"), robot)
    seen = []
    for _ in range(6):
        assert t.tick() == Status.SUCCESS
        seen.append(blackboard("swing_leg"))
    assert seen == BACKWARD


def test_next_swing_leg_resumes_from_gait_step(kinematic_robot, ticker):
    set_blackboard(gait_step=4)
    t = ticker(NextSwingLeg(leg="{swing_leg}"))
    assert t.tick() == Status.SUCCESS
    assert blackboard("swing_leg") == FORWARD[4]
    assert blackboard("gait_step") == 5


def test_next_swing_leg_rejects_a_literal_that_is_not_a_choice():
    with pytest.raises(PortError, match="gait"):
        NextSwingLeg(leg="{swing_leg}", gait="sideways")


# --- IsProbeLeg ------------------------------------------------------------------------------


@pytest.mark.parametrize("leg", LEGS)
def test_is_probe_leg_configured(kinematic_robot, ticker, leg):
    t = ticker(IsProbeLeg(leg=leg, legs="configured"))
    expected = Status.SUCCESS if leg in ("FL", "FR") else Status.FAILURE
    assert t.run(10) == [expected]


@pytest.mark.parametrize("leg", LEGS)
def test_is_probe_leg_all(kinematic_robot, ticker, leg):
    t = ticker(IsProbeLeg(leg=leg, legs="all"))
    assert t.run(10) == [Status.SUCCESS]


def test_is_probe_leg_reads_a_reference(kinematic_robot, ticker):
    t = ticker(IsProbeLeg(leg="{swing_leg}"))
    set_blackboard(swing_leg="FR")
    assert t.tick() == Status.SUCCESS
    set_blackboard(swing_leg="BR")
    assert t.tick() == Status.FAILURE
    set_blackboard(swing_leg="FL")
    assert t.tick() == Status.SUCCESS


def test_is_probe_leg_follows_the_seeded_probe_legs(kinematic_robot, ticker):
    set_blackboard({bb.PROBE_LEGS: ("BR",)})
    assert ticker(IsProbeLeg(leg="BR")).tick() == Status.SUCCESS
    assert ticker(IsProbeLeg(leg="FR")).tick() == Status.FAILURE


# --- GoalReached -----------------------------------------------------------------------------


def test_goal_reached_false_at_the_start_true_behind(kinematic_robot, ticker):
    robot, _, testbed = kinematic_robot
    assert robot.body.x < testbed.goal_x
    t = ticker(GoalReached())
    assert t.tick() == Status.FAILURE
    set_blackboard(goal_x=robot.body.x - 0.01)
    assert t.tick() == Status.SUCCESS
    set_blackboard(goal_x=robot.body.x + 0.01)
    assert t.tick() == Status.FAILURE


# --- NonProbeStep ----------------------------------------------------------------------------


def test_non_probe_step_follower(kinematic_robot, ticker):
    robot, ledger, _ = kinematic_robot
    leg = "BR"
    i = robot.index(leg)
    gait = robot.desc.gait
    rank = leg_roles(robot.desc)[leg].rank
    track = ledger.track[leg_roles(robot.desc)[leg].side]
    ahead = ledger.footholds[track[track.index(ledger.on[leg]) + 1]]
    expected = ahead.xy - gait.ftl_offset * rank * ledger.heading
    assert np.allclose(expected, [0.345 - 0.04, -0.3])  # the flat start, worked by hand
    others = [j for j in range(robot.n) if j != i]
    centroid = polygon_centroid(support_polygon(robot.feet[others, :2]))
    body0 = robot.body.xy.copy()
    start_spot = robot.feet[i].copy()

    log: list[Sample] = []
    t = ticker(NonProbeStep(leg=leg))
    t.run(3000, each=record(i, log))

    assert_running_then(t, Status.SUCCESS)
    assert_margin_positive_every_tick(t)
    assert np.allclose(robot.feet[i], [*expected, 0.0], atol=1e-6)
    assert robot.stance[i]
    assert ledger.on[leg] == ahead.id
    assert np.allclose(ledger.spot[leg], expected)
    assert blackboard("steps") == 1
    # the body moved to the centroid of the polygon of the other five feet
    assert np.linalg.norm(robot.body.xy - centroid) < 1e-3 < np.linalg.norm(body0 - centroid)

    swing = [s.stance for s in log]
    assert statuses(swing)[0][0] is True and statuses(swing)[-1][0] is True
    assert [v for v, _ in statuses(swing)] == [True, False, True], "one swing, stance False"
    lifted = [s for s in log if not s.stance]
    assert max(s.foot[2] for s in lifted) == pytest.approx(gait.swing_height, abs=1e-6)
    # body motion before the swing; during it the foot moves, the body does not
    before = [s for s in log if s.stance][: swing.index(False)]
    assert all(np.allclose(s.foot, start_spot) for s in before)
    assert all(np.allclose(s.body, lifted[0].body) for s in lifted)


@pytest.mark.parametrize("unload_first", [True, False])
def test_a_stepping_foot_is_unloaded_before_it_swings_where_the_robot_says_so(
    kinematic_robot, ticker, unload_first
):
    """With `motion.unload_before_swing` the foot, still in stance, rises at the unload speed
    until it carries less than the contact force, and only then swings; as shipped it is
    swung up at once with its load on it (a PyBullet back foot lifted so rocked the body onto
    the front feet: random-7-00097, 3 force-limit alerts, none with the option)."""
    robot, ledger, _ = kinematic_robot
    assert robot.desc.motion.unload_before_swing is False  # the shipped hexapod
    motion = replace(robot.desc.motion, unload_before_swing=unload_first)
    robot.desc = replace(robot.desc, motion=motion)
    m, period = robot.desc.motion, robot.desc.control_period
    leg = "BR"
    i = robot.index(leg)
    log: list[Sample] = []
    t = ticker(NonProbeStep(leg=leg))
    t.run(3000, each=record(i, log))
    assert_running_then(t, Status.SUCCESS)
    assert_margin_positive_every_tick(t)
    assert ledger.on[leg] is not None and robot.stance[i]

    first_lifted = next(k for k, s in enumerate(log) if not s.stance)
    in_stance = log[:first_lifted]
    raised = [
        (b.foot[2] - a.foot[2], a.load)
        for a, b in itertools.pairwise(in_stance)
        if b.foot[2] > a.foot[2] + 1e-12
    ]
    if unload_first:
        assert len(raised) >= 3, raised  # some periods of rise, each at the unload speed
        assert all(dz <= m.unload_speed * period * (1 + 1e-9) for dz, _ in raised)
        assert all(load >= m.contact_force for _, load in raised)
        assert in_stance[-1].load < m.contact_force <= in_stance[0].load
        assert log[first_lifted].load < m.contact_force
    else:
        assert raised == []  # nothing rises in stance
        assert in_stance[-1].load > 4 * m.contact_force  # swung up with its load (10 N) on it


def test_non_probe_step_front_leg_steps_untested(ready_to_probe):
    robot, ledger, _ = ready_to_probe("flat")
    target = ledger.primary_target("FR", robot.feet_xy())
    n = len(ledger.footholds)
    t = run_to_end(NonProbeStep(leg="FR"), robot)
    assert t.status == Status.SUCCESS
    assert len(ledger.footholds) == n + 1
    fh = ledger.footholds[-1]
    assert fh.state == "untested" and np.allclose(fh.xy, target)
    assert ledger.on["FR"] == fh.id and ledger.limit_of("FR") == np.inf
    assert np.allclose(robot.feet[robot.index("FR")], [*target, 0.0], atol=1e-6)
    assert blackboard("steps") == 3


def test_non_probe_step_fails_with_no_foothold_ahead(kinematic_robot, ticker):
    robot, ledger, _ = kinematic_robot
    ledger.on["BR"] = ledger.on["FR"]  # BR at the front of its track: nothing to follow
    body, feet = robot.body.xy.copy(), robot.feet.copy()
    t = ticker(NonProbeStep(leg="BR"))
    assert t.run(10) == [Status.FAILURE]
    assert "no foothold ahead" in t.root.feedback_message
    assert np.allclose(robot.body.xy, body) and np.allclose(robot.feet, feet)
    assert blackboard("steps") == 0


# --- ProbeStep on sound ground ---------------------------------------------------------------


def test_probe_step_primary_on_flat(ready_to_probe):
    robot, ledger, _ = ready_to_probe("flat")
    i = robot.index("FR")
    target = ledger.primary_target("FR", robot.feet_xy())
    assert np.allclose(target, [0.795 + 0.15, -0.3])  # a half stride ahead of FL (asymmetric)
    spot = robot.feet[i].copy()
    body0 = robot.body.xy.copy()
    steps0 = blackboard("steps")
    n = len(ledger.footholds)

    t, log = probe(robot)

    assert_running_then(t, Status.SUCCESS)
    assert_margin_positive_every_tick(t)
    probes = blackboard("probes")
    assert len(probes) == 1
    rec = probes[0]
    assert rec.leg == "FR" and rec.foothold == "primary"
    assert rec.collapsed is False
    assert (rec.x, rec.y) == pytest.approx(tuple(target), abs=1e-4)
    fmax, d_at_max, d_end, f_end, give_way = rec.features
    assert give_way < 0.05  # sound ground: the force never fell back while pushing
    assert fmax > 20.0
    assert fmax >= f_end > 0.5 * fmax
    assert 0.0 < d_at_max <= d_end + 1e-9
    # the largest load the probing foot carried, seen from outside, is the feature
    assert fmax == pytest.approx(max(s.load for s in log if not s.stance), abs=1e-4)
    assert rec.t_start < rec.t_end <= robot.time + 1e-9

    # the ledger: one new tested foothold, limit = the probe's max force, FR on it
    assert len(ledger.footholds) == n + 1
    fh = ledger.footholds[-1]
    assert fh.state == "tested" and fh.probed_by == "FR"
    assert fh.limit == pytest.approx(fmax, abs=1e-4)
    assert np.allclose(fh.xy, target)
    assert ledger.on["FR"] == fh.id and ledger.track[-1][-1] == fh.id
    assert ledger.limit_of("FR") == fh.limit

    # the foot stands on the probe point
    assert np.allclose(robot.feet[i], [*target, 0.0], atol=1e-4)
    assert robot.stance[i]
    assert blackboard("steps") == steps0 + 1
    assert rec.com_to_probe_m == pytest.approx(np.linalg.norm(robot.body.xy - target), abs=1e-4)

    # order: the body moves to the favourable point first, with the foot still on its spot;
    # from lift-off to the end the body stays there
    lift = next(k for k, s in enumerate(log) if not s.stance)
    at_lift = log[lift].body
    assert np.linalg.norm(at_lift - body0) > 0.05
    assert all(np.allclose(s.foot, spot, atol=1e-6) for s in log[:lift])
    assert all(np.allclose(s.body, at_lift, atol=1e-9) for s in log[lift:])
    legs = [j for j in range(robot.n) if j != i]
    feet = robot.feet.copy()
    feet[i] = [*target, 0.0]  # the probing leg's disc taken around the probe point (Eq. 1)
    centres, radii = workspace_circles(
        feet[:, :2], robot.shoulders_xy(), robot.workspace_radii(feet)
    )
    # ... and around the spot it stood on while the body posed (the foot moved since)
    here, reach = workspace_circles(
        np.array([spot[:2]]), robot.shoulders_xy()[[i]], robot.workspace_radii()[[i]]
    )
    centres, radii = np.vstack([centres, here]), np.append(radii, reach)
    fp = favourable_point(target, support_polygon(robot.feet[legs, :2]), centres, radii)
    assert fp is not None
    assert np.linalg.norm(at_lift - fp) < 1e-4
    centroid = polygon_centroid(support_polygon(robot.feet[legs, :2]))
    assert np.linalg.norm(at_lift - target) < np.linalg.norm(centroid - target)


def behind_patch(tmp_path, x0: float, x1: float, material: str = "styrofoam") -> str:
    """The flat testbed with one patch of `material` on FR's track from x0 to x1 (m)."""
    text = resources.resolve("testbeds", "flat").read_text(encoding="utf-8")
    path = tmp_path / "behind.toml"
    path.write_text(
        text.replace('name = "flat"', 'name = "behind"')
        + f"""
[[region]]
name = "behind"
x = {(x0 + x1) / 2}
y = -0.30
size_x = {x1 - x0}
size_y = 0.16
material = "{material}"
""",
        encoding="utf-8",
    )
    return str(path)


def region_probe(robot, foothold: str = "primary") -> tuple[Ticker, list[Sample]]:
    log: list[Sample] = []
    t = Ticker(ProbeStep(leg="FR", foothold=foothold, spots="region"), robot)
    t.run(8000, each=record(robot.index("FR"), log))
    return t, log


def test_region_probe_tests_every_follower_spot_the_lead_spot_then_the_point(ready_to_probe):
    robot, ledger, _ = ready_to_probe("flat")
    i = robot.index("FR")
    target = ledger.primary_target("FR", robot.feet_xy())
    steps0, n = blackboard("steps"), len(ledger.footholds)

    t, log = region_probe(robot)

    assert_running_then(t, Status.SUCCESS)
    assert_margin_positive_every_tick(t)
    probes = blackboard("probes")
    # the ground under the front of the foot that will stand on the point, then rearmost
    # first: where the back foot, then the middle foot will stand, then the point
    lead = robot.desc.gait.lead_offset
    assert lead == 0.015
    assert [p.behind_m for p in probes] == [-lead, 0.04, 0.02, 0.0]
    ftl = robot.desc.gait.ftl_offset
    for p, dx in zip(probes, (lead, -2 * ftl, -ftl, 0.0), strict=True):
        assert p.leg == "FR" and p.foothold == "primary" and p.outcome == "held"
        assert (p.x, p.y) == pytest.approx((target[0] + dx, target[1]), abs=1e-4)
    assert all(a.t_end < b.t_start for a, b in itertools.pairwise(probes))
    # the foot never stood between the spots: lifted once, down on the point at the end
    lifted = [k for k, s in enumerate(log) if not s.stance]
    assert lifted == list(range(lifted[0], lifted[-1] + 1))
    assert np.allclose(robot.feet[i], [*target, 0.0], atol=1e-4) and robot.stance[i]
    # one tested foothold, good for the least force a spot a foot stands on was tested to
    # (the lead spot is under no foot's centre)
    assert len(ledger.footholds) == n + 1
    fh = ledger.footholds[-1]
    assert fh.state == "tested" and ledger.on["FR"] == fh.id
    stood_on = [p.features[0] for p in probes if p.behind_m >= 0.0]
    assert fh.limit == pytest.approx(min(stood_on), abs=1e-4)
    assert blackboard("steps") == steps0 + 1


def test_region_probe_moves_on_low_between_spots(ready_to_probe):
    """From a spot that held to the next one the foot rises only the respot clearance over
    where it last touched, so each push after the first starts a few millimetres up, not a
    whole probe clearance: the extra spots cost their pushes, not descents."""
    robot, _, _ = ready_to_probe("flat")
    m = robot.desc.motion
    _, log = region_probe(robot)
    probes = blackboard("probes")

    def rise_over_touch(t0: float, t1: float) -> float:
        """How high the foot was between t0 and t1 over where it touched at t1 (m)."""
        between = [s for s in log if t0 < s.time <= t1 + 1e-9]
        touch = min(between, key=lambda s: abs(s.time - t1)).foot[2]
        return max(s.foot[2] for s in between) - touch

    rises = [rise_over_touch(a.t_end, b.t_start) for a, b in itertools.pairwise(probes)]
    assert len(rises) == 3
    # contact is seen a period late (the spots after the first but the point: the spot speed)
    one_sample = max(m.probe_speed, m.spot_push_speed) * robot.desc.control_period
    assert all(0.0 < rise <= m.respot_clearance + one_sample for rise in rises), rises
    # the first push comes down from the probe clearance, as the paper's does
    lift = next(s.time for s in log if not s.stance)
    assert rise_over_touch(lift, probes[0].t_start) > 2 * m.respot_clearance


@pytest.mark.parametrize("spot_speed", [0.05, None])
def test_region_probe_pushes_the_spots_around_the_point_at_the_spot_speed(
    ready_to_probe, spot_speed
):
    """A robot with `motion.spot_speed` pushes the lead and follower spots at it, the point
    itself at the probe speed, as the paper's walk pushes it; the hexapod as shipped has none
    and pushes every spot at the probe speed."""
    robot, _, _ = ready_to_probe("flat")
    assert robot.desc.motion.spot_speed is None  # the shipped hexapod
    robot.desc = replace(robot.desc, motion=replace(robot.desc.motion, spot_speed=spot_speed))
    m = robot.desc.motion
    assert m.probe_speed == pytest.approx(0.02)
    assert m.spot_push_speed == pytest.approx(spot_speed or m.probe_speed)
    _, log = region_probe(robot)
    probes = blackboard("probes")
    assert [p.behind_m for p in probes] == [-0.015, 0.04, 0.02, 0.0]

    def descent_rate(p) -> float:
        """The commanded foot's speed down (m/s) over the push's first 0.1 s of contact."""
        push = [s for s in log if p.t_start <= s.time <= p.t_start + 0.1 + 1e-9]
        assert len(push) >= 5
        return (push[0].foot[2] - push[-1].foot[2]) / (push[-1].time - push[0].time)

    rates = [descent_rate(p) for p in probes]
    assert rates[:3] == pytest.approx([m.spot_push_speed] * 3, rel=1e-6), rates
    assert rates[3] == pytest.approx(m.probe_speed, rel=1e-6), rates
    assert all(p.outcome == "held" for p in probes)


def test_region_probe_rejects_a_foothold_on_a_patch_edge_by_its_lead_spot(ready_to_probe, tmp_path):
    """The point lies 1 cm inside the near edge of a peat patch ahead: the sphere foot leans on
    the wood's corner behind it, which carries most of the push, and the point alone passes as
    sound (random-7-00177, a fall). The lead spot, a foot's radius further on, is pushed with
    no corner under the foot: the patch breaks, and the foothold is rejected."""
    robot, ledger, _ = ready_to_probe("flat")
    target_x = float(ledger.primary_target("FR", robot.feet_xy())[0])
    testbed = behind_patch(tmp_path, target_x - 0.01, target_x + 0.15, "peat")

    robot, ledger, _ = ready_to_probe(testbed)
    t, _ = probe(robot)  # the paper's probe of the point alone
    assert t.status == Status.SUCCESS and blackboard("probes")[-1].outcome == "held"
    assert robot.backend.truth().collapses == []

    robot, ledger, _ = ready_to_probe(testbed)
    n = len(ledger.footholds)
    t, _ = region_probe(robot)
    assert_running_then(t, Status.FAILURE)
    probes = blackboard("probes")
    lead = -robot.desc.gait.lead_offset
    assert [(p.behind_m, p.outcome) for p in probes] == [(lead, "collapsed")]  # fail fast
    assert ledger.footholds[n].state == "collapsed"
    truth = robot.backend.truth()
    assert [(e.leg, e.probing) for e in truth.collapses] == [("FR", True)]
    assert truth.fell is None


def lifted_out_of_a_hole(
    ready_to_probe, tmp_path, push: np.ndarray, catch: Callable[[Robot, int], None] | None = None
) -> tuple[Robot, list[Sample]]:
    """FR's lead spot breaks a foam patch and the foot is lifted out of the hole; while the
    foot is below the surface its sensed position sits `push` (m, xy) off its command, as a
    leg pressed on the hole's wall bends, and `catch` may change what it senses further. The
    robot, and its FR foot tick by tick from the push's end."""
    robot, ledger, _ = ready_to_probe("flat")
    target_x = float(ledger.primary_target("FR", robot.feet_xy())[0])
    robot, _, _ = ready_to_probe(behind_patch(tmp_path, target_x - 0.06, target_x + 0.05))
    i, sense = robot.index("FR"), robot.sense

    def bent(*args, **kwargs):
        s = sense(*args, **kwargs)
        if robot.feet[i, 2] < 0.0:
            robot.feet_measured[i, :2] = robot.feet[i, :2] + push
            if catch is not None:
                catch(robot, i)
        return s

    robot.sense = bent
    t, log = region_probe(robot)
    assert t.status == Status.FAILURE
    assert [p.outcome for p in blackboard("probes")] == ["collapsed"]
    end = blackboard("probes")[0].t_end
    return robot, [s for s in log if s.time >= end - 1e-9]


def test_a_foot_pushed_sideways_in_a_hole_gives_way_before_it_is_lifted(ready_to_probe, tmp_path):
    """PyBullet experiment A runs 7 and 14: the shank pressed on the hole's far wall (18 N),
    and lifted straight up it dragged the body's corner down, 62 N on ML over its 49 N limit.
    Now the foot first goes to where the wall has bent it, and 5 mm further, at the unload
    speed, and only then rises."""
    push = np.array([-0.003, 0.002])
    robot, log = lifted_out_of_a_hole(ready_to_probe, tmp_path, push)
    m = robot.desc.motion
    step = m.unload_speed * robot.desc.control_period  # m in one period
    start = log[0].foot
    gap = float(np.linalg.norm(push))
    yielded = start[:2] + push * (1 + 0.005 / gap)
    away = [s for s in log if s.foot[2] <= start[2] + 1e-9]  # before the foot rises at all
    steps = [np.linalg.norm(b.foot[:2] - a.foot[:2]) for a, b in itertools.pairwise(away)]
    assert max(steps) <= step * (1 + 1e-9)
    # then straight up out of the hole, to the probe clearance, before it moves over; up to
    # the hole's rim at the unload speed, feeling for an edge above it
    top = m.probe_clearance - 1e-9
    rising = [s for s in log if start[2] + 1e-9 < s.foot[2] < top]
    assert rising and all(np.allclose(s.foot[:2], yielded, atol=1e-9) for s in rising)
    in_hole = [s.foot[2] for s in rising if s.foot[2] <= 0.0]
    assert len(in_hole) > 30
    np.testing.assert_allclose(np.diff(in_hole), step, rtol=1e-6)


def test_a_foot_caught_under_an_edge_backs_down_and_steps_away_before_it_rises_on(
    ready_to_probe, tmp_path
):
    """PyBullet random-7-00095: the foot, given way towards a panel's edge at the bottom of
    the hole, caught on the panel's underside 2 mm up (-5.6 N sensed, the leg bent 0.8 mm
    away from the edge); pulled on up at the foot speed it put 46.9 N on ML, over its 42.5 N
    limit. Now it stops, goes 3 mm back down, steps 5 mm the way the catch bends it, and
    rises from there."""
    push = np.array([0.003, 0.004])  # bent towards the edge at the bottom
    bend = np.array([-0.0003, -0.0004])  # caught: bent away from it, and pulled down
    seen: dict[str, np.ndarray] = {}

    def under_the_edge(robot: Robot, i: int) -> None:
        foot = robot.feet[i]
        seen.setdefault("spot", foot[:2].copy())
        seen["bottom"] = min(seen.get("bottom", foot[2]), foot[2])
        yielded = seen["spot"] + push * (1 + 0.005 / np.linalg.norm(push))
        if np.allclose(foot[:2], yielded, atol=1e-9) and foot[2] > seen["bottom"] + 0.002:
            robot.loads[i] = -5.6
            robot.feet_measured[i, :2] = foot[:2] + bend

    robot, log = lifted_out_of_a_hole(ready_to_probe, tmp_path, push, under_the_edge)
    step = robot.desc.motion.unload_speed * robot.desc.control_period
    feet = np.array([s.foot for s in log])
    bottom = feet[0, 2]
    yielded = feet[0, :2] + push * (1 + 0.005 / np.linalg.norm(push))
    at_yield = feet[np.all(np.isclose(feet[:, :2], yielded, atol=1e-9), axis=1)]
    # at the spot it gave way to: up just past the catch, then 3 mm back down
    caught_at = at_yield[:, 2].max()
    assert bottom + 0.002 < caught_at <= bottom + 0.002 + step + 1e-9
    after = feet[int(np.argmax(feet[:, 2] >= caught_at)) :]
    assert after[:, 2].min() == pytest.approx(caught_at - 0.003, abs=1e-9)
    # then 5 mm the way the catch bent it, and from there straight up out of the hole
    away = yielded + bend / np.linalg.norm(bend) * 0.005
    at_away = feet[np.all(np.isclose(feet[:, :2], away, atol=1e-9), axis=1)]
    assert caught_at - 0.003 < at_away[0, 2] <= caught_at - 0.003 + step + 1e-9
    assert np.all(np.diff(at_away[:, 2]) >= -1e-12) and at_away[-1, 2] >= 0.0
    # every move in the hole at the unload speed (a move's end and the next one's start may
    # share a tick)
    in_hole = feet[feet[:, 2] < 0.0]
    moves = np.linalg.norm(np.diff(in_hole, axis=0), axis=1)
    assert moves.max() <= step * np.sqrt(2.0)


def test_a_foot_in_a_hole_where_commanded_goes_straight_up(ready_to_probe, tmp_path):
    """No sideways push (the kinematic robot's foot is where it is commanded): no side move."""
    _, log = lifted_out_of_a_hole(ready_to_probe, tmp_path, np.zeros(2))
    below = [s for s in log if s.foot[2] < 0.0]
    assert below and all(np.allclose(s.foot[:2], log[0].foot[:2]) for s in below)


def test_a_break_under_a_pushs_rim_counts_as_detected_by_its_foothold_test(
    ready_to_probe, tmp_path
):
    """PyBullet Exp. B region I, k = 26.3 cm: the lead spot's centre stands just past a 5 cm
    balsa strip's far edge. Its rim breaks the strip while the wood carries the push, which
    reads held; the spot 2 cm behind the point then comes down in the hole, and the foothold
    is rejected. The collapse counts as detected by the foothold test (no foot stands on
    it), not by the push that broke it, and the record says which push belongs to which test."""
    robot, ledger, _ = ready_to_probe("flat")
    target_x = float(ledger.primary_target("FR", robot.feet_xy())[0])
    far = target_x + robot.desc.gait.lead_offset - 0.006  # the lead spot 6 mm past the strip
    robot, ledger, _ = ready_to_probe(behind_patch(tmp_path, far - 0.05, far, "balsa"))
    first = len(blackboard("probes"))
    t, _ = region_probe(robot)
    assert t.status == Status.FAILURE
    probes = blackboard("probes")[first:]
    lead = -robot.desc.gait.lead_offset
    assert [(p.behind_m, p.outcome) for p in probes] == [
        (lead, "held"),
        (0.04, "held"),
        (0.02, "collapsed"),
    ]
    assert {p.test for p in probes} == {first}
    (event,) = robot.backend.truth().collapses
    assert probes[0].spans(event.time) and event.leg == "FR"
    assert not detected_at_push(event, probes)
    assert detected_by_test(event, probes)
    # pushes without test numbers (records written before) are each a test of their own
    unnumbered = [replace(p, test=None) for p in probes]
    assert not detected_by_test(event, unnumbered)


def test_region_probe_without_a_lead_offset_tests_the_followers_spots_and_the_point(
    ready_to_probe,
):
    robot, ledger, _ = ready_to_probe("flat")
    ledger.robot = replace(ledger.robot, gait=replace(ledger.robot.gait, lead_offset=0.0))
    region_probe(robot)
    assert [p.behind_m for p in blackboard("probes")] == [0.04, 0.02, 0.0]


def test_region_probe_takes_the_load_off_slowly_between_spots(ready_to_probe):
    """Between two spots the loaded foot rises at the unload speed until it carries nothing,
    then at the foot speed: lifted at once, the body drops onto the other feet (on PyBullet
    that jolt put 50 N on a foot whose foothold was tested to 48 N)."""
    robot, _, _ = ready_to_probe("flat")
    m, period = robot.desc.motion, robot.desc.control_period
    _, log = region_probe(robot)

    rises = [
        (b.foot[2] - a.foot[2], a.load)
        for a, b in itertools.pairwise(log)
        if not a.stance and b.foot[2] > a.foot[2] + 1e-12
    ]
    loaded = [dz for dz, load in rises if load >= m.contact_force]
    free = [dz for dz, load in rises if load < m.contact_force]
    # three unloads (after the lead spot and the spots 4 and 2 cm behind), each some periods
    assert len(loaded) >= 6, rises
    assert max(loaded) <= m.unload_speed * period * (1 + 1e-9)
    assert max(free) > 2 * m.unload_speed * period  # unloaded, the foot goes at its own speed
    probes = blackboard("probes")
    assert [p.outcome for p in probes] == ["held"] * 4


def test_region_probe_rejects_a_foothold_whose_follower_spot_collapses(ready_to_probe, tmp_path):
    """A patch 4 cm behind the probe point, under the back foot's spot only: the point itself
    is sound, yet the first probe breaks the patch and the foothold is rejected without
    probing on."""
    target_x = 0.945
    robot, ledger, _ = ready_to_probe(behind_patch(tmp_path, target_x - 0.05, target_x - 0.03))
    i = robot.index("FR")
    n = len(ledger.footholds)

    t, _ = region_probe(robot)

    assert_running_then(t, Status.FAILURE)
    probes = blackboard("probes")
    lead = -robot.desc.gait.lead_offset
    assert [(p.behind_m, p.outcome) for p in probes] == [(lead, "held"), (0.04, "collapsed")]
    fh = ledger.footholds[n]
    assert fh.state == "collapsed" and np.allclose(fh.xy, [target_x, -0.3])
    assert fh.id not in ledger.track[-1]
    truth = robot.backend.truth()
    assert [(e.leg, e.probing) for e in truth.collapses] == [("FR", True)]
    assert truth.fell is None and not robot.stance[i]
    # the paper's probe tests the point alone and passes the same foothold as sound
    robot, ledger, _ = ready_to_probe(behind_patch(tmp_path, target_x - 0.05, target_x - 0.03))
    t, _ = probe(robot)
    assert t.status == Status.SUCCESS and blackboard("probes")[-1].outcome == "held"


def test_a_push_into_the_hole_a_collapse_left_is_a_collapse(ready_to_probe, tmp_path):
    """One long patch under both footholds' rear spots: the primary's first push breaks it,
    and the alternative's first push then goes down to the probe depth touching nothing. No
    ground is no foothold: collapsed (not "untested", as a push that fell short)."""
    robot, _, _ = ready_to_probe(behind_patch(tmp_path, 0.79, 0.92))
    t, _ = region_probe(robot)
    assert t.status == Status.FAILURE
    fb = Ticker(CollapseFallback(leg="FR"), robot)
    fb.run(5000)
    assert fb.status == Status.SUCCESS
    t, _ = region_probe(robot, foothold="alternative")
    assert t.status == Status.FAILURE
    lead = -robot.desc.gait.lead_offset
    # the primary's lead spot lies past the patch; the alternative's, on it
    ahead, first, second = blackboard("probes")
    assert (ahead.foothold, ahead.behind_m, ahead.outcome) == ("primary", lead, "held")
    assert (first.foothold, first.behind_m, first.outcome) == ("primary", 0.04, "collapsed")
    assert (second.foothold, second.behind_m, second.outcome) == ("alternative", lead, "collapsed")
    assert second.features == [0.0] * 5 and second.detector.endswith("+no-ground")
    assert len(robot.backend.truth().collapses) == 1  # the one patch, broken once


def test_probe_step_from_the_start_stance(kinematic_robot):
    robot, ledger, _ = kinematic_robot
    target = ledger.primary_target("FR", robot.feet_xy())
    t, _ = probe(robot)
    assert t.status == Status.SUCCESS
    assert_margin_positive_every_tick(t)
    assert np.allclose(robot.feet[robot.index("FR")], [*target, 0.0], atol=1e-4)


# --- ProbeStep on a collapsing foothold, the fallback, the alternative, the stop --------------


@pytest.mark.parametrize("testbed", ["experiment-a", "double-collapse"])
def test_probe_step_detects_a_collapse(ready_to_probe, testbed):
    robot, ledger, _ = ready_to_probe(testbed)
    i = robot.index("FR")
    target = ledger.primary_target("FR", robot.feet_xy())
    on_before = ledger.on["FR"]
    steps0 = blackboard("steps")

    t, _ = probe(robot)

    assert_running_then(t, Status.FAILURE)
    assert_margin_positive_every_tick(t)
    rec = blackboard("probes")[-1]
    assert rec.collapsed is True and rec.foothold == "primary"
    fh = ledger.footholds[-1]
    assert fh.state == "collapsed" and fh.probed_by == "FR"
    assert np.allclose(fh.xy, target)
    assert fh.id not in ledger.track[-1]
    assert ledger.on["FR"] == on_before
    assert blackboard("steps") == steps0
    # the foot is lifted clear, above the probe point
    assert not robot.stance[i]
    clearance = robot.desc.motion.probe_clearance
    assert np.allclose(robot.feet[i], [*target, clearance], atol=1e-4)
    # ground truth: the patch gave way under the probe, nobody fell
    truth = robot.backend.truth()
    assert truth.fell is None
    assert len(truth.collapses) == 1
    event = truth.collapses[0]
    assert event.leg == "FR" and event.probing is True
    assert rec.t_start - 1e-6 <= event.time <= rec.t_end + 1e-6
    margin = stability_margin_now(robot)
    assert margin is not None and margin > 0.0
    assert robot.stance.sum() == robot.n - 1


def test_target_force_keeps_the_other_feet_within_their_limits(ready_to_probe):
    """The push moves weight between the other feet: the foot whose load grows most with it
    gets a foothold limit halfway, and the target force must stop where that foot reaches
    its limit less the margin, not where the body would lift."""
    from bt_probe.behaviours import probing
    from bt_probe.behaviours.manoeuvres import Walker
    from bt_probe.walk.force_model import predicted_forces

    robot, ledger, _ = ready_to_probe("experiment-a")
    w = Walker(robot, ledger)
    i = robot.index("FR")
    target = ledger.primary_target("FR", robot.feet_xy())
    legs = w.support(exclude=[i])
    feet = np.vstack([robot.feet[legs, :2], target])
    margin = robot.desc.motion.force_limit_margin

    def others(force: float) -> np.ndarray:
        return predicted_forces(robot.body.xy, feet, robot.weight, {len(legs): force})[:-1]

    free = probing.target_force(w, i, target)
    grows = others(free) - others(0.0)
    j = int(np.argmax(grows))
    assert grows[j] > 1.0  # some foot takes weight as FR pushes
    halfway = others(0.0)[j] + 0.5 * grows[j]
    ledger.footholds[ledger.on[robot.names[legs[j]]]].limit = halfway / (1.0 - margin)

    bound = probing.target_force(w, i, target)
    assert 0.3 * free < bound < 0.7 * free
    assert np.all(others(bound) <= ledger.limits()[legs] * (1.0 - margin) + 1e-6)
    assert others(bound)[j] == pytest.approx(halfway, abs=0.05)


def collapsed_and_returned(ready_to_probe, testbed: str):
    """FR's primary probe collapsed and CollapseFallback ran: (rig, fallback ticker)."""
    rig = ready_to_probe(testbed)
    robot = rig[0]
    spot = rig[1].spot["FR"].copy()
    t, _ = probe(robot)
    assert t.status == Status.FAILURE
    fb = Ticker(CollapseFallback(leg="FR"), robot)
    fb.run(5000)
    return rig, fb, spot


def test_collapse_fallback_returns_the_foot(ready_to_probe):
    (robot, _, _), t, spot = collapsed_and_returned(ready_to_probe, "experiment-a")
    assert_running_then(t, Status.SUCCESS)
    i = robot.index("FR")
    assert np.allclose(robot.feet[i], [*spot, 0.0], atol=1e-4)
    assert robot.stance.all()
    assert_margin_positive_every_tick(t)
    margin = stability_margin_now(robot)
    assert margin is not None and margin > 0.0
    assert robot.backend.truth().fell is None


def test_probe_step_alternative_after_fallback(ready_to_probe):
    (robot, ledger, _), _, _ = collapsed_and_returned(ready_to_probe, "experiment-a")
    primary = ledger.primary_target("FR", robot.feet_xy())
    expected = primary - robot.desc.gait.alternative_offset * ledger.heading
    assert np.allclose(expected, [0.945 - 0.10, -0.3])

    t, _ = probe(robot, foothold="alternative")

    assert_running_then(t, Status.SUCCESS)
    assert_margin_positive_every_tick(t)
    rec = blackboard("probes")[-1]
    assert rec.foothold == "alternative" and rec.collapsed is False
    assert (rec.x, rec.y) == pytest.approx(tuple(expected), abs=1e-4)
    assert np.allclose(robot.feet[robot.index("FR")], [*expected, 0.0], atol=1e-4)
    assert ledger.footholds[ledger.on["FR"]].state == "tested"
    assert len(robot.backend.truth().collapses) == 1


def test_stop_on_second_collapse(ready_to_probe):
    (robot, _, _), _, spot = collapsed_and_returned(ready_to_probe, "double-collapse")
    t, _ = probe(robot, foothold="alternative")
    assert t.status == Status.FAILURE
    assert blackboard("probes")[-1].collapsed is True
    truth = robot.backend.truth()
    assert [e.probing for e in truth.collapses] == [True, True]
    assert truth.fell is None
    assert blackboard("outcome") is None

    stop = Ticker(StopOnSecondCollapse(leg="FR"), robot)
    stop.run(5000)

    assert_running_then(stop, Status.FAILURE)
    assert_margin_positive_every_tick(stop)
    assert blackboard("outcome") == "stopped"
    assert stop.root.feedback_message == (
        "FR: the primary foothold collapsed; the alternative foothold collapsed; stopped"
    )
    assert np.allclose(robot.feet[robot.index("FR")], [*spot, 0.0], atol=1e-4)
    assert robot.stance.all()
    margin = stability_margin_now(robot)
    assert margin is not None and margin > 0.0
    assert robot.backend.truth().fell is None


def test_stop_says_what_failed_when_nothing_collapsed(ready_to_probe):
    """The tree reaches StopOnSecondCollapse on any failure of the two probes: a push that
    fell short and a point out of reach must not be reported as two collapses."""
    robot, _, _ = ready_to_probe("experiment-a")
    probes = blackboard("probes")
    held = replace(_record("FR", "primary"), outcome="held")
    probes += [
        held,
        _record("FL", "primary"),
        replace(_record("FR", "primary"), outcome="untested", target_force_n=31.25),
        replace(_record("FR", "alternative", x=0.845), outcome="unreachable"),
    ]
    stop = Ticker(StopOnSecondCollapse(leg="FR"), robot)
    stop.run(5000)
    assert_running_then(stop, Status.FAILURE, at_least=1)  # the foot stands: a short return
    message = stop.root.feedback_message
    assert message == (
        "FR: the primary push stopped short of 31.2 N (untested); the alternative probe point "
        "(0.845, -0.300) was out of reach; stopped"
    )
    assert "collapsed" not in message
    assert blackboard("outcome") == "stopped"


def test_stop_reason_reads_only_this_attempt() -> None:
    """Only the leg's probes since its last foothold that held count; a foothold with no
    probe (the stance could not be posed for it) says so."""
    from bt_probe.behaviours.stop_on_second_collapse import stop_reason

    earlier = [_record("FR", "alternative"), replace(_record("FR", "primary"), outcome="held")]
    assert stop_reason("FR", [*earlier, _record("FR", "primary")]) == (
        "FR: the primary foothold collapsed; the alternative foothold was not probed; stopped"
    )
    # region-aware: the alternative's rear spots held before its point failed
    spots = [
        replace(_record("FR", "primary"), behind_m=0.04),
        replace(_record("FR", "alternative", x=0.805), outcome="held", behind_m=0.04),
        replace(_record("FR", "alternative", x=0.825), outcome="held", behind_m=0.02),
        replace(_record("FR", "alternative", x=0.845), outcome="untested"),
    ]
    assert stop_reason("FR", [*earlier, *spots]) == (
        "FR: the primary foothold collapsed 4 cm behind its point; the alternative push "
        "stopped short of 30.0 N (untested); stopped"
    )
    assert stop_reason("FL", [*earlier, _record("FR", "primary")]) == (
        "FL: the primary foothold was not probed; the alternative foothold was not probed; stopped"
    )


def _record(leg: str, foothold: str, x: float = 0.945) -> ProbeRecord:
    """A collapsed probe record of `leg`'s `foothold` at (x, -0.3)."""
    return ProbeRecord(
        leg=leg,
        foothold=foothold,
        x=x,
        y=-0.3,
        t_start=1.0,
        t_end=2.0,
        target_force_n=30.0,
        features=[],
        collapsed=True,
        outcome="collapsed",
        probability=0.99,
        detector="svm",
        com_to_probe_m=0.2,
        farthest_support_m=0.5,
    )


# --- construction without a robot, setup, ports ----------------------------------------------

NEEDS_ROBOT = [
    pytest.param(NonProbeStep, {"leg": "BR"}, id="NonProbeStep"),
    pytest.param(ProbeStep, {"leg": "FR"}, id="ProbeStep"),
    pytest.param(CollapseFallback, {"leg": "FR"}, id="CollapseFallback"),
    pytest.param(StopOnSecondCollapse, {"leg": "FR"}, id="StopOnSecondCollapse"),
    pytest.param(GoalReached, {}, id="GoalReached"),
    pytest.param(NextSwingLeg, {"leg": "{swing_leg}"}, id="NextSwingLeg"),
]


def _every_behaviour() -> list[py_trees.behaviour.Behaviour]:
    return [
        NextSwingLeg(leg="{swing_leg}"),
        IsProbeLeg(leg="{swing_leg}"),
        GoalReached(),
        NonProbeStep(leg="{swing_leg}"),
        ProbeStep(leg="{swing_leg}", foothold="alternative"),
        CollapseFallback(leg="{swing_leg}"),
        StopOnSecondCollapse(leg="{swing_leg}"),
    ]


def test_behaviours_build_and_render_without_a_robot():
    for b in _every_behaviour():
        text = py_trees.display.unicode_tree(b)
        assert b.name in text
    for name in resources.shipped_names("trees"):
        root = load_tree(name).root
        text = py_trees.display.unicode_tree(root)
        assert "ProbeStep" in text or name == "plain_walk"
        assert "NonProbeStep" in text


@pytest.mark.parametrize(("cls", "ports"), NEEDS_ROBOT)
def test_setup_without_a_robot_says_so(cls, ports):
    behaviour = cls(**ports)
    with pytest.raises(Exception, match=rf"{behaviour.name}.*robot") as info:
        behaviour.setup()
    assert not isinstance(info.value, AttributeError)


def test_is_probe_leg_needs_no_robot():
    IsProbeLeg(leg="FR").setup()


def test_port_undeclared():
    with pytest.raises(PortError, match=r"NonProbeStep: undeclared port 'speed'"):
        NonProbeStep(leg="BR", speed=1.0)


def test_port_missing_required():
    with pytest.raises(PortError, match=r"ProbeStep: missing required port 'leg'"):
        ProbeStep(foothold="primary")


def test_port_malformed_reference_names_the_port():
    with pytest.raises(PortError, match=r"NonProbeStep: port 'leg'"):
        NonProbeStep(leg="{swing_leg")


@pytest.mark.parametrize("value", ["{swing_leg", "swing_leg}", "{swing leg}", "{}"])
def test_port_malformed_reference(value):
    with pytest.raises(PortError, match="malformed blackboard reference"):
        NonProbeStep(leg=value)


def test_port_output_needs_a_reference():
    with pytest.raises(PortError, match=r"NextSwingLeg: output port 'leg' needs a \{key\}"):
        NextSwingLeg(leg="BR")


def test_port_choice_read_from_the_blackboard_is_checked(kinematic_robot, ticker):
    t = ticker(IsProbeLeg(leg="FR", legs="{which}"))
    set_blackboard(which="some")
    with pytest.raises(PortError, match="'legs'"):
        t.tick()


# --- the harness itself ----------------------------------------------------------------------


def test_statuses_compresses_runs():
    s, r, f = Status.SUCCESS, Status.RUNNING, Status.FAILURE
    assert statuses([]) == []
    assert statuses([r, r, r, s]) == [(r, 3), (s, 1)]
    assert statuses([s, f, f, s]) == [(s, 1), (f, 2), (s, 1)]


def test_blackboard_helpers_accept_keys_with_or_without_slash(kinematic_robot):
    set_blackboard(goal_x=1.25)
    assert blackboard("/goal_x") == 1.25 == blackboard("goal_x")
    set_blackboard({"/swing_leg": "ML"})
    assert blackboard("swing_leg") == "ML"
    with pytest.raises(KeyError, match="/never_written"):
        blackboard("never_written")


def test_make_robot_seeds_like_a_run(kinematic_robot):
    robot, ledger, testbed = kinematic_robot
    assert blackboard(bb.FOOTHOLDS) is ledger
    assert blackboard(bb.PROBES) == []
    assert blackboard(bb.OUTCOME) is None
    assert blackboard(bb.GOAL_X) == testbed.goal_x
    assert blackboard(bb.GAIT_STEP) == 0 and blackboard(bb.STEPS) == 0
    assert blackboard(bb.PROBE_LEGS) == ("FL", "FR")
    assert robot.stance.all() and np.allclose(robot.feet[:, 2], 0.0)
    assert robot.time == 0.0
    assert stability_margin_now(robot) > 0.0


def test_ticker_runs_one_control_period_per_tick(kinematic_robot, ticker):
    robot = kinematic_robot[0]
    t = ticker(NonProbeStep(leg="BR"))
    assert t.status == Status.INVALID
    assert t.run(max_ticks=5) == [Status.RUNNING] * 5
    assert t.ticks == 5 and len(t.margins) == 5
    assert robot.time == pytest.approx(5 * robot.desc.control_period)


def test_run_to_end_raises_when_still_running(kinematic_robot):
    with pytest.raises(RuntimeError, match="still RUNNING after 3 ticks"):
        run_to_end(NonProbeStep(leg="BR"), kinematic_robot[0], max_ticks=3)


# --- ProbeStep refusing what it cannot test -------------------------------------------------


class _FarProbe(ProbeStep):
    """ProbeStep aimed at a point 0.8 m ahead of FR: beyond any posing's reach."""

    def target(self, leg: str) -> np.ndarray:
        r = self.walker.robot
        return r.feet[r.index(leg), :2] + np.array([0.8, 0.0])


def test_probe_step_refuses_a_probe_point_out_of_reach(kinematic_robot, ticker):
    robot, _, _ = kinematic_robot
    i = robot.index("FR")
    spot = robot.feet[i].copy()
    t = ticker(_FarProbe(leg="FR"))
    statuses = t.run(5000)
    assert statuses[-1] == Status.FAILURE
    assert "out of reach" in t.root.feedback_message
    rec = blackboard("probes")[-1]
    assert rec.outcome == "unreachable" and rec.collapsed is False
    assert rec.features == []
    # it never lifted the foot: no push with a stretched leg, no workspace violation
    assert robot.stance[i] and np.allclose(robot.feet[i], spot)
    assert robot.workspace_violations() == []


class _InwardProbe(ProbeStep):
    """Probe a point ahead of the foot and in towards the body."""

    def target(self, leg: str) -> np.ndarray:
        r = self.walker.robot
        return r.feet[r.index(leg), :2] + np.array([0.25, 0.25])


def test_probe_step_keeps_the_standing_probe_foot_in_reach(ready_to_probe):
    robot, _, _ = ready_to_probe("flat")
    i = robot.index("FR")
    target = robot.feet[i, :2] + np.array([0.25, 0.25])
    legs = [j for j in range(robot.n) if j != i]
    feet = robot.feet.copy()
    feet[i] = [*target, 0.0]
    centres, radii = workspace_circles(
        feet[:, :2], robot.shoulders_xy(), robot.workspace_radii(feet)
    )
    eq1_only = favourable_point(target, support_polygon(robot.feet[legs, :2]), centres, radii)
    here, reach = workspace_circles(
        robot.feet[:, :2], robot.shoulders_xy(), robot.workspace_radii()
    )
    # the case guarded: Eq. 1's disc around the probe point alone poses the body beyond the
    # reach of the probing foot, which still stands where it is
    assert eq1_only is not None and np.linalg.norm(here[i] - eq1_only) > reach[i] + 1e-3

    slack: list[float] = []

    def each(t: Ticker) -> None:
        if t.robot.stance[i] and len(slack) == t.ticks - 1:  # up to the lift-off
            slack.append(reach[i] - float(np.linalg.norm(here[i] - t.robot.body.xy)))

    t = Ticker(_InwardProbe(leg="FR"), robot)
    t.run(5000, each=each)
    assert t.status == Status.SUCCESS
    assert len(slack) > 50 and min(slack) >= -1e-6
    assert robot.workspace_violations() == []


def test_probe_step_calls_a_push_that_levels_off_short_untested():
    # the probing foot's load never passes 6 N, however hard it pushes: the push levels off
    # far below its target, the foothold is not tested for its stance load and is refused
    i = 3  # FR (legs in the robot file's order: FL ML BL FR MR BR)

    def capped(t: float, feet: np.ndarray, loads: np.ndarray) -> np.ndarray:
        return np.where(np.arange(len(loads)) == i, np.minimum(loads, 6.0), loads)

    robot, ledger, _ = make_robot("flat", script=capped)
    assert robot.index("FR") == i
    for leg in ("BR", "MR"):
        assert run_to_end(NonProbeStep(leg=leg), robot).status == Status.SUCCESS
    n = len(ledger.footholds)
    t, _ = probe(robot)
    assert t.status == Status.FAILURE
    rec = blackboard("probes")[-1]
    assert rec.outcome == "untested" and rec.collapsed is False
    assert rec.features[0] <= 6.0 + 1e-9
    assert rec.features[0] < robot.desc.motion.probe_min_fraction * rec.target_force_n
    assert "levelled off" in t.root.feedback_message
    assert len(ledger.footholds) == n + 1 and ledger.footholds[-1].state == "collapsed"
    assert not robot.stance[i]  # lifted clear, for the fallback to put back
