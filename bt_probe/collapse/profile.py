"""A probe's force/displacement record, and a detector's decision on it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

from bt_probe.collapse.features import features

if TYPE_CHECKING:
    import numpy as np


@dataclass
class ProbeProfile:
    """Samples of one probe: time (s), vertical load on the probe foot (N), displacement (m,
    downward from `contact_z`, the foot's height when it first touched; None if it never did).
    `hold_start` is when the foot stopped being driven down (None: not known); samples up to
    it were taken while the foot was still going down. `noise` is the standard deviation of
    one force sample's sensing noise (N; 0: sensed exactly, as in simulation)."""

    time: list[float] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    displacement: list[float] = field(default_factory=list)
    contact_z: float | None = None
    hold_start: float | None = None
    noise: float = 0.0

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
        """Every feature of this probe, in `FEATURE_NAMES` order (`bt_probe.collapse.features`)."""
        return features(self.force, self.displacement, self.time, self.hold_start)


@dataclass(frozen=True)
class Decision:
    """A detector's verdict on one probe, with what it saw."""

    collapsed: bool
    features: tuple[float, ...]
    probability: float | None = None
    detector: str = ""


class Detector(Protocol):
    """Anything that decides a probe: the shipped SVM, the threshold rule, a test's stub."""

    def decide(self, profile: ProbeProfile) -> Decision: ...
