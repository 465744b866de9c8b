"""StopOnSecondCollapse: neither foothold of a probe leg can be stood on, so the walk stops.

XML: `<StopOnSecondCollapse leg="{swing_leg}"/>`
"""

from __future__ import annotations

from collections.abc import Sequence

from py_trees.common import Status

from bt_probe.bt.ports import Port
from bt_probe.walk import blackboard_schema as bb
from bt_probe.walk.records import ProbeRecord, spot_words

from .base import Task, WalkBehaviour

FOOTHOLDS = ("primary", "alternative")


def _found(which: str, rec: ProbeRecord | None) -> str:
    """What one foothold's last probe found, in words."""
    if rec is None:
        return f"the {which} foothold was not probed"
    if rec.outcome == "collapsed":
        return f"the {which} foothold collapsed{spot_words(rec.behind_m)}"
    if rec.outcome == "unreachable":
        return f"the {which} probe point ({rec.x:.3f}, {rec.y:.3f}) was out of reach"
    if rec.outcome == "untested":
        return f"the {which} push stopped short of {rec.target_force_n:.1f} N (untested)"
    return f"the {which} foothold held"


def stop_reason(leg: str, probes: Sequence[ProbeRecord]) -> str:
    """Why `leg` stops, from its probes since its last foothold that held: what each of the
    two footholds' last probes found (StopOnSecondCollapse is reached by any failure of
    either). A foothold held when its point did (a region-aware probe tests the point last;
    the spots behind it that held before a failure belong to this attempt)."""
    last: dict[str, ProbeRecord] = {}
    for rec in reversed(probes):
        if rec.leg != leg or (rec.outcome == "held" and rec.behind_m == 0.0):
            break
        last.setdefault(rec.foothold, rec)
    found = "; ".join(_found(which, last.get(which)) for which in FOOTHOLDS)
    return f"{leg}: {found}; stopped"


class StopOnSecondCollapse(WalkBehaviour):
    """Put the probing foot back where it stood, centre the CoM on all legs, record the
    outcome `stopped`, and return FAILURE so that the walk ends (Sec. VI-C).

    The tree comes here when the alternative foothold failed after the primary one: by a
    collapse, as in the paper, or by a push that fell short, a point out of reach, or a stance
    that could not be posed. The feedback message says which, from the leg's probe records.

    RUNNING while moving; then always FAILURE: stopping is the walk failing safely.
    """

    PORTS = (Port("leg", "input", str, description="the leg whose two footholds failed"),)
    READS = (bb.FOOTHOLDS, bb.PROBES)
    WRITES = (bb.OUTCOME,)

    def run(self) -> Task:
        w, leg = self.walker, self.port("leg")
        yield from w.return_foot(w.robot.index(leg), leg)
        self.blackboard.set(bb.OUTCOME, "stopped", overwrite=True)
        self.feedback_message = stop_reason(leg, self.blackboard.get(bb.PROBES))
        return Status.FAILURE
