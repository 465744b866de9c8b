"""posing.pose_path compiled (numba): the gradient steps, the guard and the segment checks.

Operation for operation the plain-float form of posing's potentials and guard (module
docstring of `posing`), in the order the numpy code did them; an edge's distance is
n_x c_x + n_y c_y - offset in two roundings (numpy's matrix-vector product fused one of them).

Two rare things are Python's (`posing.pose_path` runs the kernel again until it has them):
the general equilibrium split where the first-guess plane is not the answer, and the
pseudo-inverse behind the force gradients of a set of loaded feet. The kernel stops with
NEED_LOADS or NEED_GRADIENTS and what it needs in the `Memo`; Python adds the answer to the memo
and starts the kernel again from the start, which, being deterministic, comes back to the same
point and goes on. A call has a few sets of loaded feet and seldom needs the general split.
(Numba's object mode would call Python in place, but its cached machine code crashes.)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from bt_probe.walk.force_kernels import first_guess

REACHED, STALLED, MAX_ITER, NEED_LOADS, NEED_GRADIENTS = 0, 1, 2, 3, 4
#: Iterations without getting closer to the goal before posing gives up (stalled).
PATIENCE = 50
#: Steps shorter than this (m) make no useful progress.
MIN_STEP = 1e-6
#: Halvings of a rejected step, and splits of a segment, before giving up on either.
HALVINGS = 12
SEGMENT_DEPTH = 12


class Problem(NamedTuple):
    """One posing problem as flat arrays: what `posing.PosingLimits` and `PosingGains` hold."""

    xs: np.ndarray  # support feet
    ys: np.ndarray
    feet: np.ndarray  # the same, n x 2 (for the Python paths)
    finite: np.ndarray  # which support feet have a force limit
    eff: np.ndarray  # their limits less the margin kept free
    weight: float
    disc_x: np.ndarray  # workspace discs
    disc_y: np.ndarray
    radii: np.ndarray
    min_margin: float
    has_both: bool  # support feet plus the still-standing ones
    both_xs: np.ndarray
    both_ys: np.ndarray
    both_feet: np.ndarray
    both_finite: np.ndarray
    both_eff: np.ndarray
    edge_nx: np.ndarray  # support polygon edges: inward normals, offsets
    edge_ny: np.ndarray
    edge_off: np.ndarray
    polygon: float  # gains
    polygon_range: float
    force: float
    force_range: float
    foottip: float
    foottip_onset: float


class Memo(NamedTuple):
    """What Python has answered for one call, kept across its reruns, and what is asked now."""

    grad_sets: np.ndarray  # (K, n) bool: sets of loaded support feet
    grad_vals: np.ndarray  # (K, n, 2): d f / d com for each
    load_keys: np.ndarray  # (L, 3): which feet (0: support, 1: with the standing), cx, cy
    load_vals: np.ndarray  # (L, n + standing): the loads there
    counts: np.ndarray  # (2,) int: gradient sets and loads kept
    asked: np.ndarray  # (3,): which feet, cx, cy of the loads asked for
    asked_set: np.ndarray  # (n,) bool: the set whose gradients are asked for


@numba.njit(cache=True, nogil=True)
def _loads(
    cx: float,
    cy: float,
    which: int,
    xs: np.ndarray,
    ys: np.ndarray,
    w: float,
    memo: Memo,
    out: np.ndarray,
) -> bool:
    """force_model.predicted_forces at (cx, cy) into `out`; False when the general split is
    needed and not in the memo (it is then asked for)."""
    n = xs.shape[0]
    if n == 0:
        return True
    if first_guess(xs, ys, np.ones(n), np.zeros(n), w * 1.0, w * cx, w * cy, out):
        return True
    keys = memo.load_keys
    for r in range(memo.counts[1]):
        if keys[r, 0] == which and keys[r, 1] == cx and keys[r, 2] == cy:
            out[:] = memo.load_vals[r, :n]
            return True
    memo.asked[0], memo.asked[1], memo.asked[2] = which, cx, cy
    return False


@numba.njit(cache=True, nogil=True)
def violations(
    p: Problem,
    cx: float,
    cy: float,
    memo: Memo,
    out: np.ndarray,
    sup: np.ndarray,
    both: np.ndarray,
) -> bool:
    """How far each constraint is violated at (cx, cy) (<= 0: satisfied), into `out`: the
    CoM margin, each support foot's load, each workspace disc, each foot's load with the
    still-standing feet; the loads themselves into `sup` and `both`. False: loads asked for."""
    m = p.edge_off.shape[0]
    if m:
        low = np.inf
        for j in range(m):
            d = p.edge_nx[j] * cx + p.edge_ny[j] * cy - p.edge_off[j]
            if d < low or math.isnan(d):
                low = d
        out[0] = p.min_margin - low
    else:
        out[0] = p.min_margin + np.inf
    n = p.xs.shape[0]
    if not _loads(cx, cy, 0, p.xs, p.ys, p.weight, memo, sup):
        return False
    for i in range(n):
        out[1 + i] = sup[i] - p.eff[i] if p.finite[i] else -1.0
    q = p.radii.shape[0]
    for j in range(q):
        dx, dy = p.disc_x[j] - cx, p.disc_y[j] - cy
        out[1 + n + j] = math.sqrt(dx * dx + dy * dy) - p.radii[j]
    if p.has_both:
        if not _loads(cx, cy, 1, p.both_xs, p.both_ys, p.weight, memo, both):
            return False
        for i in range(p.both_xs.shape[0]):
            out[1 + n + q + i] = both[i] - p.both_eff[i] if p.both_finite[i] else -1.0
    return True


def violation_count(p: Problem) -> int:
    """The length of `violations`' vector."""
    return 1 + p.xs.shape[0] + p.radii.shape[0] + (p.both_xs.shape[0] if p.has_both else 0)


@numba.njit(cache=True, nogil=True)
def _no_worse(v: np.ndarray, bound: np.ndarray) -> bool:
    """Every constraint satisfied, or no worse than `bound`."""
    for i in range(v.shape[0]):  # noqa: SIM110 (numba compiles no generator expressions)
        if not (v[i] <= 1e-12 or v[i] <= bound[i] + 1e-12):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _same_sets(sa: np.ndarray, sb: np.ndarray, ba: np.ndarray, bb: np.ndarray) -> bool:
    """The same feet loaded at both ends, with and without the still-standing feet."""
    for i in range(sa.shape[0]):
        if (sa[i] > 0.0) != (sb[i] > 0.0):
            return False
    for i in range(ba.shape[0]):  # noqa: SIM110 (numba compiles no generator expressions)
        if (ba[i] > 0.0) != (bb[i] > 0.0):
            return False
    return True


#: `_segment_safe`'s answers.
_UNSAFE, _SAFE, _ASKED = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _segment_safe(
    p: Problem,
    memo: Memo,
    ax: float,
    ay: float,
    bx: float,
    by: float,
    va: np.ndarray,
    vb: np.ndarray,
    sa: np.ndarray,
    sb: np.ndarray,
    ba: np.ndarray,
    bb: np.ndarray,
) -> int:
    """Whether the straight segment a-b keeps every constraint satisfied or no worse: its ends
    decide while the same feet stay loaded (loads are linear then); otherwise it is halved,
    left half first, down to SEGMENT_DEPTH. Depth first on a stack, not by recursion (numba's
    cached recursive functions crash): the midpoint of a piece at depth d is kept in slot
    2 + d, which only the pieces inside its left half, deeper, could touch."""
    if _same_sets(sa, sb, ba, bb):
        return _SAFE
    slots = 2 + SEGMENT_DEPTH
    x, y = np.empty(slots), np.empty(slots)
    v = np.empty((slots, va.shape[0]))
    s, b = np.empty((slots, sa.shape[0])), np.empty((slots, ba.shape[0]))
    x[0], y[0], v[0], s[0], b[0] = ax, ay, va, sa, ba
    x[1], y[1], v[1], s[1], b[1] = bx, by, vb, sb, bb
    bound = np.empty(va.shape[0])
    stack = np.empty((2 * slots, 3), dtype=np.int64)
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, 1, 0
    top = 1
    while top:
        top -= 1
        i, j, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        if depth >= SEGMENT_DEPTH or _same_sets(s[i], s[j], b[i], b[j]):
            continue
        m = 2 + depth
        x[m], y[m] = 0.5 * (x[i] + x[j]), 0.5 * (y[i] + y[j])
        if not violations(p, x[m], y[m], memo, v[m], s[m], b[m]):
            return _ASKED
        for k in range(va.shape[0]):
            hi, lo = v[i, k], v[j, k]
            bound[k] = hi if (hi >= lo or math.isnan(hi)) else lo
        if not _no_worse(v[m], bound):
            return _UNSAFE
        stack[top, 0], stack[top, 1], stack[top, 2] = m, j, depth + 1
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = i, m, depth + 1
        top += 2
    return _SAFE


@numba.njit(cache=True, nogil=True)
def _gradients(sup: np.ndarray, memo: Memo) -> int:
    """The memo's row of d f / d com for the feet loaded (> 1e-9 N) in `sup`; -1 once it has
    asked for them."""
    n = sup.shape[0]
    loaded = memo.asked_set
    for i in range(n):
        loaded[i] = sup[i] > 1e-9
    for r in range(memo.counts[0]):
        if np.all(memo.grad_sets[r] == loaded):
            return r
    return -1


@numba.njit(cache=True, nogil=True)
def _phi(
    p: Problem, memo: Memo, cx: float, cy: float, gx: float, gy: float, sup: np.ndarray
) -> tuple[bool, float, float]:
    """Phi at c: the sum of the four potentials' negative gradients (goal g); False first
    when it has asked for gradients."""
    px, py = gx - cx, gy - cy
    m = p.edge_off.shape[0]
    if m:
        reach = p.polygon_range + p.min_margin
        sx = sy = 0.0
        for j in range(m):
            d = p.edge_nx[j] * cx + p.edge_ny[j] * cy - p.edge_off[j]
            push = reach - d
            push = push if push > 0.0 else 0.0
            if j == 0:
                sx, sy = push * p.edge_nx[j], push * p.edge_ny[j]
            else:
                sx += push * p.edge_nx[j]
                sy += push * p.edge_ny[j]
        px, py = px + p.polygon * sx, py + p.polygon * sy
    n = p.xs.shape[0]
    limited = False
    for i in range(n):
        limited = limited or p.finite[i]
    if not limited:
        return True, px, py
    row = _gradients(sup, memo)
    if row < 0:
        return False, px, py
    g = memo.grad_vals[row]
    for i in range(n):
        if not p.finite[i]:
            continue
        g0, g1 = g[i, 0], g[i, 1]
        gn = math.sqrt(g0 * g0 + g1 * g1)
        eff, load = p.eff[i], sup[i]
        if gn > 1e-12:
            d = (eff - load) / gn
            gap = p.force_range - d
            t = p.force * (gap if gap > 0.0 else 0.0)
            px, py = px - t * g0 / gn, py - t * g1 / gn
        frac = load / eff if eff > 0 else np.inf
        if frac > p.foottip_onset:
            ax, ay = cx - p.xs[i], cy - p.ys[i]
            dist = math.sqrt(ax * ax + ay * ay)
            if dist > 1e-9:
                level = (frac - p.foottip_onset) / (1.0 - p.foottip_onset)
                level = level if level < 1.0 else 1.0
                t = p.foottip * level
                px, py = px + t * ax / dist, py + t * ay / dist
    return True, px, py


@numba.njit(cache=True, nogil=True)
def pose_path(
    p: Problem,
    memo: Memo,
    start_x: float,
    start_y: float,
    goal_x: float,
    goal_y: float,
    step: float,
    tol: float,
    max_iter: int,
    nv: int,
    points: np.ndarray,
) -> tuple[int, int]:
    """CoM waypoints into `points` ((max_iter + 1) x 2); returns how many and REACHED, STALLED
    or MAX_ITER, or NEED_LOADS / NEED_GRADIENTS (then run it again with the answer in `memo`).
    `nv` is `violation_count(p)`."""
    n, nb = p.xs.shape[0], p.both_xs.shape[0] if p.has_both else 0
    cx, cy = start_x, start_y
    points[0, 0], points[0, 1] = cx, cy
    count = 1
    viol, sup, both = np.empty(nv), np.empty(n), np.empty(nb)
    if not violations(p, cx, cy, memo, viol, sup, both):
        return count, NEED_LOADS
    cand_viol, cand_sup, cand_both = np.empty(nv), np.empty(n), np.empty(nb)
    k = step
    prev_x = prev_y = 0.0
    dx, dy = goal_x - cx, goal_y - cy
    best, since_best = math.sqrt(dx * dx + dy * dy), 0
    for _ in range(max_iter):
        dx, dy = goal_x - cx, goal_y - cy
        distance = math.sqrt(dx * dx + dy * dy)
        if distance <= tol:
            return count, REACHED
        if distance < best - 1e-6:
            best, since_best = distance, 0
        else:
            since_best += 1
            if since_best > PATIENCE:
                return count, STALLED
        have, phx, phy = _phi(p, memo, cx, cy, goal_x, goal_y, sup)
        if not have:
            return count, NEED_GRADIENTS
        norm = math.sqrt(phx * phx + phy * phy)
        if norm > k:
            scale = k / norm
            sx, sy = phx * scale, phy * scale
        else:
            sx, sy = phx, phy
        if sx * prev_x + sy * prev_y < 0.0:
            # attraction and a repulsion fighting across a wall: shrink K, do not zigzag
            k *= 0.5
            sx, sy = sx * 0.5, sy * 0.5
        accepted = False
        for _halving in range(HALVINGS):
            if math.sqrt(sx * sx + sy * sy) < MIN_STEP:
                break
            ex, ey = cx + sx, cy + sy
            if not violations(p, ex, ey, memo, cand_viol, cand_sup, cand_both):
                return count, NEED_LOADS
            if _no_worse(cand_viol, viol):
                safe = _segment_safe(
                    p, memo, cx, cy, ex, ey, viol, cand_viol, sup, cand_sup, both, cand_both
                )
                if safe == _ASKED:
                    return count, NEED_LOADS
                if safe == _SAFE:
                    accepted = True
                    break
            sx, sy = sx * 0.5, sy * 0.5
        if not accepted:
            return count, STALLED
        cx, cy, prev_x, prev_y = ex, ey, sx, sy
        viol, cand_viol = cand_viol, viol
        sup, cand_sup = cand_sup, sup
        both, cand_both = cand_both, both
        points[count, 0], points[count, 1] = cx, cy
        count += 1
    return count, MAX_ITER
