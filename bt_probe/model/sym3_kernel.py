"""A symmetric 3 x 3 linear solve by cofactors, compiled (numba): the kernels' one small
system (the DLS step, the foot force, the spring plane), written once."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def solve_sym3(
    a: float,
    b: float,
    c: float,
    d: float,
    f: float,
    g: float,
    r0: float,
    r1: float,
    r2: float,
    tiny: float,
    out: np.ndarray,
) -> bool:
    """x with [[a, b, c], [b, d, f], [c, f, g]] x = r, into `out` (3); False, `out` untouched,
    when the determinant is not above `tiny` in magnitude (or is not a number)."""
    c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
    c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    if not abs(det) > tiny:
        return False
    out[0] = (c00 * r0 + c01 * r1 + c02 * r2) / det
    out[1] = (c01 * r0 + c11 * r1 + c12 * r2) / det
    out[2] = (c02 * r0 + c12 * r1 + c22 * r2) / det
    return True
