"""Partial support: ground that gave way under a push and then caught the foot again.

A foot that lands across a patch's edge breaks the patch and comes to rest on the sound
ground beside it: the force rises, falls as the patch gives way, and rises again on the edge.
The four features (peak force, displacements, end force) of such a push look like a sound
one's, so the SVM calls it held. This rule looks at the force over time instead: after the
foot touched, the force fell below `GIVE_WAY_FRACTION` of the largest force so far, once that
was at least `GIVE_WAY_MIN_PEAK`. A push on sound ground rises and holds; nothing makes its
force halve.
"""

from __future__ import annotations

from bt_probe.collapse.profile import ProbeProfile

#: The force fell below this fraction of its running peak: the ground under the foot gave way.
GIVE_WAY_FRACTION = 0.5
#: ... once the peak was at least this (N), well above the first touch's noise.
GIVE_WAY_MIN_PEAK = 5.0


def gave_way(profile: ProbeProfile) -> bool:
    """Whether the ground gave way under the push at some moment, whatever came after."""
    peak = 0.0
    for f in profile.force:
        if peak >= GIVE_WAY_MIN_PEAK and f < GIVE_WAY_FRACTION * peak:
            return True
        peak = max(peak, f)
    return False
