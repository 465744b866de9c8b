"""The four features a collapse is decided on: their names, units and count, and how a
probe's profile gives them.

They follow the authors' prior work (paper Sec. IV-C): the maximum probing force, the foot
displacement at that force, the displacement at the end of probing and the force at the end
of probing. Displacement is measured downward from where the foot first touched.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

FEATURE_NAMES = ("max_force", "disp_at_max_force", "end_disp", "end_force")
FEATURE_UNITS = ("N", "m", "m", "N")
N_FEATURES = len(FEATURE_NAMES)


def features(force: Sequence[float], displacement: Sequence[float]) -> np.ndarray:
    """[max force N, displacement at max force m, end displacement m, end force N] of one
    probe's samples (zeros for a probe that never touched)."""
    if not force:
        return np.zeros(N_FEATURES)
    f = np.asarray(force)
    d = np.asarray(displacement)
    k = int(np.argmax(f))
    return np.array([f[k], d[k], d[-1], f[-1]])
