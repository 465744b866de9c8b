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


def _solve3(h: list[list[float]], r: tuple[float, float, float]) -> tuple[float, ...] | None:
    """x with h x = r for a symmetric 3 x 3 `h`, by cofactors; None when h is singular."""
    (a, b, c), (_, d, f), (_, _, g) = h
    c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
    c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    if not abs(det) > 1e-14 * abs(a * d * g) or det != det:
        return None
    r0, r1, r2 = r
    return (
        (c00 * r0 + c01 * r1 + c02 * r2) / det,
        (c01 * r0 + c11 * r1 + c12 * r2) / det,
        (c02 * r0 + c12 * r1 + c22 * r2) / det,
    )


def _first_guess(
    rows: np.ndarray, target: np.ndarray, k: np.ndarray, d: np.ndarray
) -> np.ndarray | None:
    """`first_guess` for numpy arguments (rows: 1, x, y of each foot)."""
    t0, t1, t2 = target.tolist()
    f = first_guess(rows[1].tolist(), rows[2].tolist(), k.tolist(), d.tolist(), (t0, t1, t2))
    return None if f is None else np.array(f)


def first_guess(
    xs: list[float],
    ys: list[float],
    k: list[float],
    d: list[float],
    target: tuple[float, float, float],
) -> list[float] | None:
    """The loads when the feet that the unconstrained plane loads are the right set (the
    common case, every control period), in plain floats; None to take the general path.

    The same two solves `equilibrium_loads` starts with (the plane over every foot, then over
    the feet it loads, checked against the KKT conditions), written for three unknowns."""
    t0, t1, t2 = target
    lam = _plane(xs, ys, k, d, None, target)
    if lam is None:
        return None
    l0, l1, l2 = lam
    loaded = [di + l0 + l1 * x + l2 * y > 0.0 for x, y, di in zip(xs, ys, d, strict=True)]
    if not any(loaded):
        return None
    lam = _plane(xs, ys, k, d, loaded, target)
    if lam is None:
        return None
    l0, l1, l2 = lam
    comp = [di + l0 + l1 * x + l2 * y for x, y, di in zip(xs, ys, d, strict=True)]
    tol = 1e-12 * max(1.0, max(abs(c) for c in comp))
    f0 = f1 = f2 = 0.0
    f: list[float] = []
    for c, u, ki, x, y in zip(comp, loaded, k, xs, ys, strict=True):
        if u:
            if c < -tol:
                return None
            fi = ki * c if c > 0.0 else 0.0
            f0 += fi
            f1 += fi * x
            f2 += fi * y
            f.append(fi)
        elif c > tol:
            return None
        else:
            f.append(0.0)
    scale = max(abs(t0), abs(t1), abs(t2), 1e-9)
    if max(abs(f0 - t0), abs(f1 - t1), abs(f2 - t2)) > 1e-9 * scale:
        return None
    return f


def _plane(
    xs: list[float],
    ys: list[float],
    k: list[float],
    d: list[float],
    use: list[bool] | None,
    target: tuple[float, float, float],
) -> tuple[float, ...] | None:
    """The plane (a, b, c) balancing `target` on springs k pre-compressed by d, over the feet
    in `use` (all when None): sum_i k_i (d_i + a + b x_i + c y_i) (1, x_i, y_i) = target."""
    s = sx = sy = sxx = sxy = syy = r0 = r1 = r2 = 0.0
    for i, (x, y, ki, di) in enumerate(zip(xs, ys, k, d, strict=True)):
        if use is not None and not use[i]:
            continue
        kx, ky = ki * x, ki * y
        s += ki
        sx += kx
        sy += ky
        sxx += kx * x
        sxy += kx * y
        syy += ky * y
        kd = ki * di
        r0 += kd
        r1 += kd * x
        r2 += kd * y
    t0, t1, t2 = target
    return _solve3([[s, sx, sy], [sx, sxx, sxy], [sy, sxy, syy]], (t0 - r0, t1 - r1, t2 - r2))


def plane_fit(xs: list[float], ys: list[float], values: list[float]) -> tuple[float, ...] | None:
    """The least-squares plane a + b x + c y through `values` at the feet (xs, ys), in plain
    floats; None when the feet are in a line (the normal equations are singular)."""
    e0 = sum(values)
    e1 = sum(e * x for e, x in zip(values, xs, strict=True))
    e2 = sum(e * y for e, y in zip(values, ys, strict=True))
    n = len(xs)
    return _plane(xs, ys, [1.0] * n, [0.0] * n, None, (e0, e1, e2))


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
    loads = first_guess(xs, ys, [1.0] * len(xs), [0.0] * len(xs), (b0, b1, b2))
    if loads is None:
        return None
    for i, f in zip(free, loads, strict=True):
        out[i] = f
    return out


def force_gradients(com: np.ndarray, feet_xy: np.ndarray, weight: float) -> np.ndarray:
    """d f_i / d com (n x 2) for the set of feet loaded at `com`; unloaded feet get zeros."""
    feet = np.asarray(feet_xy, dtype=float)
    f = predicted_forces(com, feet, weight)
    loaded = f > 1e-9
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
