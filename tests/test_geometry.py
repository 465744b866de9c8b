"""Tests for bt_probe.walk.geometry: hulls, stability margin, allowable region, favourable point.

The favourable point is checked three ways: against an independent convex solver (cvxpy with
Clarabel, polished by scipy's SLSQP) on 2,000 random hexapod stances, against shapely's
polygonal approximation of the allowable region (hypothesis), and by unit cases.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiPoint, Point, Polygon

from bt_probe.walk.geometry import (
    allowable_region_polygon,
    convex_hull,
    favourable_point,
    in_allowable_region,
    polygon_centroid,
    stability_margin,
    support_polygon,
    workspace_circles,
)

# --------------------------------------------------------------------------------------------
# random hexapod stances (also used by bench/bench_geometry.py)
# --------------------------------------------------------------------------------------------

#: Shoulder (coxa) positions of the paper's hexapod, legs FL, ML, BL, FR, MR, BR.
SHOULDERS = np.array(
    [[0.175, 0.09], [0.0, 0.14], [-0.175, 0.09], [0.175, -0.09], [0.0, -0.14], [-0.175, -0.09]]
)
#: Which legs to pick as the swing leg, and how often (front legs probe).
SWING_WEIGHTS = np.array([0.3, 0.1, 0.1, 0.3, 0.1, 0.1])


@dataclass
class Case:
    """One favourable-point problem from a random hexapod stance."""

    support: np.ndarray  # (5, 2) support feet (the swing leg left out)
    centres: np.ndarray  # (6, 2) workspace circle centres c_i = f_i - b_i
    radii: np.ndarray  # (6,)
    target: np.ndarray  # (2,)
    kind: str  # which kind of target


def hexapod_case(rng: np.random.Generator) -> Case:
    """A random hexapod stance, swing leg, workspace discs and target.

    Feet 0.25-0.35 m out from the body's centre line, +/-0.2 m fore-aft of their shoulders;
    one leg (mostly a front one) swings and is left out of the support polygon. Workspace discs
    around ``c_i = f_i - b_i`` for all six legs (the swing leg's around its current foothold
    or the probe point), radius 0.15-0.35 m: the current reach |c_i| plus 0-0.2 m ("roomy",
    70 %) or plus -0.1..0.1 m ("tight", often an empty AR). Targets: the probe point (the
    swing foot moved 0.1-0.3 m ahead), the SP centroid, random points near the body, far
    points, and points just outside the SP edge nearest to the body.
    """
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    feet = SHOULDERS.copy()
    feet[:, 0] += rng.uniform(-0.2, 0.2, 6)
    feet[:, 1] = side * rng.uniform(0.25, 0.35, 6)
    swing = int(rng.choice(6, p=SWING_WEIGHTS))
    probe = feet[swing] + np.array([rng.uniform(0.1, 0.3), rng.uniform(-0.05, 0.05)])
    discs_feet = feet.copy()
    if rng.random() < 0.5:
        discs_feet[swing] = probe
    centres, _ = workspace_circles(discs_feet, SHOULDERS, np.zeros(6))
    reach = np.hypot(centres[:, 0], centres[:, 1])
    slack = rng.uniform(0.0, 0.2, 6) if rng.random() < 0.7 else rng.uniform(-0.1, 0.1, 6)
    radii = np.clip(reach + slack, 0.15, 0.35)
    support = np.delete(feet, swing, axis=0)
    kind = str(
        rng.choice(["probe", "centroid", "near", "far", "edge"], p=[0.35, 0.15, 0.25, 0.13, 0.12])
    )
    if kind == "probe":
        target = probe
    elif kind == "centroid":
        target = polygon_centroid(convex_hull(support))
    elif kind == "near":
        target = rng.uniform(-0.1, 0.1, 2)
    elif kind == "far":
        ang = rng.uniform(0.0, 2.0 * math.pi)
        target = rng.uniform(1.0, 5.0) * np.array([math.cos(ang), math.sin(ang)])
    else:
        a, b = half_planes(support)
        j = int(np.argmin(b))  # the edge line nearest to the body origin
        along = np.array([-a[j, 1], a[j, 0]])
        target = a[j] * (b[j] + rng.uniform(0.02, 0.3)) + along * rng.uniform(-0.05, 0.05)
    return Case(support, centres, radii, target, kind)


def hexapod_cases(n: int, seed: int = 20240) -> list[Case]:
    """``n`` cases from :func:`hexapod_case` with a seeded generator."""
    rng = np.random.default_rng(seed)
    return [hexapod_case(rng) for _ in range(n)]


def half_planes(support: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with A p <= b inside the hull of ``support`` (k >= 3), from shapely's hull."""
    ring = np.asarray(MultiPoint(support).convex_hull.exterior.coords)[:-1]
    if shapely.Polygon(ring).exterior.is_ccw is False:
        ring = ring[::-1]
    e = np.roll(ring, -1, axis=0) - ring
    a = np.stack((e[:, 1], -e[:, 0]), axis=1)
    a /= np.linalg.norm(a, axis=1)[:, None]
    return a, np.einsum("ij,ij->i", a, ring)


class ConvexReference:
    """The favourable-point problem as a parametrised cvxpy program (DPP, compiled once).

    minimise ||p - target||^2  s.t.  A p <= b (hull half-planes),  ||p - c_i|| <= r_i.
    Solved with Clarabel at tight tolerances (SLSQP where Clarabel reports an inaccurate
    answer), then polished on its near-tight constraints by :func:`kkt_polish`: interior-point
    answers are accurate in the objective, less so along a flat constraint boundary.
    """

    def __init__(self, max_edges: int, n_discs: int) -> None:
        import cvxpy as cp

        self.cp = cp
        self.k, self.m = max_edges, n_discs
        self.p = cp.Variable(2)
        self.t = cp.Parameter(2)
        self.a = cp.Parameter((max_edges, 2))
        self.b = cp.Parameter(max_edges)
        self.c = cp.Parameter((n_discs, 2))
        self.r = cp.Parameter(n_discs, nonneg=True)
        cons = [self.a @ self.p <= self.b]
        cons += [cp.norm(self.p - self.c[i]) <= self.r[i] for i in range(n_discs)]
        self.problem = cp.Problem(cp.Minimize(cp.sum_squares(self.p - self.t)), cons)
        assert self.problem.is_dcp(dpp=True)
        self.fallbacks = 0
        self.options = {
            "tol_gap_abs": 1e-11,
            "tol_gap_rel": 1e-11,
            "tol_feas": 1e-11,
            "tol_infeas_abs": 1e-11,
            "tol_infeas_rel": 1e-11,
            "max_iter": 200,
        }

    def set(self, case: Case) -> tuple[np.ndarray, np.ndarray]:
        """Load a case into the parameters; returns its (A, b)."""
        a, b = half_planes(case.support)
        pad_a = np.zeros((self.k, 2))
        pad_b = np.ones(self.k)
        pad_a[: len(a)], pad_b[: len(b)] = a, b
        self.a.value, self.b.value = pad_a, pad_b
        self.c.value, self.r.value, self.t.value = case.centres, case.radii, case.target
        return a, b

    def solve_cvxpy(self) -> tuple[str, np.ndarray | None]:
        """Solve the loaded problem with Clarabel; returns (status, point or None)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                self.problem.solve(solver="CLARABEL", **self.options)
            except self.cp.error.SolverError:
                return "solver_error", None
        status = self.problem.status
        return status, None if self.p.value is None else np.array(self.p.value)

    def solve(self, case: Case) -> tuple[str, np.ndarray | None, np.ndarray | None]:
        """Reference answer as (status, polished point, raw solver point).

        status is "optimal", "infeasible" or "unsure" (no feasible point to 1e-9 m). Clarabel
        answers first; if it reports anything but optimal / infeasible, SLSQP from its answer
        (or from the target) stands in ("fallback" in the counts). The point is then polished
        by :func:`kkt_polish`.
        """
        a, b = self.set(case)
        status, p = self.solve_cvxpy()
        if status == "infeasible":
            return "infeasible", None, None
        if status != "optimal":
            self.fallbacks += 1
            start = p if p is not None else case.target
            p = slsqp(case.target, a, b, case.centres, case.radii, start)
        if p is None or violation(p, a, b, case.centres, case.radii) > 1e-9:
            return "unsure", p, p
        q = kkt_polish(p, case, a, b)
        if q is not None and _dist(q, p) <= 1e-5:
            return "optimal", q, p
        return "optimal", p, p


def _dist(p: np.ndarray, q: np.ndarray) -> float:
    return float(np.hypot(*(p - q)))


def violation(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray) -> float:
    """Largest constraint violation (m) of p: half-planes and discs."""
    hp = float((a @ p - b).max()) if len(a) else -math.inf
    dc = float((np.hypot(*(p - c).T) - r).max()) if len(r) else -math.inf
    return max(hp, dc, 0.0)


def slsqp(
    target: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    r: np.ndarray,
    start: np.ndarray,
) -> np.ndarray | None:
    """Nearest point by scipy's SLSQP from ``start``; None if it does not converge feasibly."""
    from scipy.optimize import minimize

    def cons(p: np.ndarray) -> np.ndarray:
        return np.concatenate((b - a @ p, r**2 - ((p - c) ** 2).sum(axis=1)))

    def cons_jac(p: np.ndarray) -> np.ndarray:
        return np.vstack((-a, -2.0 * (p - c)))

    res = minimize(
        lambda p: float(((p - target) ** 2).sum()),
        start,
        jac=lambda p: 2.0 * (p - target),
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
        method="SLSQP",
        options={"ftol": 1e-16, "maxiter": 200},
    )
    # Started at the optimum, SLSQP often ends with "positive directional derivative for
    # linesearch" (status 8) on a point as good as a converged one.
    if not (res.success or res.status == 8) or violation(res.x, a, b, c, r) > 1e-10:
        return None
    return np.asarray(res.x)


def _newton_kkt(
    p0: np.ndarray, target: np.ndarray, cons: Sequence[tuple[str, np.ndarray, float]]
) -> np.ndarray | None:
    """Newton's method on the KKT system of min 1/2 |p - t|^2 s.t. g_j(p) = 0 for ``cons``.

    ``cons`` holds ("disc", c, r) for g = |p - c|^2 - r^2 and ("edge", a, b) for g = a.p - b.
    Returns the point if Newton converges with multipliers >= 0 (a KKT point of the problem
    restricted to these constraints), else None.
    """
    n = len(cons)
    p = p0.astype(float).copy()

    def grads(p: np.ndarray) -> np.ndarray:
        return np.array([2.0 * (p - c) if kind == "disc" else c for kind, c, _ in cons])

    def residual(p: np.ndarray, lam: np.ndarray) -> np.ndarray:
        g = [((p - c) ** 2).sum() - r**2 if kind == "disc" else c @ p - r for kind, c, r in cons]
        return np.concatenate((p - target + grads(p).T @ lam, g))

    lam = np.linalg.lstsq(grads(p).T, target - p, rcond=None)[0]
    for _ in range(30):
        jac = grads(p)
        disc_lam = sum(mu for mu, (kind, _, _) in zip(lam, cons, strict=True) if kind == "disc")
        hess = np.eye(2) * (1.0 + 2.0 * disc_lam)
        kkt = np.block([[hess, jac.T], [jac, np.zeros((n, n))]])
        try:
            step = np.linalg.solve(kkt, -residual(p, lam))
        except np.linalg.LinAlgError:
            return None
        p, lam = p + step[:2], lam + step[2:]
        if np.abs(step).max() <= 1e-15 * (1.0 + np.abs(lam).max()):
            break
    if not np.all(np.isfinite(p)) or np.abs(residual(p, lam)).max() > 1e-12:
        return None  # Newton did not converge
    if (lam < -1e-12).any():
        return None  # not a KKT point: some constraint pulls the wrong way
    return p


def kkt_polish(p0: np.ndarray, case: Case, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Refine a solver's answer on the constraints nearly tight there (slack < 1e-6 m).

    Interior-point answers are accurate in the objective but can drift ~1e-6 m along a flat
    constraint boundary (far targets). For each set of one or two near-tight constraints this
    solves the KKT equations exactly (:func:`_newton_kkt`) and keeps the nearest result that
    is feasible to 1e-12 m. Plain Newton on the solver's active set: it shares no code or
    case analysis with favourable_point. None if no subset gives a feasible KKT point.
    """
    near: list[tuple[str, np.ndarray, float]] = []
    for c, r in zip(case.centres, case.radii, strict=True):
        if abs(_dist(p0, c) - r) <= 1e-6:
            near.append(("disc", c, float(r)))
    for aj, bj in zip(a, b, strict=True):
        if abs(aj @ p0 - bj) <= 1e-6:
            near.append(("edge", aj, float(bj)))
    best = None
    for size in (1, 2):
        for subset in itertools.combinations(near, size):
            q = _newton_kkt(p0, case.target, subset)
            if q is None or violation(q, a, b, case.centres, case.radii) > 1e-12:
                continue
            if best is None or _dist(q, case.target) < _dist(best, case.target):
                best = q
    return best


def classify(p: np.ndarray, case: Case, a: np.ndarray, b: np.ndarray, tol: float = 1e-7) -> str:
    """Which constraints are tight at p: 'inside', 'disc', 'edge', 'disc-disc', ..."""
    discs = int((np.hypot(*(p - case.centres).T) >= case.radii - tol).sum())
    edges = int((a @ p >= b - tol).sum())
    if discs == 0 and edges == 0:
        return "inside"
    if edges == 0:
        return "disc" if discs == 1 else "disc-disc"
    if discs == 0:
        return "edge" if edges == 1 else "vertex"
    return "disc-edge"


# --------------------------------------------------------------------------------------------
# favourable point against cvxpy on random hexapod stances
# --------------------------------------------------------------------------------------------

N_HEXAPOD = 2000


def test_favourable_point_matches_convex_solver() -> None:
    ref = ConvexReference(max_edges=5, n_discs=6)
    counts: Counter[str] = Counter()
    worst: Counter[str] = Counter()  # largest |fp - reference| (m) per kind of answer
    for case in hexapod_cases(N_HEXAPOD):
        got = favourable_point(case.target, case.support, case.centres, case.radii)
        status, want, raw = ref.solve(case)
        if status == "infeasible":
            counts["empty"] += 1
            assert got is None, f"AR empty per the solver, got {got}"
            continue
        if status == "unsure":
            counts["unsure"] += 1
            continue
        assert got is not None, f"solver found {want}, favourable_point None"
        assert want is not None and raw is not None
        err = _dist(got, want)
        assert err <= 1e-6, f"{got} vs solver {want} ({err:.3g} m), {case}"
        a, b = half_planes(case.support)
        # Feasible to 1e-9 m, and never farther than the solver's (polished) point.
        assert violation(got, a, b, case.centres, case.radii) <= 1e-9
        assert _dist(got, case.target) <= _dist(want, case.target) + 1e-9
        if in_allowable_region(case.target, case.support, case.centres, case.radii, tol=0.0):
            kind = "inside"
            assert np.array_equal(got, case.target)
            assert got is not case.target
        else:
            kind = classify(want, case, a, b)
            worst["boundary, raw solver"] = max(worst["boundary, raw solver"], _dist(got, raw))
        counts[kind] += 1
        worst[kind] = max(worst[kind], err)
    print(f"\nhexapod cases: {dict(counts)}; solver fallbacks to SLSQP: {ref.fallbacks}")
    print("max |fp - reference| (m):", {k: f"{v:.2g}" for k, v in sorted(worst.items())})
    assert sum(counts.values()) == N_HEXAPOD
    assert counts["unsure"] <= N_HEXAPOD // 100
    for kind, least in {
        "empty": 100,
        "inside": 100,
        "disc": 100,
        "edge": 20,
        "disc-disc": 100,
        "disc-edge": 20,
    }.items():
        assert counts[kind] >= least, f"only {counts[kind]} '{kind}' cases: {dict(counts)}"


# --------------------------------------------------------------------------------------------
# hypothesis strategies
# --------------------------------------------------------------------------------------------

#: Coordinates at nanometre resolution (no robot measures finer); this keeps hypothesis away
#: from denormal coordinates, whose products underflow in any orientation test.
FLOAT = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False).map(lambda x: round(x, 9))
GRID = st.integers(-4, 4).map(lambda i: i / 4.0)  # exact duplicates and collinear points
COORD = st.one_of(FLOAT, GRID)


def point_arrays(min_size: int, max_size: int, coord: st.SearchStrategy[float] = COORD):
    """(n, 2) float arrays of points."""
    return st.lists(st.tuples(coord, coord), min_size=min_size, max_size=max_size).map(
        lambda pts: np.array(pts, dtype=float).reshape(-1, 2)
    )


def shapely_hull(points: np.ndarray):
    """shapely's own hull of the points: Polygon, LineString or Point."""
    return MultiPoint([tuple(p) for p in points]).convex_hull


def signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())


@st.composite
def feet_and_exclude(draw):
    feet = draw(point_arrays(1, 8))
    exclude = draw(st.sets(st.integers(0, len(feet) - 1), max_size=max(0, len(feet) - 1)))
    return feet, sorted(exclude)


@st.composite
def proper_polygons(draw):
    """CCW hulls with area >= 0.01 and no vertex angle sliver, from random points."""
    pts = draw(point_arrays(3, 8, FLOAT))
    hull = convex_hull(pts)
    area = signed_area(hull) if len(hull) >= 3 else 0.0
    assume(area >= 0.01)
    return hull


# --------------------------------------------------------------------------------------------
# hulls and support polygons
# --------------------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(feet_and_exclude())
def test_support_polygon_convex_ccw_and_tight(data) -> None:
    feet, exclude = data
    poly = support_polygon(feet, exclude)
    support = np.delete(feet, exclude, axis=0)
    k = len(poly)
    # Every vertex is a support foot: no excluded foot sneaks in.
    for v in poly:
        assert (np.all(support == v, axis=1)).any()
    # Every support foot is inside the polygon or on it (on a degenerate one: the margin is
    # minus the distance to it).
    for f in support:
        assert stability_margin(f, poly) >= -1e-12
    ref = shapely_hull(support)
    if k >= 3:
        e = np.roll(poly, -1, axis=0) - poly
        turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        assert (turn > 0.0).all(), "not strictly convex and CCW"
        assert signed_area(poly) > 0.0
        assert math.isclose(signed_area(poly), ref.area, rel_tol=1e-9, abs_tol=1e-15)
        # Nothing spurious: every vertex is extreme, outside the hull of the other feet.
        for i, v in enumerate(poly):
            others = support[~np.all(support == v, axis=1)]
            assert stability_margin(v, others) < 0.0, f"vertex {i} is not extreme"
    elif k == 2:
        # The two extreme points of a (numerically) collinear set: its diameter.
        diameter = np.hypot(*(support[:, None, :] - support[None, :, :]).transpose(2, 0, 1)).max()
        assert math.isclose(np.hypot(*(poly[1] - poly[0])), diameter, rel_tol=1e-12)
        assert ref.area <= 1e-12
    else:
        assert k == 1 and (support == poly[0]).all()


def test_convex_hull_degenerate_and_ordering() -> None:
    assert convex_hull(np.empty((0, 2))).shape == (0, 2)
    np.testing.assert_array_equal(convex_hull(np.array([[1.0, 2.0]] * 3)), [[1.0, 2.0]])
    line = np.array([[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [0.5, 0.5]])
    np.testing.assert_array_equal(convex_hull(line), [[0.0, 0.0], [2.0, 2.0]])
    square = np.array([[1.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5]])
    np.testing.assert_array_equal(convex_hull(square), [[0, 0], [1, 0], [1, 1], [0, 1]])
    # z is ignored
    np.testing.assert_array_equal(convex_hull(np.c_[square, np.ones(6)]), convex_hull(square))


def test_support_polygon_excludes_swing_leg() -> None:
    feet = np.array([[1.0, 1.0], [0.0, 1.0], [-1.0, 1.0], [1.0, -1.0], [0.0, -1.0], [-1, -1.0]])
    np.testing.assert_array_equal(
        support_polygon(feet, exclude=[0]), [[-1, -1], [1, -1], [0, 1], [-1, 1]]
    )
    with pytest.raises(ValueError, match="exclude"):
        support_polygon(feet, exclude=[6])


def test_bad_input_is_rejected() -> None:
    c, r = np.array([[0.5, 0.5]]), np.array([0.3])
    with pytest.raises(ValueError, match="finite"):
        favourable_point(np.array([np.nan, 0.0]), SQUARE, c, r)
    with pytest.raises(ValueError, match="finite"):
        convex_hull(np.array([[0.0, 0.0], [np.inf, 1.0], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="non-negative"):
        favourable_point(np.array([0.0, 0.0]), SQUARE, c, np.array([-0.1]))
    with pytest.raises(ValueError, match="entries"):
        in_allowable_region(np.array([0.0, 0.0]), SQUARE, c, np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="shape"):
        stability_margin(np.array([0.0, 0.0]), np.array([0.0, 1.0, 2.0]))


def test_polygon_centroid() -> None:
    tri = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    np.testing.assert_allclose(polygon_centroid(tri), [1.0, 1.0])
    # Area centroid, not vertex mean: a square with an extra vertex on one edge.
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    np.testing.assert_allclose(polygon_centroid(sq), [1.0, 1.0])
    np.testing.assert_allclose(polygon_centroid(sq[::-1]), [1.0, 1.0])  # clockwise too
    np.testing.assert_allclose(polygon_centroid(np.array([[0.0, 0.0], [2.0, 4.0]])), [1.0, 2.0])
    np.testing.assert_allclose(polygon_centroid(np.array([[0.0, 0.0], [1, 1], [2, 2]])), [1, 1])
    with pytest.raises(ValueError):
        polygon_centroid(np.empty((0, 2)))


@settings(max_examples=100, deadline=None)
@given(proper_polygons())
def test_polygon_centroid_matches_shapely(poly: np.ndarray) -> None:
    c = Polygon(poly).centroid
    np.testing.assert_allclose(polygon_centroid(poly), [c.x, c.y], atol=1e-12)


# --------------------------------------------------------------------------------------------
# stability margin
# --------------------------------------------------------------------------------------------


def edge_distance(p: np.ndarray, poly: np.ndarray) -> float:
    """Distance from p to the nearest edge segment of a closed polygon (numpy, independent)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    s = np.clip(((p - a) * e).sum(axis=1) / (e * e).sum(axis=1), 0.0, 1.0)
    return float(np.hypot(*(a + s[:, None] * e - p).T).min())


@settings(max_examples=300, deadline=None)
@given(proper_polygons(), st.tuples(FLOAT, FLOAT), st.floats(0.0, 2 * math.pi), FLOAT, FLOAT)
def test_stability_margin_properties(poly, com, angle, dx, dy) -> None:
    p = np.array(com)
    margin = stability_margin(p, poly)
    shp = Polygon(poly)
    dist = edge_distance(p, poly)
    if shp.contains(Point(p)) and dist > 1e-12:
        assert margin > 0.0
        assert math.isclose(margin, dist, abs_tol=1e-12), "interior: distance to nearest edge"
    elif not shp.intersects(Point(p)):
        assert margin < 0.0
        assert math.isclose(-margin, shp.distance(Point(p)), abs_tol=1e-12)
    # Zero on the edges.
    for s in (0.0, 0.3, 1.0):
        on_edge = poly[0] + s * (poly[1] - poly[0])
        assert abs(stability_margin(on_edge, poly)) <= 1e-12
    # Invariant under rotation and translation of the whole picture.
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    shift = np.array([dx, dy])
    moved = stability_margin(rot @ p + shift, poly @ rot.T + shift)
    assert math.isclose(moved, margin, abs_tol=1e-12)
    # Order of the support points does not matter.
    assert stability_margin(p, poly[::-1]) == pytest.approx(margin, abs=1e-15)


def test_stability_margin_matches_shapely_random() -> None:
    rng = np.random.default_rng(7)
    for n in [1, 2, 3, 4, 5, 6] * 300:
        pts = rng.uniform(-1.0, 1.0, (n, 2))
        if rng.random() < 0.1:  # collinear supports
            pts = np.outer(rng.uniform(-1, 1, n), rng.normal(size=2)) + rng.normal(size=2)
        com = rng.uniform(-1.5, 1.5, 2)
        hull = shapely_hull(pts)
        pt = Point(com)
        if hull.geom_type == "Polygon":
            want = hull.exterior.distance(pt) * (1.0 if hull.contains(pt) else -1.0)
        else:
            want = -hull.distance(pt)
        assert stability_margin(com, pts) == pytest.approx(want, abs=1e-12)


def test_stability_margin_degenerate() -> None:
    seg = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert stability_margin(np.array([1.0, 0.0]), seg) == 0.0
    assert stability_margin(np.array([1.0, 0.5]), seg) == pytest.approx(-0.5)
    assert stability_margin(np.array([3.0, 0.0]), seg) == pytest.approx(-1.0)
    assert stability_margin(np.array([0.0, 1.0]), seg[:1]) == pytest.approx(-1.0)
    assert stability_margin(np.array([0.0, 1.0]), np.empty((0, 2))) == -math.inf


# --------------------------------------------------------------------------------------------
# workspace circles and in_allowable_region
# --------------------------------------------------------------------------------------------


def test_workspace_circles_meaning() -> None:
    feet = np.array([[0.3, 0.4, -0.1], [0.0, -0.5, -0.1]])
    shoulders = np.array([[0.175, 0.09, 0.0], [0.0, -0.14, 0.0]])
    centres, radii = workspace_circles(feet, shoulders, np.array([0.3, 0.35]))
    np.testing.assert_allclose(centres, [[0.125, 0.31], [0.0, -0.36]])
    np.testing.assert_array_equal(radii, [0.3, 0.35])
    # A body origin p in disc i keeps foot i within reach of its shoulder p + b_i.
    rng = np.random.default_rng(3)
    for p in rng.uniform(-0.5, 0.5, (200, 2)):
        in_disc = np.hypot(*(p - centres).T) <= radii
        reach = np.hypot(*(feet[:, :2] - (p + shoulders[:, :2])).T)
        np.testing.assert_array_equal(in_disc, reach <= radii)
    _, r = workspace_circles(feet, shoulders, 0.2)
    np.testing.assert_array_equal(r, [0.2, 0.2])
    with pytest.raises(ValueError):
        workspace_circles(feet, shoulders, np.array([0.3, -0.1]))
    with pytest.raises(ValueError):
        workspace_circles(feet, shoulders[:1], np.array([0.3, 0.3]))


def test_in_allowable_region() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    c, r = np.array([[1.0, 0.5]]), np.array([0.5])
    assert in_allowable_region(np.array([0.75, 0.5]), square, c, r)
    assert not in_allowable_region(np.array([0.25, 0.5]), square, c, r)  # outside the disc
    assert not in_allowable_region(np.array([1.25, 0.5]), square, c, r)  # outside the SP
    assert in_allowable_region(np.array([0.5, 0.5]), square, c, r)  # on the circle
    assert in_allowable_region(np.array([0.5 - 1e-10, 0.5]), square, c, r)
    assert not in_allowable_region(np.array([0.5 - 1e-8, 0.5]), square, c, r)
    assert in_allowable_region(np.array([0.5 - 1e-8, 0.5]), square, c, r, tol=1e-7)
    assert in_allowable_region(np.array([0.2, 0.2]), square, np.empty((0, 2)), np.empty(0))
    assert not in_allowable_region(np.array([0.2, 0.2]), np.empty((0, 2)), c, r)
    seg, c2, r2 = square[:2], np.array([[0.5, 0.0]]), np.array([0.3])
    assert in_allowable_region(np.array([0.7, 0.0]), seg, c2, r2)
    assert not in_allowable_region(np.array([0.7, 1e-6]), seg, c2, r2)
    assert not in_allowable_region(np.array([0.9, 0.0]), seg, c2, r2)


# --------------------------------------------------------------------------------------------
# favourable point: unit cases
# --------------------------------------------------------------------------------------------

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
LENS = (np.array([[0.5, 0.5], [1.5, 0.5]]), np.array([0.6, 0.6]))  # lens 0.9 <= x <= 1.1


@pytest.mark.parametrize(
    ("target", "want"),
    [
        ((0.95, 0.5), (0.95, 0.5)),  # inside: unchanged
        ((3.0, 0.5), (1.0, 0.5)),  # on the SP edge x = 1
        ((0.0, 0.5), (0.9, 0.5)),  # on a circle
        ((0.5, 3.0), (1.0, 0.5 + math.sqrt(0.36 - 0.25))),  # disc-edge corner
        ((0.95, 3.0), (1.0, 0.5 + math.sqrt(0.36 - 0.25))),  # the edge projection is outside
    ],
)
def test_favourable_point_square_lens(target, want) -> None:
    got = favourable_point(np.array(target), SQUARE, *LENS)
    assert got is not None
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_favourable_point_inside_returns_copy() -> None:
    t = np.array([0.95, 0.5])
    got = favourable_point(t, SQUARE, *LENS)
    assert got is not None and got is not t
    np.testing.assert_array_equal(got, t)


def test_favourable_point_disc_disc_corner() -> None:
    big = np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]])
    c, r = np.array([[-0.5, 0.0], [0.5, 0.0]]), np.array([1.0, 1.0])
    got = favourable_point(np.array([0.0, 5.0]), big, c, r)
    assert got is not None
    np.testing.assert_allclose(got, [0.0, math.sqrt(0.75)], atol=1e-12)


def test_favourable_point_empty_and_degenerate() -> None:
    c, r = LENS
    assert favourable_point(np.array([0.0, 0.0]), np.empty((0, 2)), c, r) is None
    # Disjoint discs.
    assert favourable_point(np.array([0.0, 0.0]), SQUARE, c, np.array([0.4, 0.4])) is None
    # A lens outside the SP.
    assert favourable_point(np.array([0.0, 0.0]), SQUARE + np.array([5.0, 0.0]), c, r) is None
    # Two support feet: AR is the segment ∩ discs.
    seg = np.array([[0.0, 0.5], [2.0, 0.5]])
    np.testing.assert_allclose(favourable_point(np.array([0.0, 2.0]), seg, c, r), [0.9, 0.5])
    np.testing.assert_allclose(favourable_point(np.array([1.05, 2.0]), seg, c, r), [1.05, 0.5])
    assert favourable_point(np.array([0.0, 2.0]), seg + np.array([0.0, 0.7]), c, r) is None
    # One support foot: AR is that point if the discs hold it.
    np.testing.assert_array_equal(
        favourable_point(np.array([5.0, 5.0]), np.array([[1.0, 0.5]]), c, r), [1.0, 0.5]
    )
    assert favourable_point(np.array([5.0, 5.0]), np.array([[0.0, 0.5]]), c, r) is None
    # Zero-radius disc: AR is its centre if that is feasible.
    c0, r0 = np.array([[0.5, 0.5], [0.5, 0.5]]), np.array([0.0, 0.3])
    np.testing.assert_allclose(favourable_point(np.array([3.0, 3.0]), SQUARE, c0, r0), [0.5, 0.5])
    # Tangent discs: AR is the tangent point.
    ct, rt = np.array([[0.25, 0.5], [0.75, 0.5]]), np.array([0.25, 0.25])
    np.testing.assert_allclose(favourable_point(np.array([0.5, 3.0]), SQUARE, ct, rt), [0.5, 0.5])
    # Identical discs count once; no discs at all gives the projection on the SP.
    cd, rd = np.array([[0.5, 0.5], [0.5, 0.5]]), np.array([0.3, 0.3])
    np.testing.assert_allclose(favourable_point(np.array([0.5, 3.0]), SQUARE, cd, rd), [0.5, 0.8])
    np.testing.assert_allclose(
        favourable_point(np.array([3.0, 3.0]), SQUARE, np.empty((0, 2)), np.empty(0)), [1, 1]
    )


def test_favourable_point_beats_paper_case_order() -> None:
    """A feasible lens corner (case B) exists, but the nearest point is on an SP edge (C)."""
    c, r = np.array([[0.0, -1.0], [0.0, 1.0]]), np.array([1.5, 1.5])  # lens corners (+-1.118, 0)
    sp = np.array([[-1.2, -3.0], [1.2, -3.0], [1.2, 0.2], [-1.2, 0.2]])  # cuts the lens top
    got = favourable_point(np.array([0.0, 5.0]), sp, c, r)
    assert got is not None
    np.testing.assert_allclose(got, [0.0, 0.2], atol=1e-12)


# --------------------------------------------------------------------------------------------
# favourable point: properties against shapely's allowable region
# --------------------------------------------------------------------------------------------

SEGMENTS = 64
#: Slack (m) on the outer (superset) approximation, well above the 1e-9 feasibility tolerance.
OUTER_SLACK = 1e-7


@st.composite
def ar_problems(draw):
    """Support (1-6 feet), 0-4 discs (some of radius 0) and a target."""
    support = draw(point_arrays(1, 6))
    m = draw(st.integers(0, 4))
    centres = draw(point_arrays(m, m))
    radius = st.one_of(st.just(0.0), st.floats(0.05, 1.6), GRID.map(abs))
    radii = np.array(draw(st.lists(radius, min_size=m, max_size=m)), dtype=float)
    target = np.array(draw(st.tuples(st.floats(-3, 3), st.floats(-3, 3))))
    return support, centres, radii, target


def outer_region(support: np.ndarray, centres: np.ndarray, radii: np.ndarray):
    """A shapely superset of AR: hull and discs each grown by OUTER_SLACK, circumscribed."""
    geom = shapely_hull(support).buffer(OUTER_SLACK)
    for c, r in zip(centres, radii, strict=True):
        grown = (r + OUTER_SLACK) / math.cos(math.pi / SEGMENTS)
        geom = geom.intersection(Point(c).buffer(grown, quad_segs=SEGMENTS // 4))
    return geom


def sample_region(geom, rng: np.random.Generator, n: int = 20) -> np.ndarray:
    """Points of a shapely geometry: its vertices plus random points inside or along it."""
    out = [np.empty((0, 2))]
    for part in getattr(geom, "geoms", [geom]):
        if part.is_empty:
            continue
        if part.geom_type == "Polygon":
            out.append(np.asarray(part.exterior.coords))
            x0, y0, x1, y1 = part.bounds
            cand = np.c_[rng.uniform(x0, x1, 4 * n), rng.uniform(y0, y1, 4 * n)]
            out.append(cand[shapely.contains_xy(part, cand[:, 0], cand[:, 1])][:n])
        elif part.geom_type == "LineString":
            out.append(np.asarray(part.coords))
            out += [np.asarray(part.interpolate(s, normalized=True).coords) for s in rng.random(n)]
        elif part.geom_type == "Point":
            out.append(np.asarray(part.coords))
    return np.concatenate([p.reshape(-1, 2) for p in out])


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ar_problems(), st.integers(0, 2**32 - 1))
def test_favourable_point_against_shapely(problem, seed) -> None:
    support, centres, radii, target = problem
    got = favourable_point(target, support, centres, radii)
    inner = allowable_region_polygon(support, centres, radii, segments=SEGMENTS)  # ⊂ AR
    if got is None:
        # AR empty: even the grown superset of AR must be empty... unless near a tangency.
        assert inner.is_empty, "favourable_point None but AR (inner approximation) is not empty"
        return
    # The answer lies in AR, and the superset is non-empty.
    assert in_allowable_region(got, support, centres, radii, tol=1e-8)
    assert not outer_region(support, centres, radii).is_empty
    # Target inside AR -> unchanged.
    if in_allowable_region(target, support, centres, radii, tol=0.0):
        np.testing.assert_array_equal(got, target)
    # Idempotent.
    again = favourable_point(got, support, centres, radii)
    assert again is not None
    np.testing.assert_allclose(again, got, rtol=0, atol=1e-12)
    # Never farther than any point of (the inner approximation of) AR.
    best = math.hypot(*(got - target))
    for q in sample_region(inner, np.random.default_rng(seed)):
        assert in_allowable_region(q, support, centres, radii, tol=1e-9), "inner ⊄ AR"
        assert best <= math.hypot(*(q - target)) + 1e-9


@settings(max_examples=400, deadline=None)
@given(ar_problems())
def test_favourable_point_none_iff_region_empty(problem) -> None:
    """None iff AR is empty, checked against inner (⊂ AR) and outer (⊃ AR) approximations.

    Between them (AR thinner than the polygon approximation error ~ r (1 - cos(pi / 64)),
    i.e. near a tangency), either answer is right and the case is not judged.
    """
    support, centres, radii, target = problem
    got = favourable_point(target, support, centres, radii)
    inner = allowable_region_polygon(support, centres, radii, segments=SEGMENTS)
    outer_empty = outer_region(support, centres, radii).is_empty
    if not inner.is_empty:
        event("AR non-empty")
        assert got is not None
    elif outer_empty:
        event("AR empty")
        assert got is None
    else:
        event("near a tangency: not judged")
    if outer_empty:
        assert got is None


def test_allowable_region_polygon_shapes() -> None:
    c, r = LENS
    ar = allowable_region_polygon(SQUARE, c, r)
    assert ar.geom_type == "Polygon" and 0.0 < ar.area < 0.1
    assert ar.bounds[2] <= 1.0 + 1e-12 and ar.bounds[0] >= 0.9 - 1e-12
    assert allowable_region_polygon(SQUARE, c, np.array([0.4, 0.4])).is_empty
    seg = allowable_region_polygon(np.array([[0.0, 0.5], [2.0, 0.5]]), c, r)
    assert isinstance(seg, LineString) and seg.length == pytest.approx(0.2, abs=1e-3)
    pt = allowable_region_polygon(np.array([[0.5, 0.5]]), np.array([[0.5, 0.5]]), np.array([0.0]))
    assert isinstance(pt, Point)
    assert allowable_region_polygon(np.empty((0, 2)), c, r).is_empty
    with pytest.raises(ValueError):
        allowable_region_polygon(SQUARE, c, r, segments=2)
