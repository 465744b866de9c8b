"""A probe's force/displacement record and the four features collapse detection uses.

The features follow the authors' prior work (paper Sec. IV-C): the maximum probing force, the
foot displacement at that force, the displacement at the end of probing and the force at the
end of probing. Displacement is measured downward from where the foot first touched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FEATURE_NAMES = ("max_force", "disp_at_max_force", "end_disp", "end_force")


@dataclass
class ProbeProfile:
    """Samples of one probe: time (s), vertical load on the probe foot (N), displacement (m)."""

    time: list[float] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    displacement: list[float] = field(default_factory=list)

    def add(self, t: float, force: float, displacement: float) -> None:
        self.time.append(t)
        self.force.append(force)
        self.displacement.append(displacement)

    def __len__(self) -> int:
        return len(self.time)

    @property
    def max_force(self) -> float:
        return max(self.force) if self.force else 0.0

    def features(self) -> np.ndarray:
        """[max force N, displacement at max force m, end displacement m, end force N]."""
        if not self.force:
            return np.zeros(4)
        f = np.asarray(self.force)
        d = np.asarray(self.displacement)
        k = int(np.argmax(f))
        return np.array([f[k], d[k], d[-1], f[-1]])


@dataclass(frozen=True)
class Decision:
    """A detector's verdict on one probe, with what it saw."""

    collapsed: bool
    features: tuple[float, ...]
    probability: float | None = None
    detector: str = ""


class ThresholdDetector:
    """Collapse when the force falls away from its peak or the foot sinks on after the peak.

    Until the SVM lands this is the detector: a sound foothold holds its load to the end of
    the probe and stops moving once it carries the peak; a collapsing one loses load and lets
    the foot drop. Also collapse when the peak itself is negligible (nothing to push on).
    """

    name = "threshold"

    def __init__(
        self, force_drop: float = 0.5, sink_after_peak: float = 0.01, min_force: float = 5.0
    ) -> None:
        self.force_drop = force_drop
        self.sink_after_peak = sink_after_peak
        self.min_force = min_force

    def decide(self, profile: ProbeProfile) -> Decision:
        fmax, d_at_max, d_end, f_end = profile.features()
        collapsed = bool(
            fmax < self.min_force
            or f_end < self.force_drop * fmax
            or d_end - d_at_max > self.sink_after_peak
        )
        return Decision(collapsed, (fmax, d_at_max, d_end, f_end), None, self.name)
