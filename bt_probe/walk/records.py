"""What a walk records of its probes and footholds, each with one JSON form.

ProbeStep appends a `ProbeRecord` to the blackboard's probe list for every probe it makes;
the foothold ledger describes every foothold as a `FootholdRecord`. The run record
(record.json) holds their JSON forms, and experiments and reports read them back with
`from_json`, so the field names live here and nowhere else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

#: How a probe ended: the foothold held, collapsed, could not be reached, or the push
#: levelled off too early to test it (see ProbeStep).
ProbeOutcome = Literal["held", "collapsed", "unreachable", "untested"]
#: A foothold's state: under a foot at the start, tested by a probe, collapsed under one,
#: or stepped on without probing.
FootholdState = Literal["start", "tested", "collapsed", "untested"]


def spot_words(behind_m: float, point: str = "its point") -> str:
    """Where a spot lies from its foothold's point, in words: "" for the point itself,
    " 4 cm behind its point", " 1.5 cm ahead of its point"."""
    if behind_m == 0.0:
        return ""
    cm = f"{100 * abs(behind_m):.1f}".removesuffix(".0")
    return f" {cm} cm {'behind' if behind_m > 0 else 'ahead of'} {point}"


@dataclass(frozen=True)
class ProbeRecord:
    """One probe: where and when, how hard, what the detector saw and decided.

    Positions in m (world), times in s (backend clock), forces in N; `features` are every
    feature of the push (`bt_probe.collapse.features.FEATURE_NAMES`: the paper's four, then
    give_way), whichever the detector used; empty when nothing was pushed.
    """

    leg: str
    foothold: str
    x: float
    y: float
    t_start: float
    t_end: float
    target_force_n: float
    features: list[float]
    collapsed: bool
    outcome: ProbeOutcome
    probability: float | None
    detector: str | None
    #: the CoM's distance from the probe point while pushing (m)
    com_to_probe_m: float
    #: the farthest other support foot from the probe point (m), for
    #: `bt_probe.walk.force_model.load_bound`: what a CoM distance allows this probe at best
    farthest_support_m: float
    #: how far behind its foothold's point this spot is (m): 0 for the point itself; a
    #: region-aware probe also tests the spots the follower feet will stand on, and the lead
    #: spot ahead of the point (< 0)
    behind_m: float = 0.0
    #: which foothold test this push belongs to: the index, in the walk's probes, of that
    #: test's first push (a region-aware test pushes several spots of one foothold, and one
    #: that fails rejects them all); None in records written before tests were numbered
    test: int | None = None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ProbeRecord:
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})

    def spans(self, time: float, tolerance: float = 1e-6) -> bool:
        """Whether `time` (s) falls within this probe's push."""
        return self.t_start - tolerance <= time <= self.t_end + tolerance


@dataclass(frozen=True)
class FootholdRecord:
    """One foothold: its id, centre (m, world), state, force limit (N) and prober."""

    id: int
    x: float
    y: float
    state: FootholdState
    #: the largest force it was probed with: posing never loads it harder (None: untested)
    limit_n: float | None
    probed_by: str | None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FootholdRecord:
        return cls(**{f.name: data[f.name] for f in fields(cls)})
