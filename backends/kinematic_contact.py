"""The ideal robot's contact model for one period, compiled (numba): which region each foot
stands on, which feet have solid ground, their spring stiffness, the spring split's common
case, the first patch loaded past its strength, and the fall checks. Operation for operation
KinematicBackend's numpy code; what needs the general solver or a message stays there.
"""

from __future__ import annotations

import numba
import numpy as np

from bt_probe.walk.force_kernels import first_guess
from bt_probe.walk.margin_kernel import margin

#: How a foot touches the ground (`ground`'s `mode`): not at all; under its centre only; on an
#: edge's corner only (over a hole); under its centre and on the edge's corner beside it.
NONE, CENTRE, EDGE, BOTH = 0, 1, 2, 3
#: A point this far (m) across an edge is on its far side (the regions' low edges belong to
#: them, high edges do not).
_ACROSS = 1e-9


@numba.njit(cache=True, nogil=True)
def _cell(
    px: float, py: float, bounds: np.ndarray, length: float, half_width: float
) -> tuple[bool, int]:
    """Whether (px, py) is on the platform, and the first region holding it (-1: none)."""
    on = px >= 0.0 and px <= length and py >= -half_width and py <= half_width
    for j in range(bounds.shape[0]):
        if bounds[j, 0] <= px < bounds[j, 2] and bounds[j, 1] <= py < bounds[j, 3]:
            return on, j
    return on, -1


@numba.njit(cache=True, nogil=True)
def _series(leg_k: float, ground_k: float) -> float:
    return 1.0 / (1.0 / leg_k + 1.0 / ground_k)


@numba.njit(cache=True, nogil=True)
def ground(
    feet: np.ndarray,
    bounds: np.ndarray,
    collapsed: np.ndarray,
    region_k: np.ndarray,
    surface_k: float,
    length: float,
    half_width: float,
    leg_k: float,
    radius: float,
    catch: float,
    compression: np.ndarray,
    region: np.ndarray,
    solid: np.ndarray,
    k: np.ndarray,
    offset: np.ndarray,
    edge_region: np.ndarray,
    edge: np.ndarray,
    mode: np.ndarray,
) -> None:
    """Per foot (world `feet`, n x 3, a sphere of `radius`; `bt_probe.model.foot_contact`):

    - `region`: the region under its centre (-1: none; the first that holds it, low edges
      included); `solid`: whether any ground holds it;
    - the nearest ground of another kind within `radius` across an edge of the centre's cell
      (over a hole: within `catch`): `edge_region` (-1: the panel), and `edge` = (that
      contact's stiffness, leg and ground in series; the drop the sphere sinks before it
      touches);
    - one linear spring for the foot at its `compression` (how far it is squeezed, m: the
      commanded depth plus the body's settling, as the last solve found it): stiffness `k`
      and `offset`, the load being k (depth - offset + settling); `mode` says which contacts
      carry it (NONE, CENTRE, EDGE, BOTH). Two contacts act in parallel, each the leg in
      series with its ground, as PyBullet combines a contact's stiffness from the foot's (the
      leg's) and the ground's.
    """
    for i in range(feet.shape[0]):
        px, py = feet[i, 0], feet[i, 1]
        on, r = _cell(px, py, bounds, length, half_width)
        region[i] = r
        centre = on and not (r >= 0 and collapsed[r])
        kc = surface_k if r < 0 else region_k[r]
        best, ks, er = np.inf, 0.0, -1
        if r >= 0:  # across the nearest edge of the region under the centre
            x0, y0, x1, y1 = bounds[r, 0], bounds[r, 1], bounds[r, 2], bounds[r, 3]
            sides = (
                (px - x0, x0 - _ACROSS, py), (x1 - px, x1 + _ACROSS, py),
                (py - y0, px, y0 - _ACROSS), (y1 - py, px, y1 + _ACROSS),
            )  # fmt: skip
            for d, qx, qy in sides:
                q_on, q = _cell(qx, qy, bounds, length, half_width)
                if d < best and q_on and q != r and not (q >= 0 and collapsed[q]):
                    best, ks, er = d, surface_k if q < 0 else region_k[q], q
        else:  # on the panel or off the platform: the nearest intact region, or the platform
            for j in range(bounds.shape[0]):
                if collapsed[j]:
                    continue
                qx = min(max(px, bounds[j, 0]), bounds[j, 2] - _ACROSS)
                qy = min(max(py, bounds[j, 1]), bounds[j, 3] - _ACROSS)
                d = np.hypot(px - qx, py - qy)
                q_on, q = _cell(qx, qy, bounds, length, half_width)
                if d < best and q_on and q == j:
                    best, ks, er = d, region_k[j], j
            if not on:
                qx, qy = min(max(px, 0.0), length), min(max(py, -half_width), half_width)
                d = np.hypot(px - qx, py - qy)
                q_on, q = _cell(qx, qy, bounds, length, half_width)
                if d < best and not (q >= 0 and collapsed[q]):
                    best, ks, er = d, surface_k if q < 0 else region_k[q], q
        reach = radius if centre else catch
        has_edge = best < reach
        h = radius - np.sqrt(radius * radius - min(best, radius) ** 2) if has_edge else 0.0
        edge_region[i] = er if has_edge else -1
        edge[i, 1] = h
        solid[i] = centre or has_edge
        kc_leg, ks_leg = _series(leg_k, kc), _series(leg_k, ks) if has_edge else 0.0
        edge[i, 0] = ks_leg
        offset[i] = 0.0
        mode[i] = NONE
        k[i] = _series(leg_k, surface_k)
        if centre and has_edge and compression[i] > h:
            # sunk past the edge drop: both carry it, in parallel
            k[i], offset[i], mode[i] = kc_leg + ks_leg, ks_leg * h / (kc_leg + ks_leg), BOTH
        elif centre:
            k[i], mode[i] = kc_leg, CENTRE
        elif has_edge:
            k[i], offset[i], mode[i] = ks_leg, h, EDGE


@numba.njit(cache=True, nogil=True)
def region_loads(
    loads: np.ndarray, region_k: np.ndarray, surface_k: float, leg_k: float,
    region: np.ndarray, edge: np.ndarray, mode: np.ndarray, centre_load: np.ndarray,
    edge_load: np.ndarray,
) -> None:  # fmt: skip
    """Each foot's load split between the ground under its centre and the edge beside it
    (into `centre_load`, `edge_load`): in parallel, by how far the foot is squeezed."""
    for i in range(loads.shape[0]):
        f = loads[i]
        centre_load[i], edge_load[i] = 0.0, 0.0
        if mode[i] == CENTRE:
            centre_load[i] = f
        elif mode[i] == EDGE:
            edge_load[i] = f
        elif mode[i] == BOTH:
            r = region[i]
            kc = _series(leg_k, surface_k if r < 0 else region_k[r])
            ks, h = edge[i, 0], edge[i, 1]
            squeeze = (f + ks * h) / (kc + ks)
            centre_load[i] = min(max(kc * squeeze, 0.0), f)
            edge_load[i] = f - centre_load[i]


@numba.njit(cache=True, nogil=True)
def spring_split(
    feet: np.ndarray, k: np.ndarray, solid: np.ndarray, cx: float, cy: float, weight: float,
    loads: np.ndarray,
) -> bool:  # fmt: skip
    """The spring split's common case into `loads` (0 off solid ground); False when the
    general solver is needed. A foot's pre-compression is its depth below the surface."""
    idx = np.flatnonzero(solid)
    loads[:] = 0.0
    if idx.shape[0] == 0:
        return True
    m = idx.shape[0]
    xs, ys, ks, ds = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for a in range(m):
        i = idx[a]
        xs[a], ys[a], ks[a], ds[a] = feet[i, 0], feet[i, 1], k[i], -feet[i, 2]
    f = np.empty(m)
    if not first_guess(xs, ys, ks, ds, weight * 1.0, weight * cx, weight * cy, f):
        return False
    for a in range(m):
        loads[idx[a]] = f[a]
    return True


@numba.njit(cache=True, nogil=True)
def first_breaking(
    centre_load: np.ndarray, edge_load: np.ndarray, region: np.ndarray,
    edge_region: np.ndarray, collapsed: np.ndarray, strength: np.ndarray,
) -> tuple[int, int]:  # fmt: skip
    """The first foot loading an intact patch past its strength, under its centre or beside
    it, and that patch: (foot, region), or (-1, -1) when none."""
    for i in range(centre_load.shape[0]):
        r = region[i]
        if (
            centre_load[i] > 0.0
            and r >= 0
            and not collapsed[r]
            and not centre_load[i] <= strength[r]
        ):
            return i, r
        e = edge_region[i]
        if edge_load[i] > 0.0 and e >= 0 and not collapsed[e] and not edge_load[i] <= strength[e]:
            return i, e
    return -1, -1


@numba.njit(cache=True, nogil=True)
def fall(
    feet: np.ndarray,
    solid: np.ndarray,
    loads: np.ndarray,
    unsupported_for: np.ndarray,
    period: float,
    cx: float,
    cy: float,
    stand_band: float,
    stand_time: float,
    hull_tol: float,
) -> int:
    """The fall checks: updates `unsupported_for` (s each foot has stood where nothing holds
    it); returns the foot that stood there `stand_time` or more, -2 when the CoM is outside
    the loaded feet (or fewer than three carry load), -1 when the robot stands."""
    n = feet.shape[0]
    for i in range(n):
        unsupported = abs(feet[i, 2]) <= stand_band and not solid[i]
        unsupported_for[i] = unsupported_for[i] + period if unsupported else 0.0
    worst = 0
    for i in range(1, n):
        if unsupported_for[i] > unsupported_for[worst]:
            worst = i
    if unsupported_for[worst] >= stand_time:
        return worst
    m = 0
    for i in range(n):
        if loads[i] > 1e-6:
            m += 1
    if m < 3:
        return -2
    xs, ys = np.empty(m), np.empty(m)
    a = 0
    for i in range(n):
        if loads[i] > 1e-6:
            xs[a], ys[a] = feet[i, 0], feet[i, 1]
            a += 1
    return -2 if margin(cx, cy, xs, ys, hull_tol) < 0.0 else -1
