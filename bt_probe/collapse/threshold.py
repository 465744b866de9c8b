"""The threshold rule: a collapse decided from the profile's shape, without a model."""

from __future__ import annotations

from bt_probe.collapse.profile import Decision, ProbeProfile


class ThresholdDetector:
    """Collapse when the force falls away from its peak or the foot sinks on after the peak.

    A sound foothold holds its load to the end of the probe and stops moving once it carries
    the peak; a collapsing one loses load and lets the foot drop. Also collapse when the peak
    itself is negligible (nothing to push on). The SVM is the default detector; this rule is
    the `detector="threshold"` option and the reference the tests compare with.
    """

    name = "threshold"

    def __init__(
        self, force_drop: float = 0.5, sink_after_peak: float = 0.01, min_force: float = 5.0
    ) -> None:
        self.force_drop = force_drop
        self.sink_after_peak = sink_after_peak
        self.min_force = min_force

    def decide(self, profile: ProbeProfile) -> Decision:
        every = profile.features()
        fmax, d_at_max, d_end, f_end = every[:4]
        collapsed = bool(
            fmax < self.min_force
            or f_end < self.force_drop * fmax
            or d_end - d_at_max > self.sink_after_peak
        )
        return Decision(collapsed, tuple(float(v) for v in every), None, self.name)
