"""The features a collapse is decided on: their names, units and sets, and how a probe's
profile gives them.

The paper's four follow the authors' prior work (paper Sec. IV-C): the maximum probing force,
the foot displacement at that force, the displacement at the end of probing and the force at
the end of probing. Displacement is measured downward from where the foot first touched.

A fifth, `give_way`, is ours: how far the force fell below its own running peak while the
foot was still being driven down, as a fraction of that peak. A sound push rises as long as
the foot goes down; a patch that breaks under part of the foot while the ground beside it
catches the rest makes the force fall and rise again, which the four features cannot see
(`bt_probe.collapse.give_way`). It is taken on the samples as sensed: such a fall can last a
single sample (PyBullet, a balsa patch 4 mm inside its edge: 8 %, then rising again), which
any averaging would hide. Sensing noise makes falls by chance too; the SVM learns how much
from its training data, which has 0-1.5 N of it.

A dataset keeps all five (`FEATURE_NAMES`); a model is trained on one of `FEATURE_SETS`, and
its card names the features it takes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: The paper's four features, in the order a model of the "paper" set takes them.
PAPER_FEATURES = ("max_force", "disp_at_max_force", "end_disp", "end_force")
#: The largest fall of the pushing force below its running peak (fraction of the peak).
GIVE_WAY = "give_way"
#: Every feature a dataset row keeps, in CSV column order.
FEATURE_NAMES = (*PAPER_FEATURES, GIVE_WAY)
FEATURE_UNITS = ("N", "m", "m", "N", "1")
N_FEATURES = len(FEATURE_NAMES)
#: The feature sets a model can be trained on: the paper's four, or those and `give_way`.
FEATURE_SETS = {"paper": PAPER_FEATURES, "partial": FEATURE_NAMES}
#: The set the shipped model is trained on: give_way adds nothing to the SVM on the shipped
#: datasets, where the give-way rule already decides what it would (docs/classifier.md).
DEFAULT_FEATURE_SET = "paper"

#: Falls count once the running peak was at least this (N): a first touch wobbles by more.
FALL_MIN_PEAK = 10.0
#: ... and once the foot had touched this long ago (s): a foot that lands fast bounces first.
FALL_SETTLE = 0.1


def columns(names: Sequence[str]) -> list[int]:
    """Where each of `names` is among `FEATURE_NAMES` (ValueError naming an unknown one)."""
    out = []
    for n in names:
        if n not in FEATURE_NAMES:
            raise ValueError(f"unknown feature {n!r} (known: {', '.join(FEATURE_NAMES)})")
        out.append(FEATURE_NAMES.index(n))
    return out


def largest_fall(
    time: Sequence[float], force: Sequence[float], hold_start: float | None = None
) -> float:
    """The largest fall of the force below its running peak (since the touch), as a fraction
    of that peak, from `FALL_SETTLE` after the touch until `hold_start` (None: to the end);
    0 when the peak never reached `FALL_MIN_PEAK` there."""
    if not len(force):
        return 0.0
    t = np.asarray(time, dtype=float)
    f = np.asarray(force, dtype=float)
    peak = np.maximum.accumulate(f)  # from the touch: a fall soon after it still counts
    counted = (t >= t[0] + FALL_SETTLE) & (peak >= FALL_MIN_PEAK)
    if hold_start is not None:
        counted &= t <= hold_start
    if not counted.any():
        return 0.0
    return float(np.max((peak[counted] - f[counted]) / peak[counted]))


def features(
    force: Sequence[float],
    displacement: Sequence[float],
    time: Sequence[float] | None = None,
    hold_start: float | None = None,
) -> np.ndarray:
    """[max force N, displacement at max force m, end displacement m, end force N, give_way]
    of one probe's samples (zeros for a probe that never touched; give_way 0 without the
    samples' times)."""
    if not force:
        return np.zeros(N_FEATURES)
    f = np.asarray(force)
    d = np.asarray(displacement)
    k = int(np.argmax(f))
    fall = largest_fall(time, force, hold_start) if time is not None and len(time) else 0.0
    return np.array([f[k], d[k], d[-1], f[-1], fall])
