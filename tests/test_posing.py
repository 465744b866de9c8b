"""Tests for bt_probe.walk.posing: the safety property of posing paths (Eq. 2-3), and its behaviour.

The acceptance property (DESIGN.md §3): along a posing path no foot's predicted force exceeds
the limit its foothold was tested to, less the margin kept free (``limit * (1 -
limit_margin)``), and the CoM stays inside the support polygon (SP) by at least
``min_margin``. The body moves along straight segments between the waypoints, so the property
is checked at every waypoint and at points interpolated along each segment, on 1,000 seeded
random crawl stances: five support feet around the body (one leg swinging), random foothold
force limits (some infinite), a random safe start and a random goal inside the SP, near its
edges, outside it, or at the probe point.

Loads are evaluated with ``force_model.predicted_forces`` and the margin with
``geometry.stability_margin``; nothing here reuses posing's own constraint code.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest

from bt_probe.walk.force_model import force_gradients, predicted_forces
from bt_probe.walk.geometry import (
    convex_hull,
    polygon_centroid,
    stability_margin,
    workspace_circles,
)
from bt_probe.walk.posing import PosingGains, PosingLimits, PosingPath, is_safe, pose_path

#: m g of the paper's hexapod (9.51 kg).
WEIGHT = 9.51 * 9.81
#: Shoulder (coxa) positions of the paper's hexapod, legs FL, ML, BL, FR, MR, BR.
SHOULDERS = np.array(
    [[0.175, 0.09], [0.0, 0.14], [-0.175, 0.09], [0.175, -0.09], [0.0, -0.14], [-0.175, -0.09]]
)
#: Which leg swings, and how often (the front legs probe).
SWING_WEIGHTS = np.array([0.3, 0.1, 0.1, 0.3, 0.1, 0.1])
#: K of Eq. 2, the CoM margin and the force-limit margin of the robot description.
STEP = 0.005
MIN_MARGIN = 0.03
LIMIT_MARGIN = 0.1
#: Interpolated points per segment (besides its two ends).
PER_SEGMENT = 5
#: Round-off allowed on a constraint (N for loads, m for lengths).
TOL_N = 1e-9
TOL_M = 1e-9
CASES = 1000


@dataclass
class Case:
    """One posing problem: constraints, a safe start, a goal, and what kind of goal."""

    lim: PosingLimits
    start: np.ndarray
    goal: np.ndarray
    kind: str
    hull: np.ndarray  # the SP (counter-clockwise)


def posing_case(rng: np.random.Generator) -> Case:
    """A random crawl stance with force-limited footholds, a safe start and a goal.

    Feet 0.25-0.35 m out from the centre line and +/-0.15 m fore-aft of their shoulders; one
    leg (mostly a front one) swings and is left out of the SP. The limits are drawn between
    1.1x and 3x each foot's predicted load at a reference CoM near the SP centroid (where the
    footholds were loaded before; at least 5 % of the weight), 20 % of them infinite (an
    untested but solid foothold). Half of the cases keep the swing leg standing during the
    manoeuvre, with a limit of its own (``standing_xy``). Workspace discs around ``f_i - b_i``
    leave 3-20 cm of reach beyond the body origin. The start is a random point where
    :func:`bt_probe.walk.posing.is_safe` holds; the goal is a random point of the SP, a point within
    3 cm of an edge (either side, or up to 6 cm in), a far point, or the probe point ahead of
    the swing foot.
    """
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    while True:
        feet = SHOULDERS.copy()
        feet[:, 0] += rng.uniform(-0.15, 0.15, 6)
        feet[:, 1] = side * rng.uniform(0.25, 0.35, 6)
        swing = int(rng.choice(6, p=SWING_WEIGHTS))
        support = np.delete(feet, swing, axis=0)
        hull = convex_hull(support)
        ref = polygon_centroid(hull) + rng.uniform(-0.04, 0.04, 2)
        if stability_margin(ref, hull) < MIN_MARGIN + 0.005:
            continue
        floor = 0.05 * WEIGHT
        loads = predicted_forces(ref, support, WEIGHT)
        limits = rng.uniform(1.1, 3.0, 5) * np.maximum(loads, floor)
        limits[rng.random(5) < 0.2] = np.inf
        standing_xy = standing_limits = None
        if rng.random() < 0.5:
            standing_xy = feet[swing : swing + 1].copy()
            load = predicted_forces(ref, feet, WEIGHT)[swing]
            infinite = rng.random() < 0.2
            standing_limits = np.array(
                [np.inf if infinite else rng.uniform(1.1, 3.0) * max(load, floor)]
            )
        centres, _ = workspace_circles(feet, SHOULDERS, np.zeros(6))
        radii = np.hypot(centres[:, 0], centres[:, 1]) + rng.uniform(0.03, 0.2, 6)
        lim = PosingLimits(
            feet_xy=support,
            limits=limits,
            weight=WEIGHT,
            centres=centres,
            radii=radii,
            min_margin=MIN_MARGIN,
            limit_margin=LIMIT_MARGIN,
            standing_xy=standing_xy,
            standing_limits=standing_limits,
        )
        start = _safe_start(rng, lim, hull, ref)
        if start is None:
            continue
        kind = str(rng.choice(["inside", "edge", "outside", "probe"], p=[0.35, 0.25, 0.25, 0.15]))
        return Case(lim, start, _goal(rng, kind, hull, feet[swing]), kind, hull)


def _safe_start(
    rng: np.random.Generator, lim: PosingLimits, hull: np.ndarray, ref: np.ndarray
) -> np.ndarray | None:
    """A random safe CoM: near the reference or anywhere in the SP's bounding box.

    200 candidates are screened at once with the checks of this module; the first that
    passes must also pass :func:`bt_probe.walk.posing.is_safe`, which has the last word.
    """
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    near = rng.random(200) < 0.5
    cands = np.where(
        near[:, None], ref + rng.normal(0.0, 0.03, (200, 2)), rng.uniform(lo, hi, (200, 2))
    )
    for c in cands[safe_mask(cands, lim, hull)]:
        if is_safe(c, lim):
            return c
    return None


def _goal(rng: np.random.Generator, kind: str, hull: np.ndarray, swing_foot: np.ndarray):
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    if kind == "inside":
        while True:
            g = rng.uniform(lo, hi)
            if stability_margin(g, hull) > 0.0:
                return g
    if kind == "edge":
        j = int(rng.integers(len(hull)))
        a, b = hull[j], hull[(j + 1) % len(hull)]
        d = b - a
        inward = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        return a + rng.uniform(0.0, 1.0) * d + inward * rng.uniform(-0.03, 0.06)
    if kind == "outside":
        ang = rng.uniform(0.0, 2.0 * math.pi)
        return rng.uniform(0.4, 1.5) * np.array([math.cos(ang), math.sin(ang)])
    return swing_foot + np.array([rng.uniform(0.1, 0.3), rng.uniform(-0.05, 0.05)])


# --------------------------------------------------------------------------------------------
# checking a path
# --------------------------------------------------------------------------------------------


@dataclass
class Worst:
    """The tightest each constraint got along the points checked (negative: violated)."""

    force_slack: float = math.inf  # N, min over limited feet of limit*(1-margin) - load
    force_ratio: float = 0.0  # max load / (limit*(1-margin))
    margin: float = math.inf  # m, min CoM margin inside the SP
    disc_slack: float = math.inf  # m, min radius - distance to a workspace disc centre

    def update(self, other: Worst) -> None:
        self.force_slack = min(self.force_slack, other.force_slack)
        self.force_ratio = max(self.force_ratio, other.force_ratio)
        self.margin = min(self.margin, other.margin)
        self.disc_slack = min(self.disc_slack, other.disc_slack)

    @property
    def ok(self) -> bool:
        return (
            self.force_slack >= -TOL_N
            and self.margin >= MIN_MARGIN - TOL_M
            and self.disc_slack >= -TOL_M
        )


def constraint_sets(lim: PosingLimits) -> list[tuple[np.ndarray, np.ndarray]]:
    """(feet, reduced limits) to check: the support feet, and with the standing feet too."""
    sets = [(lim.feet_xy, lim.limits * (1.0 - lim.limit_margin))]
    if lim.standing_xy is not None and len(lim.standing_xy):
        assert lim.standing_limits is not None
        feet = np.vstack([lim.feet_xy, lim.standing_xy])
        limits = np.concatenate([lim.limits, lim.standing_limits]) * (1.0 - lim.limit_margin)
        sets.append((feet, limits))
    return sets


def loads_at(points: np.ndarray, feet: np.ndarray, weight: float) -> np.ndarray:
    """``predicted_forces`` at many CoMs (len(points) x n), fast.

    Where the minimum-norm split over all feet has no negative load it is exactly what
    ``predicted_forces`` returns (one matrix product for all points); elsewhere
    ``predicted_forces`` itself is called. ``test_loads_at_is_predicted_forces`` checks it.
    """
    a = np.vstack([np.ones(len(feet)), feet[:, 0], feet[:, 1]])
    b = weight * np.column_stack([np.ones(len(points)), points])
    f = b @ np.linalg.pinv(a).T
    for k in np.flatnonzero((f < -1e-12).any(axis=1)):
        f[k] = predicted_forces(points[k], feet, weight)
    return np.maximum(f, 0.0)


def edge_margins(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """The signed distance to the nearest edge line of a convex CCW polygon: the margin inside,
    negative (though not the distance to the polygon) outside."""
    d = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([-d[:, 1], d[:, 0]]) / np.linalg.norm(d, axis=1)[:, None]
    return (points @ normals.T - np.einsum("ij,ij->i", normals, hull)).min(axis=1)


def margins_at(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """``stability_margin`` at many CoMs: the nearest edge line inside, the exact value near
    or past the boundary."""
    m = edge_margins(points, hull)
    for k in np.flatnonzero(m < MIN_MARGIN + 1e-6):
        m[k] = stability_margin(points[k], hull)
    return m


def worst_at(points: np.ndarray, lim: PosingLimits, hull: np.ndarray) -> Worst:
    w = Worst()
    if len(points) == 0:
        return w
    for feet, eff in constraint_sets(lim):
        limited = np.isfinite(eff)
        if limited.any():
            f = loads_at(points, feet, lim.weight)[:, limited]
            w.force_slack = min(w.force_slack, float((eff[limited] - f).min()))
            w.force_ratio = max(w.force_ratio, float((f / eff[limited]).max()))
    w.margin = float(margins_at(points, hull).min())
    if len(lim.radii):
        gap = lim.radii - np.linalg.norm(points[:, None, :] - lim.centres[None], axis=2)
        w.disc_slack = float(gap.min())
    return w


def safe_mask(points: np.ndarray, lim: PosingLimits, hull: np.ndarray) -> np.ndarray:
    """Which points satisfy every constraint (the per-point form of :func:`worst_at`)."""
    ok = edge_margins(points, hull) >= MIN_MARGIN - TOL_M
    if len(lim.radii):
        gap = lim.radii - np.linalg.norm(points[:, None, :] - lim.centres[None], axis=2)
        ok &= (gap >= -TOL_M).all(axis=1)
    for feet, eff in constraint_sets(lim):
        limited = np.isfinite(eff)
        if limited.any() and ok.any():
            f = loads_at(points[ok], feet, lim.weight)[:, limited]
            ok[ok] = (f <= eff[limited] + TOL_N).all(axis=1)
    return ok


def interpolated(points: np.ndarray, per_segment: int = PER_SEGMENT) -> np.ndarray:
    """`per_segment` evenly spaced points strictly inside each segment of the polyline."""
    if len(points) < 2:
        return np.zeros((0, 2))
    t = np.linspace(0.0, 1.0, per_segment + 2)[1:-1]
    a, b = points[:-1], points[1:]
    return (a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)


@dataclass
class Outcome:
    case: Case
    path: PosingPath
    at_waypoints: Worst
    along_segments: Worst


@pytest.fixture(scope="module")
def campaign() -> list[Outcome]:
    """The 1,000 seeded cases, posed once and checked at waypoints and along segments."""
    rng = np.random.default_rng(20240611)
    out = []
    for _ in range(CASES):
        case = posing_case(rng)
        path = pose_path(case.start, case.goal, case.lim, STEP)
        out.append(
            Outcome(
                case,
                path,
                worst_at(path.points, case.lim, case.hull),
                worst_at(interpolated(path.points), case.lim, case.hull),
            )
        )
    return out


def _summary(outcomes: list[Outcome]) -> str:
    by_kind = Counter((o.case.kind, o.path.reason) for o in outcomes)
    reasons = Counter(o.path.reason for o in outcomes)
    lines = [f"posing over {len(outcomes)} random stances: {dict(reasons)}"]
    for kind in ("inside", "edge", "outside", "probe"):
        lines.append(
            f"  {kind:<8} "
            + ", ".join(f"{r} {n}" for (k, r), n in sorted(by_kind.items()) if k == kind)
        )
    safe = [o for o in outcomes if is_safe(o.case.goal, o.case.lim)]
    well = [o for o in safe if well_inside(o.case.goal, o.case.lim, o.case.hull)]
    gaps = [float(np.linalg.norm(o.path.end - o.case.goal)) for o in safe if not o.path.reached]
    lines.append(
        f"  safe goals {len(safe)}: reached {sum(o.path.reached for o in safe)}"
        + (f", stalled {len(gaps)} (median {1e3 * np.median(gaps):.1f} mm short)" if gaps else "")
        + f"; well inside {len(well)}: reached {sum(o.path.reached for o in well)}"
    )
    for name in ("at_waypoints", "along_segments"):
        worst = Worst()
        for o in outcomes:
            worst.update(getattr(o, name))
        lines.append(
            f"  {name:<15} worst force slack {worst.force_slack:.6g} N "
            f"(load/limit {worst.force_ratio:.6f}), worst margin {worst.margin:.9f} m, "
            f"worst disc slack {worst.disc_slack:.3g} m"
        )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the acceptance property
# --------------------------------------------------------------------------------------------


def test_loads_at_is_predicted_forces(campaign: list[Outcome]) -> None:
    """The fast evaluators used by the checks agree with the library functions."""
    for o in campaign[:60]:
        pts = np.vstack([o.path.points, interpolated(o.path.points)])
        for feet, _ in constraint_sets(o.case.lim):
            expect = np.array([predicted_forces(c, feet, WEIGHT) for c in pts])
            np.testing.assert_allclose(loads_at(pts, feet, WEIGHT), expect, rtol=1e-9, atol=1e-9)
        expect_m = np.array([stability_margin(c, o.case.hull) for c in pts])
        np.testing.assert_allclose(margins_at(pts, o.case.hull), expect_m, atol=1e-12)


def test_random_starts_are_safe(campaign: list[Outcome]) -> None:
    """The generator's side of the bargain: every start satisfies every constraint."""
    for o in campaign:
        w = worst_at(o.case.start[None, :], o.case.lim, o.case.hull)
        assert w.ok, (o.case.kind, w)
    assert {o.case.kind for o in campaign} == {"inside", "edge", "outside", "probe"}
    assert sum(o.case.lim.standing_xy is not None for o in campaign) > CASES // 3
    assert sum(np.isinf(o.case.lim.limits).any() for o in campaign) > CASES // 3


def test_no_waypoint_breaks_a_force_limit_or_the_margin(campaign: list[Outcome]) -> None:
    print("\n" + _summary(campaign))
    bad = [
        (i, o.case.kind, o.at_waypoints) for i, o in enumerate(campaign) if not o.at_waypoints.ok
    ]
    assert not bad, bad[:5]


def test_no_point_along_a_segment_breaks_a_force_limit_or_the_margin(
    campaign: list[Outcome],
) -> None:
    bad = [
        (i, o.case.kind, o.along_segments)
        for i, o in enumerate(campaign)
        if not o.along_segments.ok
    ]
    assert not bad, f"{len(bad)} paths: {bad[:3]}"


# Found by the campaign (the third is its case 552; the first two came from an earlier draft
# of the generator): every waypoint is safe, but the straight segment between two of them
# passes over a reduced force limit where a lightly loaded foot unloads part-way and the load
# it carried moves to its neighbours: by 0.039 N on support foot 1 (waypoints 21-22, foot 2
# unloads), 0.017 N on the standing foot (waypoints 8-9), and 0.29 N (1 %) on support foot 0
# (waypoints 36-37, foot 1 unloads).
SEGMENT_COUNTEREXAMPLES = [
    dict(
        start=[-0.062151412905488895, 0.05022581265890108],
        goal=[0.30392493139420307, -0.3699729881831064],
        feet=[
            [0.09633641123572834, 0.279388038998281],
            [0.0930094076035256, 0.25442582093580746],
            [-0.19567171914073675, 0.28700275364870376],
            [0.0037004985122812695, -0.2767608412648499],
            [-0.21751223377194856, -0.32084544822613287],
        ],
        limits=[
            29.879237210236052,
            24.117874482172237,
            41.1972297987574,
            math.inf,
            60.84957035217771,
        ],
        centres=[
            [-0.07866358876427165, 0.18938803899828102],
            [0.0930094076035256, 0.11442582093580744],
            [-0.02067171914073676, 0.19700275364870376],
            [-0.006256808288828325, -0.23239940454344413],
            [0.0037004985122812695, -0.1367608412648499],
            [-0.04251223377194857, -0.23084544822613287],
        ],
        radii=[
            0.3532556326486287,
            0.2121787729608387,
            0.36140427460210733,
            0.30427733484759045,
            0.20742270166366417,
            0.38646182476819557,
        ],
        standing_xy=None,
        standing_limits=None,
    ),
    dict(
        start=[0.020258204563968332, 0.03254123134391734],
        goal=[-0.025687384747021466, -0.30570686914795214],
        feet=[
            [0.28600852849037184, 0.3100387854288611],
            [0.11992523226077903, 0.2961243410494841],
            [-0.046859975518464686, 0.34855216140455747],
            [0.07814757894856486, -0.3489830059917758],
            [-0.049060408864864596, -0.3160107580236261],
        ],
        limits=[
            11.88106161570116,
            48.19234745944802,
            60.31843074752519,
            22.553001956557583,
            41.050984710509525,
        ],
        centres=[
            [0.11100852849037185, 0.2200387854288611],
            [0.11992523226077903, 0.15612434104948408],
            [0.1281400244815353, 0.2585521614045575],
            [-0.070326200144685, -0.22486880642607823],
            [0.07814757894856486, -0.20898300599177577],
            [0.1259395911351354, -0.2260107580236261],
        ],
        radii=[
            0.34074348223566153,
            0.2508739571372578,
            0.3790925798215088,
            0.27633311345224604,
            0.3324780366239241,
            0.366654070697188,
        ],
        standing_xy=[[0.10467379985531498, -0.31486880642607823]],
        standing_limits=[11.7964565273342],
    ),
    dict(
        start=[-0.14298484534330108, 0.019807862759393294],
        goal=[0.628456652783178, -0.7882986763834321],
        feet=[
            [0.0981814795892191, 0.317345973876071],
            [-0.06809794172252832, 0.34404461938980824],
            [-0.20629005413280702, 0.30068576142313475],
            [-0.027086406674553892, -0.2920126875828019],
            [-0.24417928603506325, -0.304829752489139],
        ],
        limits=[31.439602175844655, math.inf, 31.187251374901848, math.inf, math.inf],
        centres=[
            [-0.07681852041078088, 0.227345973876071],
            [-0.06809794172252832, 0.20404461938980822],
            [-0.03129005413280703, 0.21068576142313475],
            [0.11699526930980758, -0.19038259466311905],
            [-0.027086406674553892, -0.1520126875828019],
            [-0.06917928603506326, -0.21482975248913902],
        ],
        radii=[
            0.4032649869889035,
            0.40944771150589543,
            0.38912406899574115,
            0.360149472540221,
            0.3078001670420538,
            0.30796933830003514,
        ],
        standing_xy=None,
        standing_limits=None,
    ),
]


def _pinned(d: dict) -> tuple[PosingLimits, np.ndarray, np.ndarray, np.ndarray]:
    def opt(v: list | None) -> np.ndarray | None:
        return None if v is None else np.array(v, dtype=float)

    lim = PosingLimits(
        feet_xy=np.array(d["feet"]),
        limits=np.array(d["limits"]),
        weight=WEIGHT,
        centres=np.array(d["centres"]),
        radii=np.array(d["radii"]),
        min_margin=MIN_MARGIN,
        limit_margin=LIMIT_MARGIN,
        standing_xy=opt(d["standing_xy"]),
        standing_limits=opt(d["standing_limits"]),
    )
    return lim, np.array(d["start"]), np.array(d["goal"]), convex_hull(lim.feet_xy)


@pytest.mark.parametrize("index", range(len(SEGMENT_COUNTEREXAMPLES)))
def test_pinned_cases_have_safe_waypoints(index: int) -> None:
    lim, start, goal, hull = _pinned(SEGMENT_COUNTEREXAMPLES[index])
    assert is_safe(start, lim)
    path = pose_path(start, goal, lim, STEP)
    assert worst_at(path.points, lim, hull).ok


@pytest.mark.parametrize("index", range(len(SEGMENT_COUNTEREXAMPLES)))
def test_pinned_cases_have_safe_segments(index: int) -> None:
    lim, start, goal, hull = _pinned(SEGMENT_COUNTEREXAMPLES[index])
    path = pose_path(start, goal, lim, STEP)
    dense = interpolated(path.points, 19)
    assert worst_at(dense, lim, hull).ok, worst_at(dense, lim, hull)


def test_margin_holds_along_segments(campaign: list[Outcome]) -> None:
    """The SP margin is concave in the CoM: safe waypoints make safe segments."""
    worst = min(o.along_segments.margin for o in campaign)
    assert worst >= MIN_MARGIN - TOL_M
    assert min(o.along_segments.disc_slack for o in campaign) >= -TOL_M


def test_no_step_longer_than_k(campaign: list[Outcome]) -> None:
    for o in campaign:
        pts = o.path.points
        np.testing.assert_array_equal(pts[0], o.case.start)
        if len(pts) > 1:
            assert np.linalg.norm(np.diff(pts, axis=0), axis=1).max() <= STEP * (1 + 1e-12)


def test_paths_end_as_they_say(campaign: list[Outcome]) -> None:
    for o in campaign:
        p = o.path
        assert p.reason in {"reached", "stalled"}, p.reason
        assert p.reached == (p.reason == "reached")
        if p.reached:
            assert np.linalg.norm(p.end - o.case.goal) <= 1e-3
        assert is_safe(p.end, o.case.lim)


def test_goals_outside_the_sp_stall_short_of_them(campaign: list[Outcome]) -> None:
    outside = [o for o in campaign if stability_margin(o.case.goal, o.case.hull) < 0.0]
    assert len(outside) > 200
    for o in outside:
        assert o.path.reason == "stalled"
        assert is_safe(o.path.end, o.case.lim)
        assert stability_margin(o.path.end, o.case.hull) >= MIN_MARGIN - TOL_M
        start_gap = np.linalg.norm(o.case.goal - o.case.start)
        assert np.linalg.norm(o.case.goal - o.path.end) <= start_gap + 1e-12


# --------------------------------------------------------------------------------------------
# reaching the goal, standing feet, step length, determinism
# --------------------------------------------------------------------------------------------


def well_inside(g: np.ndarray, lim: PosingLimits, hull: np.ndarray, clear: float = 0.01) -> bool:
    """Whether `g` lies beyond every repulsion's reach by `clear` (see PosingGains)."""
    gains = PosingGains()
    if stability_margin(g, hull) < lim.min_margin + gains.polygon_range + clear:
        return False
    for feet, eff in constraint_sets(lim):
        f = predicted_forces(g, feet, lim.weight)
        grads = force_gradients(g, feet, lim.weight)
        for i in np.flatnonzero(np.isfinite(eff)):
            if f[i] > (gains.foottip_onset - 0.05) * eff[i]:
                return False
            norm = float(np.linalg.norm(grads[i]))
            if norm > 1e-12 and (eff[i] - f[i]) / norm < gains.force_range + clear:
                return False
    gap = lim.radii - np.linalg.norm(lim.centres - g, axis=1)
    return bool(gap.min() >= clear)


def test_a_goal_well_inside_the_safe_region_is_reached() -> None:
    rng = np.random.default_rng(11)
    done = 0
    while done < 60:
        case = posing_case(rng)
        lo, hi = case.hull.min(axis=0), case.hull.max(axis=0)
        cands = rng.uniform(lo, hi, (400, 2))
        cands = cands[edge_margins(cands, case.hull) >= MIN_MARGIN + PosingGains().polygon_range]
        for feet, eff in constraint_sets(case.lim):
            light = loads_at(cands, feet, WEIGHT) <= (PosingGains().foottip_onset - 0.05) * eff
            cands = cands[light.all(axis=1)]
        goal = next((g for g in cands if well_inside(g, case.lim, case.hull)), None)
        if goal is None:
            continue
        done += 1
        path = pose_path(case.start, goal, case.lim, STEP)
        assert path.reason == "reached", (case.start, goal, path.end)
        assert np.linalg.norm(path.end - goal) <= 1e-3
        assert worst_at(path.points, case.lim, case.hull).ok


def _nominal() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nominal stance (feet 16 cm out from the shoulders) and its workspace discs."""
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    feet = SHOULDERS + np.column_stack([np.zeros(6), side * 0.16])
    centres, _ = workspace_circles(feet, SHOULDERS, np.zeros(6))
    return feet, centres, np.hypot(centres[:, 0], centres[:, 1]) + 0.15


def test_a_goal_at_the_centroid_of_a_nominal_stance_is_reached() -> None:
    feet, centres, radii = _nominal()
    support = np.delete(feet, 0, axis=0)  # FL swings
    lim = PosingLimits(support, np.full(5, np.inf), WEIGHT, centres, radii, 0.03, 0.1)
    goal = polygon_centroid(convex_hull(support))
    path = pose_path(np.zeros(2), goal, lim, STEP)
    assert path.reason == "reached"
    assert len(path.points) >= np.linalg.norm(goal) / STEP


def test_a_goal_outside_ends_on_a_safe_point_short_of_it() -> None:
    feet, centres, radii = _nominal()
    support = np.delete(feet, 0, axis=0)
    hull = convex_hull(support)
    lim = PosingLimits(support, np.full(5, np.inf), WEIGHT, centres, radii, 0.03, 0.1)
    goal = np.array([0.6, 0.4])
    path = pose_path(np.zeros(2), goal, lim, STEP)
    assert path.reason == "stalled"
    assert not path.reached
    assert is_safe(path.end, lim)
    assert MIN_MARGIN - TOL_M <= stability_margin(path.end, hull) < MIN_MARGIN + 0.01
    assert np.linalg.norm(goal - path.end) < np.linalg.norm(goal)


def test_standing_feet_limits_are_respected() -> None:
    """The swing leg still stands: its load (with all six feet down) keeps under its limit."""
    feet, centres, radii = _nominal()
    support = np.delete(feet, 0, axis=0)  # FL is about to swing but still stands
    hull = convex_hull(support)
    start = polygon_centroid(hull)
    load_fl = predicted_forces(start, feet, WEIGHT)[0]
    standing_limit = 1.05 * load_fl / (1.0 - LIMIT_MARGIN)
    goal = start + np.array([0.04, 0.04])  # towards FL, inside the SP
    assert stability_margin(goal, hull) > 0.065
    free = PosingLimits(support, np.full(5, np.inf), WEIGHT, centres, radii, 0.03, 0.1)
    held = PosingLimits(
        support,
        np.full(5, np.inf),
        WEIGHT,
        centres,
        radii,
        0.03,
        0.1,
        standing_xy=feet[:1],
        standing_limits=np.array([standing_limit]),
    )
    assert pose_path(start, goal, free, STEP).reason == "reached"
    path = pose_path(start, goal, held, STEP)
    assert path.reason == "stalled"
    eff = standing_limit * (1.0 - LIMIT_MARGIN)
    everywhere = np.vstack([path.points, interpolated(path.points)])
    fl = np.array([predicted_forces(c, feet, WEIGHT)[0] for c in everywhere])
    assert fl.max() <= eff + TOL_N
    assert fl.max() > load_fl  # it did load FL, up to near its limit
    assert worst_at(path.points, held, hull).ok


def test_support_limits_stop_the_path_at_the_limit() -> None:
    """A tested foothold under a support foot: posing towards it stops before its limit."""
    feet, centres, radii = _nominal()
    support = np.delete(feet, 0, axis=0)
    hull = convex_hull(support)
    start = polygon_centroid(hull)
    loads = predicted_forces(start, support, WEIGHT)
    limits = np.full(5, np.inf)
    limits[2] = 1.3 * loads[2] / (1.0 - LIMIT_MARGIN)  # FR, index 3 of the six
    lim = PosingLimits(support, limits, WEIGHT, centres, radii, 0.03, 0.1)
    goal = support[2] * 0.5  # towards FR
    path = pose_path(start, goal, lim, STEP)
    assert path.reason == "stalled"
    fr = np.array([predicted_forces(c, support, WEIGHT)[2] for c in path.points])
    assert fr.max() <= limits[2] * (1.0 - LIMIT_MARGIN) + TOL_N
    assert fr[-1] > 0.9 * limits[2] * (1.0 - LIMIT_MARGIN)


@pytest.mark.parametrize("step", [0.001, 0.002, 0.01, 0.03])
def test_no_step_longer_than_any_k(step: float) -> None:
    rng = np.random.default_rng(int(step * 1e4))
    for _ in range(15):
        case = posing_case(rng)
        path = pose_path(case.start, case.goal, case.lim, step)
        if len(path.points) > 1:
            assert np.linalg.norm(np.diff(path.points, axis=0), axis=1).max() <= step * (1 + 1e-12)
        assert worst_at(path.points, case.lim, case.hull).ok


def test_paths_are_deterministic() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        case = posing_case(rng)
        a = pose_path(case.start, case.goal, case.lim, STEP)
        b = pose_path(case.start.copy(), case.goal.copy(), case.lim, STEP)
        assert a.reason == b.reason
        np.testing.assert_array_equal(a.points, b.points)


def test_the_generator_is_deterministic() -> None:
    a = posing_case(np.random.default_rng(3))
    b = posing_case(np.random.default_rng(3))
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.lim.limits, b.lim.limits)
