"""Partial support: ground that gave way under a push and then caught the foot again.

A foot that lands across a patch's edge breaks the patch and comes to rest on the sound
ground beside it: the force rises, falls as the patch gives way, and rises again on the edge.
The four features (peak force, displacements, end force) of such a push look like a sound
one's, so the SVM calls it held. This rule looks at the force over time instead, and finds
either of two things:

- after the foot touched, the force fell below `GIVE_WAY_FRACTION` of the largest force so
  far, once that was at least `GIVE_WAY_MIN_PEAK`: the patch gave way and the foot dropped
  before the edge caught it;
- while the foot was still being driven down (before `ProbeProfile.hold_start`), the force
  fell from one sample to the next by more than `PUSH_DROP_FRACTION` of the largest force so
  far, once that was at least `PUSH_DROP_MIN_PEAK` and the foot had been on the ground for
  `PUSH_DROP_SETTLE`: a patch under part of the foot broke while the edge's corner held the
  rest (a sphere foot a few millimetres inside a patch).

On sound ground a push rises as long as the foot is driven down (PyBullet: one-sample dips of
2 % at most), and nothing makes its force halve; it sags by about 6 % only once the foot
stops, at the hold, which the second rule does not look at.

A sensed force with noise (`ProbeProfile.noise`, N per sample: a real robot's servo
currents) falls from one sample to the next by chance: with 1 N of noise the bare rules call
a quarter of sound pushes given way. Each fall must then also be more than `NOISE_Z` times
the noise of a difference of two samples (√2 · noise), so that chance alone almost never
makes one (under 1e-6 a sample); a break smaller than that cannot be told from noise, and
is left to the SVM, trained on features with noise. Exact sensing (the simulators) keeps
the bare rules.
"""

from __future__ import annotations

import math

from bt_probe.collapse.features import FALL_MIN_PEAK, FALL_SETTLE
from bt_probe.collapse.profile import ProbeProfile

#: The force fell below this fraction of its running peak: the ground under the foot gave way.
GIVE_WAY_FRACTION = 0.5
#: ... once the peak was at least this (N), well above the first touch's noise.
GIVE_WAY_MIN_PEAK = 5.0
#: While the foot is driven down, a one-sample fall of more than this fraction of the running
#: peak: part of the ground under it broke (PyBullet's sound pushes dip 2 % at most; a balsa
#: patch breaking 4 mm inside its edge, 8 %).
PUSH_DROP_FRACTION = 0.05
#: ... once the peak was at least this (N): a first touch wobbles by more.
PUSH_DROP_MIN_PEAK = FALL_MIN_PEAK
#: ... and once the foot had touched this long ago (s): a foot that lands at the spot speed
#: (5 cm/s) bounces first (PyBullet, wood: a 5.4 % fall at 12.7 N two samples, 0.04 s, after
#: the touch, which stopped a sound walk).
PUSH_DROP_SETTLE = FALL_SETTLE
#: A fall counts only beyond this many standard deviations of a two-sample difference of the
#: sensing noise (a Gaussian beyond 5 sigma: 3e-7 a sample).
NOISE_Z = 5.0


def gave_way(profile: ProbeProfile) -> bool:
    """Whether the ground gave way under the push at some moment, whatever came after."""
    peak = 0.0
    pushing_until = profile.hold_start
    previous: float | None = None
    settled = profile.time[0] + PUSH_DROP_SETTLE if profile.time else 0.0
    chance = NOISE_Z * math.sqrt(2.0) * profile.noise  # a fall noise alone may make (N)
    for t, f in zip(profile.time, profile.force, strict=True):
        if peak >= GIVE_WAY_MIN_PEAK and f < GIVE_WAY_FRACTION * peak - chance:
            return True
        pushing = pushing_until is not None and t <= pushing_until
        if (
            pushing
            and t >= settled
            and previous is not None
            and peak >= PUSH_DROP_MIN_PEAK
            and previous - f > max(PUSH_DROP_FRACTION * peak, chance)
        ):
            return True
        peak = max(peak, f)
        previous = f
    return False
