"""geometry.stability_margin compiled (numba): the walk measures it every control period.

Operation for operation geometry's scalar code: Andrew's monotone chain over the support
points (exact duplicates dropped, near-collinear points within `HULL_REL_TOL` of the extent
dropped), then the signed distance from the CoM to the hull.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _turns_left(
    ox: float, oy: float, ax: float, ay: float, px: float, py: float, tol: float
) -> bool:
    bx, by = px - ox, py - oy
    return not (ax - ox) * by - (ay - oy) * bx <= tol * math.hypot(bx, by)


@numba.njit(cache=True, nogil=True)
def _chain(
    sx: np.ndarray, sy: np.ndarray, order: np.ndarray, tol: float, hx: np.ndarray, hy: np.ndarray
) -> int:
    """One monotone chain over the points in `order`, into hx, hy; returns its length."""
    m = 0
    for j in order:
        px, py = sx[j], sy[j]
        while m >= 2 and not _turns_left(hx[m - 2], hy[m - 2], hx[m - 1], hy[m - 1], px, py, tol):
            m -= 1
        hx[m], hy[m] = px, py
        m += 1
    return m


@numba.njit(cache=True, nogil=True)
def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    wx, wy = px - ax, py - ay
    ee = ex * ex + ey * ey
    s = min(max((wx * ex + wy * ey) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
    return math.hypot(wx - s * ex, wy - s * ey)


@numba.njit(cache=True, nogil=True)
def margin(px: float, py: float, xs: np.ndarray, ys: np.ndarray, rel_tol: float) -> float:
    """Signed distance from (px, py) to the hull of the points (xs, ys): geometry's rules."""
    n = xs.shape[0]
    # sorted unique points, by x then y
    sx, sy = np.empty(n), np.empty(n)
    k = 0
    for i in range(n):
        x, y = xs[i], ys[i]
        dup = False
        for j in range(k):
            if sx[j] == x and sy[j] == y:
                dup = True
                break
        if dup:
            continue
        j = k
        while j > 0 and (sx[j - 1] > x or (sx[j - 1] == x and sy[j - 1] > y)):
            sx[j], sy[j] = sx[j - 1], sy[j - 1]
            j -= 1
        sx[j], sy[j] = x, y
        k += 1
    if k == 0:
        return -math.inf
    if k == 1:
        return -math.hypot(px - sx[0], py - sy[0])
    ymin, ymax = sy[0], sy[0]
    for i in range(k):
        ymin, ymax = min(ymin, sy[i]), max(ymax, sy[i])
    tol = rel_tol * max(sx[k - 1] - sx[0], ymax - ymin)
    lx, ly, ux, uy = np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    nl = _chain(sx, sy, np.arange(k), tol, lx, ly)
    nu = _chain(sx, sy, np.arange(k - 1, -1, -1), tol, ux, uy)
    h = nl - 1 + nu - 1
    hx, hy = np.empty(h), np.empty(h)
    hx[: nl - 1], hy[: nl - 1] = lx[: nl - 1], ly[: nl - 1]
    hx[nl - 1 :], hy[nl - 1 :] = ux[: nu - 1], uy[: nu - 1]
    if h == 1:
        return -math.hypot(px - hx[0], py - hy[0])
    if h >= 3:
        slack = math.inf
        for i in range(h):
            ax, ay = hx[i], hy[i]
            bx, by = hx[(i + 1) % h], hy[(i + 1) % h]
            ex, ey = bx - ax, by - ay
            slack = min(slack, (ex * (py - ay) - ey * (px - ax)) / math.hypot(ex, ey))
        if slack >= 0.0:
            return slack
        best = math.inf
        for i in range(h):
            j = (i + 1) % h
            best = min(best, _segment_distance(px, py, hx[i], hy[i], hx[j], hy[j]))
        return -best
    return -_segment_distance(px, py, hx[0], hy[0], hx[1], hy[1])
