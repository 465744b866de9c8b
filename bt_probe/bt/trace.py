"""A run's node activity as a Chrome trace (chrome://tracing, ui.perfetto.dev), as BT.CPP's
MinitraceLogger writes one: a node that starts RUNNING opens a slice named after it in the
category of its kind (Action, Condition, Control, Decorator, SubTree), the slice closes when
it finishes, and a node that finishes in the tick it started is an instant event.

One difference, on purpose: a halted node (RUNNING, then IDLE) closes its slice too, where
minitrace logs nothing and leaves it open; an open slice would swallow the rest of the trace.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import py_trees

from bt_probe.bt import tick_statuses
from bt_probe.bt.tick_statuses import IDLE, RUNNING


def _kind(b: py_trees.behaviour.Behaviour) -> str:
    meta = getattr(b, "bt_meta", None)
    if meta is not None:
        return str(meta.kind)
    return "Control" if b.children else "Action"


def trace_events(
    order: Sequence[py_trees.behaviour.Behaviour],
    statuses: Sequence[str],
    ticked: Sequence[str],
    times_us: Sequence[int],
) -> list[dict[str, Any]]:
    """Trace events (ph B, E or i; ts in µs of backend time) for the per-tick rows of
    ticks.json, `order` being the tree's iterate() order."""
    parent = tick_statuses.parents(order)
    tracker = tick_statuses.BtcppStatuses(parent, [bool(b.children) for b in order])
    events: list[dict[str, Any]] = []
    for t, own, hit in zip(times_us, statuses, ticked, strict=True):
        before = list(tracker.logged)
        for i, letter in tracker.step(own, hit):
            b = order[i]
            event = {"name": b.name, "cat": _kind(b), "ts": t, "pid": 1, "tid": 1}
            if letter == RUNNING:
                events.append({**event, "ph": "B"})
            elif before[i] == RUNNING:
                events.append({**event, "ph": "E"})
            elif letter != IDLE:
                events.append({**event, "ph": "i", "s": "t"})
            before[i] = letter
    return events
