"""Predicted vertical foot forces of a rigid body standing on equally compliant vertical legs.

For n >= 3 support feet the three static equilibrium equations (vertical force, moments about
x and y) are under-determined. Equal leg compliance makes every force an affine function of the
foot position, f_i = l0 + l1 x_i + l2 y_i, which is exactly the minimum-norm solution
f = A^T (A A^T)^-1 b. Feet cannot pull on the ground, so the split is the minimum-norm
*non-negative* one, f_i = max(0, l0 + l1 x_i + l2 y_i): a foot the body plane does not reach
carries nothing (solved exactly, see `equilibrium_loads`). The result is linear in the CoM for
a fixed set of loaded feet, which is what posing relies on (its force constraints are
half-planes in CoM space).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

_EPS = 1e-12


def _equilibrium_rows(feet_xy: np.ndarray) -> np.ndarray:
    """A (3 x n): rows 1, x_i, y_i of the equilibrium equations A f = W [1, cx, cy]."""
    n = feet_xy.shape[0]
    return np.vstack([np.ones(n), feet_xy[:, 0], feet_xy[:, 1]])


def force_matrix(feet_xy: np.ndarray) -> np.ndarray:
    """M (n x 3) with f = M @ (W * [1, cx, cy]) for the minimum-norm split over all feet given."""
    A = _equilibrium_rows(np.asarray(feet_xy, dtype=float))
    return np.linalg.pinv(A, rcond=1e-10)


def equilibrium_loads(
    rows: np.ndarray,
    target: np.ndarray,
    stiffness: np.ndarray | None = None,
    offset: np.ndarray | None = None,
) -> tuple[np.ndarray, bool]:
    """Loads f_i = k_i max(0, d_i + a_i . lam) with sum_i f_i a_i = target (a_i = rows[:, i]).

    This is a rigid body settling by the plane `lam` on springs k_i pre-compressed by d_i; with
    k = 1 and d = 0 it is the minimum-norm non-negative solution of A f = target (its KKT
    conditions are exactly these). The plane minimises the convex, piecewise-quadratic dual
    g(lam) = 1/2 sum k_i max(0, d_i + a_i . lam)^2 - target . lam, solved by Newton's method
    with a backtracking line search; a handful of iterations.

    Returns (loads, balanced): `balanced` is False when no non-negative split exists (the CoM
    outside the polygon of the feet), and the loads are then the last iterate's.
    """
    n = rows.shape[1]
    k = np.ones(n) if stiffness is None else stiffness
    d = np.zeros(n) if offset is None else offset
    quick = _first_guess(rows, target, k, d)
    if quick is not None:
        return quick, True

    def dual(lam: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        c = np.maximum(d + lam @ rows, 0.0)
        f = k * c
        return 0.5 * float(f @ c) - float(target @ lam), f, rows @ f - target

    lam = np.linalg.lstsq((rows * k) @ rows.T, target - rows @ (k * d), rcond=None)[0]
    value, f, grad = dual(lam)
    scale = max(float(np.abs(target).max()), 1e-9)
    for _ in range(60):
        loaded = (d + lam @ rows) > 0.0
        polished = _polish(rows, target, k, d, loaded)
        if polished is not None:
            return polished, True
        if loaded.sum() == 0:
            loaded[:] = True
        H = (rows[:, loaded] * k[loaded]) @ rows[:, loaded].T
        H += 1e-12 * np.trace(H) * np.eye(3) + 1e-15 * np.eye(3)
        direction = -np.linalg.solve(H, grad)
        t = 1.0
        while t > 1e-12:
            trial = lam + t * direction
            v, f_t, g_t = dual(trial)
            if v <= value + 1e-4 * t * float(grad @ direction):
                lam, value, f, grad = trial, v, f_t, g_t
                break
            t *= 0.5
        else:
            break  # no descent left: converged to rounding, or unbounded (no split exists)
    return f, float(np.abs(grad).max()) <= 1e-7 * scale


def _first_guess(
    rows: np.ndarray, target: np.ndarray, k: np.ndarray, d: np.ndarray
) -> np.ndarray | None:
    """`first_guess` for numpy arguments (rows: 1, x, y of each foot)."""
    t0, t1, t2 = target.tolist()
    return first_guess(rows[1], rows[2], k, d, (t0, t1, t2))


def first_guess(
    xs: ArrayLike,
    ys: ArrayLike,
    k: ArrayLike,
    d: ArrayLike,
    target: tuple[float, float, float],
) -> np.ndarray | None:
    """The loads when the feet that the unconstrained plane loads are the right set (the
    common case, every control period), compiled (`force_kernels`); None to take the general
    path.

    The same two solves `equilibrium_loads` starts with (the plane over every foot, then over
    the feet it loads, checked against the KKT conditions), written for three unknowns."""
    from bt_probe.walk import force_kernels  # numba loads on first use, not on import

    x = np.ascontiguousarray(xs, dtype=float)
    f = np.empty(x.shape[0])
    t0, t1, t2 = target
    ok = force_kernels.first_guess(
        x,
        np.ascontiguousarray(ys, dtype=float),
        np.ascontiguousarray(k, dtype=float),
        np.ascontiguousarray(d, dtype=float),
        float(t0),
        float(t1),
        float(t2),
        f,
    )
    return f if ok else None


def plane_fit(xs: ArrayLike, ys: ArrayLike, values: ArrayLike) -> tuple[float, ...] | None:
    """The least-squares plane a + b x + c y through `values` at the feet (xs, ys); None when
    the feet are in a line (the normal equations are singular)."""
    from bt_probe.walk import force_kernels

    x = np.ascontiguousarray(xs, dtype=float)
    y = np.ascontiguousarray(ys, dtype=float)
    e = np.ascontiguousarray(values, dtype=float)
    e0 = e1 = e2 = 0.0
    for ei, xi, yi in zip(e.tolist(), x.tolist(), y.tolist(), strict=True):
        e0, e1, e2 = e0 + ei, e1 + ei * xi, e2 + ei * yi
    n = x.shape[0]
    out = np.empty(3)
    ones, zeros = np.ones(n), np.zeros(n)
    if not force_kernels.plane(x, y, ones, zeros, zeros.astype(bool), True, e0, e1, e2, out):
        return None
    return tuple(out.tolist())


def _polish(
    rows: np.ndarray, target: np.ndarray, k: np.ndarray, d: np.ndarray, loaded: np.ndarray
) -> np.ndarray | None:
    """The exact loads if `loaded` is the right set of loaded feet (KKT holds), else None."""
    if loaded.sum() < 1:
        return None
    A = rows[:, loaded]
    H = (A * k[loaded]) @ A.T
    try:
        lam = np.linalg.solve(H, target - A @ (k[loaded] * d[loaded]))
    except np.linalg.LinAlgError:
        return None
    compression = d + lam @ rows
    tol = 1e-12 * max(1.0, float(np.abs(compression).max()))
    if (compression[loaded] < -tol).any() or (compression[~loaded] > tol).any():
        return None
    f = k * np.maximum(compression, 0.0)
    f[~loaded] = 0.0
    if np.abs(rows @ f - target).max() > 1e-9 * max(float(np.abs(target).max()), 1e-9):
        return None
    return f


def predicted_forces(
    com: np.ndarray,
    feet_xy: np.ndarray,
    weight: float,
    fixed: dict[int, float] | None = None,
) -> np.ndarray:
    """Vertical load (N, >= 0) on each foot for a CoM at `com` (2,).

    Args:
        com: CoM position on the support plane (m).
        feet_xy: n x 2 positions of the feet that touch the ground.
        weight: m*g of the robot (N).
        fixed: loads already known on some feet (index -> N), e.g. a probing foot's push; the
            remaining feet carry the rest of the weight and moment.

    Returns:
        n loads: the minimum-norm non-negative split. When the CoM is outside the support
        polygon no non-negative split exists and the least-squares split over the feet that
        the solver left loaded is returned (negative values clipped to 0).
    """
    feet = np.asarray(feet_xy, dtype=float)
    c = np.asarray(com, dtype=float)
    n = feet.shape[0]
    out = np.zeros(n)
    if n == 0:
        return out
    quick = _predicted_quick(c, feet, weight, fixed)
    if quick is not None:
        return np.array(quick)
    b = weight * np.array([1.0, c[0], c[1]])
    free = np.ones(n, dtype=bool)
    if fixed:
        for i, f in fixed.items():
            out[i] = max(f, 0.0)
            free[i] = False
            b -= out[i] * np.array([1.0, feet[i, 0], feet[i, 1]])
    idx = np.flatnonzero(free)
    if idx.size == 0:
        return out
    rows = _equilibrium_rows(feet[idx])
    loads, balanced = equilibrium_loads(rows, b)
    if not balanced:
        loaded = loads > 0.0
        if loaded.any():
            fit = np.linalg.lstsq(rows[:, loaded], b, rcond=None)[0]
            loads = np.zeros(idx.size)
            loads[loaded] = np.maximum(fit, 0.0)
    out[idx] = loads
    return out


def _predicted_quick(
    com: np.ndarray, feet: np.ndarray, weight: float, fixed: dict[int, float] | None
) -> list[float] | None:
    """`predicted_forces` by `first_guess` in plain floats; None to take the general path."""
    cx, cy = com.tolist()
    xs, ys = feet[:, 0].tolist(), feet[:, 1].tolist()
    b0, b1, b2 = weight * 1.0, weight * cx, weight * cy
    out = [0.0] * len(xs)
    free = list(range(len(xs)))
    if fixed:
        for i, f in fixed.items():
            out[i] = max(f, 0.0)
            b0, b1, b2 = b0 - out[i] * 1.0, b1 - out[i] * xs[i], b2 - out[i] * ys[i]
        free = [i for i in free if i not in fixed]
        if not free:
            return out
        xs, ys = [xs[i] for i in free], [ys[i] for i in free]
    loads = first_guess(xs, ys, np.ones(len(xs)), np.zeros(len(xs)), (b0, b1, b2))
    if loads is None:
        return None
    for i, f in zip(free, loads, strict=True):
        out[i] = f
    return out


def force_gradients(com: np.ndarray, feet_xy: np.ndarray, weight: float) -> np.ndarray:
    """d f_i / d com (n x 2) for the set of feet loaded at `com`; unloaded feet get zeros."""
    feet = np.asarray(feet_xy, dtype=float)
    return loaded_gradients(feet, predicted_forces(com, feet, weight) > 1e-9, weight)


def loaded_gradients(feet: np.ndarray, loaded: np.ndarray, weight: float) -> np.ndarray:
    """d f_i / d com (n x 2) while exactly the `loaded` feet carry load (zeros for the rest):
    constant for a set of loaded feet, which is why posing keeps one per set."""
    grads = np.zeros((feet.shape[0], 2))
    if loaded.sum() >= 1:
        M = np.linalg.pinv(_equilibrium_rows(feet[loaded]), rcond=1e-10)
        grads[loaded] = weight * M[:, 1:3]
    return grads


def max_load(com: np.ndarray, feet_xy: np.ndarray, weight: float, index: int) -> float:
    """The largest load foot `index` can take while the others stay in static equilibrium.

    This is how hard a probing leg can push before the body starts to lift off the other feet:
    maximise f_index subject to A f = W [1, cx, cy], f >= 0 (a small linear programme).
    Returns 0 when no equilibrium exists (CoM outside the polygon of all the feet).
    """
    feet = np.asarray(feet_xy, dtype=float)
    n = feet.shape[0]
    cost = np.zeros(n)
    cost[index] = -1.0
    b = weight * np.array([1.0, com[0], com[1]])
    res = linprog(
        cost, A_eq=_equilibrium_rows(feet), b_eq=b, bounds=[(0, None)] * n, method="highs"
    )
    if res.status != 0:
        return 0.0
    return float(res.x[index])


def push_within_limits(
    com: np.ndarray,
    feet_xy: np.ndarray,
    weight: float,
    index: int,
    limits: np.ndarray,
    upto: float,
    tol: float = 1e-3,
) -> float:
    """The hardest push (N, at most `upto`) foot `index` can make while no other foot's
    predicted load passes its limit (`limits`, N, one per foot; the pushing foot's is
    ignored), or grows further if it is past it already.

    The others carry what the push leaves (`predicted_forces` with the push fixed), piecewise
    linear in the push: scanned in 64 steps, then the first step that breaks a limit is
    halved down to `tol`.
    """
    feet = np.asarray(feet_xy, dtype=float)
    others = np.arange(feet.shape[0]) != index
    bound = np.asarray(limits, dtype=float)[others]

    def ok(force: float, ceiling: np.ndarray) -> bool:
        loads = predicted_forces(com, feet, weight, fixed={index: force})[others]
        return bool(np.all(loads <= ceiling + 1e-9))

    ceiling = np.maximum(bound, predicted_forces(com, feet, weight, fixed={index: 0.0})[others])
    good = 0.0
    for force in np.linspace(0.0, upto, 65)[1:].tolist():
        if not ok(force, ceiling):
            bad = force
            while bad - good > tol:
                mid = 0.5 * (good + bad)
                good, bad = (mid, bad) if ok(mid, ceiling) else (good, mid)
            return good
        good = force
    return upto


def load_bound(weight: float, distance: float, farthest: float) -> float:
    """The most a foot can carry with the CoM `distance` from it, wherever the CoM is placed.

    With foot p loaded by f and the others' centre of pressure at q, the CoM lies on segment
    p-q with f / W = 1 - |p - c| / |p - q|; q lies in the hull of the other feet, and the hull
    point farthest from p is one of those feet, so f <= W (1 - distance / farthest), with
    `farthest` the distance from p to the farthest other support foot. The bound is reached
    with the CoM on the line to that foot. This is what Experiment C compares CoM-to-probe
    distances by: it tells how much probing force a distance allows at best.
    """
    if farthest <= 0.0:
        return 0.0
    return weight * max(0.0, 1.0 - distance / farthest)
