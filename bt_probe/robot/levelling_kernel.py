"""Robot._level_loads' common case, compiled (numba): every control period with four or more
feet down. Operation for operation the Python code (predicted split by force_model's first
guess, the redistributing part of the load error, the clipped height step); a case it cannot
finish (the split or the plane fit needs force_model's general solver) is handed back.
"""

from __future__ import annotations

import numba
import numpy as np

from bt_probe.walk.force_kernels import first_guess, plane


@numba.njit(cache=True, nogil=True)
def level_step(
    feet_xy: np.ndarray,
    stance: np.ndarray,
    loads: np.ndarray,
    cx: float,
    cy: float,
    weight: float,
    contact_force: float,
    gain: float,
    stiffness: float,
    limit: float,
    level: np.ndarray,
) -> bool:
    """One period's levelling step into `level` (per foot, m); False, with `level` untouched,
    when the general solvers are needed. Only called with four or more stance feet."""
    n = feet_xy.shape[0]
    st = np.flatnonzero(stance)
    m = st.shape[0]
    # the feet that share the weight: stance feet, then touching swing feet with known loads
    b0, b1, b2 = weight * 1.0, weight * cx, weight * cy
    for j in range(n):
        if not stance[j] and loads[j] >= contact_force:
            f = max(loads[j], 0.0)
            b0, b1, b2 = b0 - f * 1.0, b1 - f * feet_xy[j, 0], b2 - f * feet_xy[j, 1]
    xs = np.empty(m)
    ys = np.empty(m)
    for a in range(m):
        xs[a], ys[a] = feet_xy[st[a], 0], feet_xy[st[a], 1]
    predicted = np.empty(m)
    if not first_guess(xs, ys, np.ones(m), np.zeros(m), b0, b1, b2, predicted):
        return False
    error = np.empty(m)
    e0 = e1 = e2 = 0.0
    for a in range(m):
        error[a] = loads[st[a]] - predicted[a]
        e = error[a]
        e0, e1, e2 = e0 + e, e1 + e * xs[a], e2 + e * ys[a]
    lam = np.empty(3)
    if not plane(xs, ys, np.ones(m), np.zeros(m), stance, True, e0, e1, e2, lam):
        return False
    for a in range(m):
        i = st[a]
        red = error[a] - (lam[0] + lam[1] * xs[a] + lam[2] * ys[a])
        step = gain * red / stiffness
        if loads[i] < contact_force:
            step = max(step, 0.0)
        level[i] = min(max(level[i] + step, -limit), limit)
    return True
