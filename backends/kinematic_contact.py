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
    region: np.ndarray,
    solid: np.ndarray,
    k: np.ndarray,
) -> None:
    """Per foot (world `feet`, n x 3): the region under it (-1: none; the first region that
    holds it, low edges included), whether solid ground is under it, and the stiffness of leg
    and ground in series (into `region`, `solid`, `k`)."""
    for i in range(feet.shape[0]):
        px, py = feet[i, 0], feet[i, 1]
        r = -1
        for j in range(bounds.shape[0]):
            if (
                px >= bounds[j, 0]
                and px < bounds[j, 2]
                and py >= bounds[j, 1]
                and py < bounds[j, 3]
            ):
                r = j
                break
        region[i] = r
        solid[i] = px >= 0.0 and px <= length and py >= -half_width and py <= half_width
        kg = surface_k
        if r >= 0:
            kg = region_k[r]
            if collapsed[r]:
                solid[i] = False
        k[i] = 1.0 / (1.0 / leg_k + 1.0 / kg)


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
    loads: np.ndarray, region: np.ndarray, collapsed: np.ndarray, strength: np.ndarray
) -> int:
    """The first loaded foot whose intact patch its load exceeds the strength of; -1: none."""
    for i in range(loads.shape[0]):
        r = region[i]
        if loads[i] > 0.0 and r >= 0 and not collapsed[r] and not loads[i] <= strength[r]:
            return i
    return -1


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
