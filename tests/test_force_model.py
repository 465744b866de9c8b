"""Tests for bt_probe.walk.force_model: predicted foot loads, their gradients, the largest load.

The model (DESIGN.md §4): a rigid body on equally compliant vertical legs, loads from the
minimum-norm solution of the three static equilibrium equations

    sum f_i = W,   sum f_i x_i = W cx,   sum f_i y_i = W cy,

and no foot pulling (the minimum-norm non-negative split). The checks here use only
numpy and scipy (lstsq, pinv, linprog, vertex enumeration), never the module's own helpers.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from bt_probe.walk.force_model import (
    force_gradients,
    force_matrix,
    load_bound,
    max_load,
    predicted_forces,
)
from bt_probe.walk.geometry import convex_hull, stability_margin

#: m g of the paper's hexapod (9.51 kg).
WEIGHT = 9.51 * 9.81
#: Shoulder (coxa) positions of the paper's hexapod, legs FL, ML, BL, FR, MR, BR.
SHOULDERS = np.array(
    [[0.175, 0.09], [0.0, 0.14], [-0.175, 0.09], [0.175, -0.09], [0.0, -0.14], [-0.175, -0.09]]
)
#: The smallest CoM margin inside the support polygon that posing allows (hexapod.toml).
POSING_MARGIN = 0.03


# --------------------------------------------------------------------------------------------
# independent references and random stances
# --------------------------------------------------------------------------------------------


def rows(feet: np.ndarray) -> np.ndarray:
    """A (3 x n) of the equilibrium equations A f = W [1, cx, cy]."""
    feet = np.asarray(feet, dtype=float)
    return np.vstack([np.ones(len(feet)), feet[:, 0], feet[:, 1]])


def rhs(com: np.ndarray, weight: float = WEIGHT) -> np.ndarray:
    return weight * np.array([1.0, com[0], com[1]])


def assert_equilibrium(f: np.ndarray, com: np.ndarray, feet: np.ndarray, weight: float) -> None:
    """Sum = weight, moments about x and y = weight * CoM, to round-off."""
    residual = rows(feet) @ f - rhs(com, weight)
    np.testing.assert_allclose(residual, 0.0, atol=1e-9 * weight)


def hexapod_stance(rng: np.random.Generator, spread: float = 0.2) -> tuple[np.ndarray, int]:
    """Six feet around the paper's hexapod and the swing leg (front legs more often)."""
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    feet = SHOULDERS.copy()
    feet[:, 0] += rng.uniform(-spread, spread, 6)
    feet[:, 1] = side * rng.uniform(0.25, 0.35, 6)
    swing = int(rng.choice(6, p=[0.3, 0.1, 0.1, 0.3, 0.1, 0.1]))
    return feet, swing


def interior_com(
    rng: np.random.Generator, support: np.ndarray, margin: float, tries: int = 500
) -> np.ndarray | None:
    """A uniform random point of the support polygon at least `margin` inside it, or None."""
    hull = convex_hull(support)
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    for _ in range(tries):
        c = rng.uniform(lo, hi)
        if stability_margin(c, hull) >= margin:
            return c
    return None


def support_cases(n: int, margin: float, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`n` (support feet (5 x 2), CoM) pairs: a crawl stance less its swing leg."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        feet, swing = hexapod_stance(rng)
        support = np.delete(feet, swing, axis=0)
        com = interior_com(rng, support, margin)
        if com is not None:  # a narrow stance may have no point that far inside
            out.append((support, com))
    return out


def max_load_by_vertices(com: np.ndarray, feet: np.ndarray, weight: float, index: int) -> float:
    """max f_index over {A f = b, f >= 0} by enumerating basic solutions (<= 3 loaded feet)."""
    b = rhs(com, weight)
    n = len(feet)
    best = -math.inf
    for r in (1, 2, 3):
        for subset in itertools.combinations(range(n), r):
            a = rows(feet[list(subset)])
            x = np.linalg.lstsq(a, b, rcond=None)[0]
            if np.abs(a @ x - b).max() > 1e-8 * weight or (x < -1e-9 * weight).any():
                continue
            full = np.zeros(n)
            full[list(subset)] = x
            best = max(best, float(full[index]))
    return best


def max_load_by_linprog(com: np.ndarray, feet: np.ndarray, weight: float, index: int) -> float:
    """The same LP posed in normalised loads (f / W) and solved by an interior-point method."""
    n = len(feet)
    cost = np.zeros(n)
    cost[index] = -1.0
    res = linprog(
        cost,
        A_eq=rows(feet),
        b_eq=np.array([1.0, com[0], com[1]]),
        bounds=[(0.0, 1.0)] * n,
        method="highs-ipm",
    )
    assert res.status == 0, res.message
    return float(res.x[index]) * weight


# --------------------------------------------------------------------------------------------
# predicted_forces: equilibrium, non-negativity, symmetry, minimum norm, fixed loads
# --------------------------------------------------------------------------------------------


def test_equilibrium_and_non_negative_on_random_crawl_stances() -> None:
    for support, com in support_cases(1000, POSING_MARGIN, seed=1):
        f = predicted_forces(com, support, WEIGHT)
        assert f.shape == (5,)
        assert (f >= 0.0).all()
        assert_equilibrium(f, com, support, WEIGHT)


def test_equilibrium_near_the_edges_of_regular_stances() -> None:
    """Nominal (unperturbed) stances: every CoM inside the polygon, however close to an edge."""
    rng = np.random.default_rng(2)
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    feet = SHOULDERS + np.column_stack([np.zeros(6), side * 0.16])
    for swing in range(6):
        support = np.delete(feet, swing, axis=0)
        for _ in range(300):
            com = interior_com(rng, support, 1e-4)
            assert com is not None
            f = predicted_forces(com, support, WEIGHT)
            assert (f >= 0.0).all()
            assert_equilibrium(f, com, support, WEIGHT)


# Found by the random search behind this test: CoMs strictly inside the support polygon (margins
# 12.8 mm and 17.1 mm) where the loads returned do not balance the weight. Dropping only the
# most negative foot and re-solving can drop a foot the equilibrium needs: here it ends on two
# feet, whose least-squares split is returned, although three-foot splits with all loads >= 0
# exist (e.g. feet 0, 2, 4 in the first case).
COUNTEREXAMPLES = [
    (
        [-0.27625066, -0.29158725],
        [
            [0.02739689, 0.32687813],
            [-0.16802844, 0.23478421],
            [0.35068927, -0.34465089],
            [0.004062, -0.20819026],
            [-0.32763734, -0.3011656],
        ],
        93.3,
    ),
    (
        [-0.24382759131505288, 0.22294211609746845],
        [
            [0.30538426031507393, 0.3238602131486172],
            [-0.07962937054691817, 0.20833887357098732],
            [-0.3243666734197186, 0.22801714100970089],
            [0.06310779414848067, -0.21515153638948153],
            [-0.12306459106379103, -0.3404955269453881],
        ],
        93.3,
    ),
]


@pytest.mark.parametrize(("com", "feet", "weight"), COUNTEREXAMPLES)
def test_equilibrium_strictly_inside_counterexamples(
    com: list[float], feet: list[list[float]], weight: float
) -> None:
    com_a, feet_a = np.array(com), np.array(feet)
    assert stability_margin(com_a, feet_a) > 0.01
    f = predicted_forces(com_a, feet_a, weight)
    assert (f >= 0.0).all()
    assert_equilibrium(f, com_a, feet_a, weight)


def test_symmetric_stances_give_equal_loads() -> None:
    rect = np.array([[0.2, 0.3], [0.2, -0.3], [-0.2, 0.3], [-0.2, -0.3]])
    np.testing.assert_allclose(predicted_forces(np.zeros(2), rect, WEIGHT), WEIGHT / 4)
    six = np.array([[0.2, 0.3], [0.0, 0.35], [-0.2, 0.3], [0.2, -0.3], [0.0, -0.35], [-0.2, -0.3]])
    np.testing.assert_allclose(predicted_forces(np.zeros(2), six, WEIGHT), WEIGHT / 6)
    # Left/right mirror pairs carry equal loads with the CoM on the axis of symmetry.
    f = predicted_forces(np.array([0.05, 0.0]), six, WEIGHT)
    np.testing.assert_allclose(f[:3], f[3:], rtol=1e-12)
    assert f[0] > f[1] > f[2]  # nearer the CoM, more load


def test_equals_minimum_norm_solution_when_all_loads_positive() -> None:
    checked = 0
    for support, com in support_cases(500, 0.06, seed=3):
        a, b = rows(support), rhs(com)
        by_lstsq = np.linalg.lstsq(a, b, rcond=None)[0]  # minimum norm for full row rank
        if (by_lstsq <= 0.0).any():
            continue
        checked += 1
        f = predicted_forces(com, support, WEIGHT)
        np.testing.assert_allclose(f, by_lstsq, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(f, np.linalg.pinv(a) @ b, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(force_matrix(support) @ b, f, rtol=1e-9, atol=1e-9)
        # Equal compliance: loads are an affine function of foot position.
        coef = np.linalg.lstsq(rows(support).T, f, rcond=None)[0]
        np.testing.assert_allclose(rows(support).T @ coef, f, atol=1e-9)
    assert checked > 300


def test_drops_a_foot_that_would_pull() -> None:
    """A CoM near the front edge: the min-norm split pulls on a back foot, which is dropped."""
    feet = np.array([[0.2, 0.3], [0.2, -0.3], [-0.2, 0.3], [-0.2, -0.3], [-0.3, 0.0]])
    com = np.array([0.17, 0.0])
    assert (np.linalg.pinv(rows(feet)) @ rhs(com) < 0.0).any()
    f = predicted_forces(com, feet, WEIGHT)
    assert (f >= 0.0).all()
    assert f[4] == 0.0
    assert_equilibrium(f, com, feet, WEIGHT)


def test_fixed_loads_are_honoured() -> None:
    rng = np.random.default_rng(4)
    for support, com in support_cases(300, 0.05, seed=5):
        i = int(rng.integers(len(support)))
        push = float(rng.uniform(0.0, 0.3)) * WEIGHT
        f = predicted_forces(com, support, WEIGHT, fixed={i: push})
        assert f[i] == push
        assert (f >= 0.0).all()
        free = np.delete(np.arange(len(support)), i)
        b = rhs(com) - push * np.array([1.0, support[i, 0], support[i, 1]])
        reduced = np.linalg.pinv(rows(support[free])) @ b
        if (reduced > 0.0).all():
            np.testing.assert_allclose(f[free], reduced, rtol=1e-9, atol=1e-9)
            assert_equilibrium(f, com, support, WEIGHT)


def test_fixed_load_unloads_the_other_feet() -> None:
    six = np.array([[0.2, 0.3], [0.0, 0.35], [-0.2, 0.3], [0.2, -0.3], [0.0, -0.35], [-0.2, -0.3]])
    free = predicted_forces(np.zeros(2), six, WEIGHT)
    pushed = predicted_forces(np.zeros(2), six, WEIGHT, fixed={0: 30.0})
    assert pushed[0] == 30.0
    assert pushed[1:].sum() == pytest.approx(WEIGHT - 30.0)
    assert pushed[1:].sum() < free[1:].sum()
    assert_equilibrium(pushed, np.zeros(2), six, WEIGHT)


def test_degenerate_inputs() -> None:
    assert predicted_forces(np.zeros(2), np.zeros((0, 2)), WEIGHT).shape == (0,)
    # The CoM on an edge of a triangle: the opposite foot carries nothing.
    tri = np.array([[0.2, 0.3], [0.2, -0.3], [-0.2, 0.3]])
    f = predicted_forces(np.zeros(2), tri, WEIGHT)
    np.testing.assert_allclose(f, [0.0, WEIGHT / 2, WEIGHT / 2], atol=1e-9)


# --------------------------------------------------------------------------------------------
# force_gradients
# --------------------------------------------------------------------------------------------


def _loaded(com: np.ndarray, feet: np.ndarray) -> np.ndarray:
    return predicted_forces(com, feet, WEIGHT) > 1e-9


def test_force_gradients_match_finite_differences() -> None:
    h = 1e-6
    steps = [np.array([h, 0.0]), np.array([0.0, h])]
    checked = 0
    for support, com in support_cases(600, POSING_MARGIN, seed=6):
        loaded = _loaded(com, support)
        # Central differences are exact for the linear piece the CoM is on; skip the rare
        # points within h of a change of loaded feet (a kink).
        if any((_loaded(com + s, support) != loaded).any() for s in [*steps, *(-s for s in steps)]):
            continue
        checked += 1
        fd = np.column_stack(
            [
                (
                    predicted_forces(com + s, support, WEIGHT)
                    - predicted_forces(com - s, support, WEIGHT)
                )
                / (2 * h)
                for s in steps
            ]
        )
        g = force_gradients(com, support, WEIGHT)
        np.testing.assert_allclose(g, fd, atol=1e-5 * WEIGHT)
        assert (g[~loaded] == 0.0).all()
        # The total load does not change as the CoM moves: gradients sum to zero.
        np.testing.assert_allclose(g.sum(axis=0), 0.0, atol=1e-9 * WEIGHT)
    assert checked > 500


def test_force_gradients_of_a_rectangle() -> None:
    """Analytic: f_i = W/4 (1 + cx / x_i + cy / y_i) on a rectangle centred at the origin."""
    a, b = 0.2, 0.3
    rect = np.array([[a, b], [a, -b], [-a, b], [-a, -b]])
    g = force_gradients(np.array([0.01, -0.02]), rect, WEIGHT)
    expect = WEIGHT / 4 * np.column_stack([1 / rect[:, 0], 1 / rect[:, 1]])
    np.testing.assert_allclose(g, expect, rtol=1e-12)


# --------------------------------------------------------------------------------------------
# max_load
# --------------------------------------------------------------------------------------------


def test_max_load_agrees_with_independent_lp() -> None:
    rng = np.random.default_rng(7)
    for support, com in support_cases(300, 1e-3, seed=8):
        i = int(rng.integers(len(support)))
        got = max_load(com, support, WEIGHT, i)
        ref_lp = max_load_by_linprog(com, support, WEIGHT, i)
        ref_vertices = max_load_by_vertices(com, support, WEIGHT, i)
        assert got == pytest.approx(ref_lp, rel=1e-6, abs=1e-6)
        assert got == pytest.approx(ref_vertices, rel=1e-9, abs=1e-9)
        assert got >= predicted_forces(com, support, WEIGHT)[i] - 1e-9
        assert got <= WEIGHT + 1e-9


def test_max_load_of_a_rectangle() -> None:
    """CoM at the centre: foot 0 and the diagonally opposite foot can carry half each."""
    rect = np.array([[0.2, 0.3], [0.2, -0.3], [-0.2, 0.3], [-0.2, -0.3]])
    assert max_load(np.zeros(2), rect, WEIGHT, 0) == pytest.approx(WEIGHT / 2)
    # Over the foot itself it can carry everything.
    assert max_load(np.array([0.2, 0.3]), rect, WEIGHT, 0) == pytest.approx(WEIGHT)


def test_max_load_outside_the_polygon_is_zero() -> None:
    rect = np.array([[0.2, 0.3], [0.2, -0.3], [-0.2, 0.3], [-0.2, -0.3]])
    assert max_load(np.array([0.5, 0.0]), rect, WEIGHT, 0) == 0.0
    assert max_load([0.0, -0.31], rect, WEIGHT, 3) == 0.0


# --------------------------------------------------------------------------------------------
# hypothesis: random hexapod-like stances
# --------------------------------------------------------------------------------------------

offsets = st.lists(st.floats(-0.2, 0.2), min_size=6, max_size=6)
widths = st.lists(st.floats(0.2, 0.38), min_size=6, max_size=6)
weights = st.lists(st.floats(0.01, 1.0), min_size=5, max_size=5)


def _stance(dx: list[float], wy: list[float], swing: int) -> np.ndarray:
    side = np.where(SHOULDERS[:, 1] > 0.0, 1.0, -1.0)
    feet = SHOULDERS + np.column_stack([dx, np.zeros(6)])
    feet[:, 1] = side * np.array(wy)
    return np.delete(feet, swing, axis=0)


HYP = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@HYP
@given(offsets, widths, st.integers(0, 5), weights)
def test_hypothesis_equilibrium(dx: list[float], wy: list[float], swing: int, w: list[float]):
    support = _stance(dx, wy, swing)
    com = np.array(w) @ support / sum(w)  # a convex combination: inside the hull
    assume(stability_margin(com, support) >= POSING_MARGIN)
    f = predicted_forces(com, support, WEIGHT)
    assert (f >= 0.0).all()
    assert_equilibrium(f, com, support, WEIGHT)
    i = int(np.argmax(w))
    assert max_load(com, support, WEIGHT, i) >= f[i] - 1e-9


@HYP
@given(offsets, widths, st.integers(0, 5))
def test_hypothesis_equal_loads_at_the_feet_mean(dx: list[float], wy: list[float], swing: int):
    """With the CoM at the mean of the feet the minimum-norm split is W/n on every foot."""
    support = _stance(dx, wy, swing)
    f = predicted_forces(support.mean(axis=0), support, WEIGHT)
    np.testing.assert_allclose(f, WEIGHT / len(support), rtol=1e-9)


@HYP
@given(offsets, widths, st.integers(0, 5), weights)
def test_hypothesis_mirror_symmetry(dx: list[float], wy: list[float], swing: int, w: list[float]):
    """Mirroring the stance and the CoM about the x axis mirrors the loads."""
    support = _stance(dx, wy, swing)
    com = np.array(w) @ support / sum(w)
    assume(stability_margin(com, support) >= POSING_MARGIN)
    flip = np.array([1.0, -1.0])
    f = predicted_forces(com, support, WEIGHT)
    f_mirror = predicted_forces(com * flip, support * flip, WEIGHT)
    np.testing.assert_allclose(f_mirror, f, atol=1e-9 * WEIGHT)
    g = force_gradients(com, support, WEIGHT)
    g_mirror = force_gradients(com * flip, support * flip, WEIGHT)
    np.testing.assert_allclose(g_mirror, g * flip, atol=1e-9 * WEIGHT)


@HYP
@given(offsets, widths, st.integers(0, 5), weights, st.floats(1.0, 500.0))
def test_hypothesis_loads_scale_with_weight(
    dx: list[float], wy: list[float], swing: int, w: list[float], weight: float
):
    support = _stance(dx, wy, swing)
    com = np.array(w) @ support / sum(w)
    assume(stability_margin(com, support) >= POSING_MARGIN)
    f = predicted_forces(com, support, weight)
    np.testing.assert_allclose(f, predicted_forces(com, support, 1.0) * weight, rtol=1e-9)
    assert_equilibrium(f, com, support, weight)


@HYP
@given(offsets, widths, st.integers(0, 5), weights, st.integers(0, 4))
def test_hypothesis_load_bound_holds_and_is_reached(
    dx: list[float], wy: list[float], swing: int, w: list[float], probe: int
):
    """No CoM at distance d from a foot puts more than W (1 - d / D) on it (D: the farthest
    other foot), and a CoM on the line to that foot puts exactly that much."""
    support = _stance(dx, wy, swing)
    p = support[probe]
    farthest = float(np.linalg.norm(np.delete(support, probe, axis=0) - p, axis=1).max())
    com = np.array(w) @ support / sum(w)
    d = float(np.linalg.norm(com - p))
    assert max_load(com, support, WEIGHT, probe) <= load_bound(WEIGHT, d, farthest) + 1e-6
    far = support[int(np.argmax(np.linalg.norm(support - p, axis=1)))]
    on_line = p + (far - p) * (d / farthest)
    # On the hull's edge (p and its farthest foot adjacent) the equilibrium exists only
    # exactly, and the LP may call it infeasible by a rounding error: keep off the edge.
    assume(stability_margin(on_line, support) > 1e-6)
    assert max_load(on_line, support, WEIGHT, probe) == pytest.approx(
        load_bound(WEIGHT, d, farthest), abs=1e-6
    )
