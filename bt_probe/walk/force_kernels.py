"""force_model's common case, compiled (numba): the spring split every control period.

`first_guess` here is force_model.first_guess operation for operation, on arrays: the plane
over every foot, then over the feet it loads, checked against the KKT conditions. It runs
every tick in the kinematic backend's contact model and in load levelling.
"""

from __future__ import annotations

import numba
import numpy as np

from bt_probe.model.sym3_kernel import solve_sym3


@numba.njit(cache=True, nogil=True)
def plane(
    xs: np.ndarray,
    ys: np.ndarray,
    k: np.ndarray,
    d: np.ndarray,
    use: np.ndarray,
    all_feet: bool,
    t0: float,
    t1: float,
    t2: float,
    out: np.ndarray,
) -> bool:
    """force_model._plane into `out` (a, b, c); False where its normal equations are singular."""
    s = sx = sy = sxx = sxy = syy = r0 = r1 = r2 = 0.0
    for i in range(xs.shape[0]):
        if not all_feet and not use[i]:
            continue
        x, y, ki, di = xs[i], ys[i], k[i], d[i]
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
    tiny = 1e-14 * abs(s * sxx * syy)
    return solve_sym3(s, sx, sy, sxx, sxy, syy, t0 - r0, t1 - r1, t2 - r2, tiny, out)


@numba.njit(cache=True, nogil=True)
def first_guess(
    xs: np.ndarray,
    ys: np.ndarray,
    k: np.ndarray,
    d: np.ndarray,
    t0: float,
    t1: float,
    t2: float,
    f: np.ndarray,
) -> bool:
    """force_model.first_guess into `f`; False to take the general path."""
    n = xs.shape[0]
    lam = np.empty(3)
    loaded = np.zeros(n, dtype=np.bool_)
    if not plane(xs, ys, k, d, loaded, True, t0, t1, t2, lam):
        return False
    anyload = False
    for i in range(n):
        loaded[i] = d[i] + lam[0] + lam[1] * xs[i] + lam[2] * ys[i] > 0.0
        anyload = anyload or loaded[i]
    if not anyload:
        return False
    if not plane(xs, ys, k, d, loaded, False, t0, t1, t2, lam):
        return False
    comp = np.empty(n)
    big = 0.0
    for i in range(n):
        comp[i] = d[i] + lam[0] + lam[1] * xs[i] + lam[2] * ys[i]
        big = max(big, abs(comp[i]))
    tol = 1e-12 * max(1.0, big)
    f0 = f1 = f2 = 0.0
    for i in range(n):
        c = comp[i]
        if loaded[i]:
            if c < -tol:
                return False
            fi = k[i] * c if c > 0.0 else 0.0
            f0 += fi
            f1 += fi * xs[i]
            f2 += fi * ys[i]
            f[i] = fi
        elif c > tol:
            return False
        else:
            f[i] = 0.0
    scale = max(abs(t0), abs(t1), abs(t2), 1e-9)
    return not max(abs(f0 - t0), abs(f1 - t1), abs(f2 - t2)) > 1e-9 * scale
