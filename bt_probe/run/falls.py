"""Why a walk fell, from its record: which foot, on what, and why no probe caught it.

A campaign's summary lists every fall with this explanation. It reads only what a run
directory holds (result.json, record.json and the testbed), so it works the same for a run
walked a year ago. The backends word a fall differently (the kinematic robot names the foot,
PyBullet says the body dropped or tilted), so the foot is found from the record's end stance:
a standing foot over a patch that had given way, or off the platform.

Kinds of fall, each with its own sentence:

- ``follower_offset``: a follower foot stood on a collapsed patch a short way from the
  foothold a front leg had tested; the tested point itself was off the patch.
- ``same_patch``: the patch gave way as a whole under a probe elsewhere on it, while this
  foot stood on another part of it.
- ``under_weight``: the patch gave way under a standing foot's load; the probe (if any)
  had not loaded it as hard.
- ``untested``: the foot stood where no probe had been (a walk that does not probe).
- ``off_platform``: a foot stood beyond the platform's edge.
- ``tipped``: no foot stood on a hole; the body tipped (CoM outside the loaded feet).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from typing import Any

import shapely

from bt_probe.model.testbed import Region, Testbed
from bt_probe.model.urdf import FOOT_RADIUS

_TIME = re.compile(r"t=([0-9.]+) s")


@dataclass(frozen=True)
class FallExplanation:
    """One fall, explained. Distances in m, loads in N, times in s."""

    kind: str
    leg: str | None
    region: str | None
    text: str

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def explain_fall(
    result: dict[str, Any], record: dict[str, Any], testbed: Testbed
) -> FallExplanation:
    """The explanation of a fallen run (result.json, record.json and its testbed)."""
    t_fall = _fall_time(record.get("reason", ""), result.get("sim_time_s"))
    events = [e for e in record.get("collapses") or [] if e["time"] <= t_fall + 1e-6]
    collapsed = {int(e["region"]): e for e in events}
    end = record.get("end") or []
    named = _named_leg(record.get("reason", ""), [f["leg"] for f in end])
    foot = _foot_over_hole(end, testbed, collapsed, named)
    if foot is None:
        return _tipped(record, events, t_fall)
    xy = (foot["x"], foot["y"])
    leg = foot["leg"]
    if not bool(testbed.on_platform([xy])[0]):
        return FallExplanation(
            "off_platform",
            leg,
            None,
            f"{leg} stood off the platform at {_at(xy)} (t={t_fall:.2f} s).",
        )
    region = testbed.regions[int(testbed.region_index([xy])[0])]
    return _on_region(record, foot, region, collapsed[region.index], events, t_fall)


def _fall_time(reason: str, sim_time: float | None) -> float:
    m = _TIME.search(reason)
    if m:
        return float(m.group(1))
    return float(sim_time) if sim_time is not None else math.inf


def _named_leg(reason: str, legs: list[str]) -> str | None:
    first = reason.split(" ", 1)[0]
    return first if first in legs else None


def _foot_over_hole(
    end: list[dict[str, Any]],
    testbed: Testbed,
    collapsed: dict[int, dict[str, Any]],
    named: str | None,
) -> dict[str, Any] | None:
    """The standing foot over a collapsed patch or off the platform (the named one first)."""
    candidates = sorted(end, key=lambda f: f["leg"] != named)
    for f in candidates:
        if not f["stance"] and f["leg"] != named:
            continue
        xy = [(f["x"], f["y"])]
        if not bool(testbed.on_platform(xy)[0]):
            return f
        r = int(testbed.region_index(xy)[0])
        if r >= 0 and r in collapsed:
            return f
    return None


def _on_region(
    record: dict[str, Any],
    foot: dict[str, Any],
    region: Region,
    event: dict[str, Any],
    events: list[dict[str, Any]],
    t_fall: float,
) -> FallExplanation:
    leg, xy = foot["leg"], (foot["x"], foot["y"])
    box = shapely.box(*region.bounds)
    what = (
        f"{region.name} ({region.material.name}, {100 * region.size_x:.0f} x "
        f"{100 * region.size_y:.0f} cm, strength {region.strength:.0f} N)"
    )
    gave = f"it gave way at t={event['time']:.2f} s under {event['leg']}'s " + (
        "probe" if event["probing"] else f"weight ({event['load']:.1f} N)"
    )
    footholds = record.get("footholds") or []
    fh = footholds[foot["foothold"]] if foot.get("foothold") is not None else None
    probes_here = [
        p for p in record.get("probes") or [] if box.covers(shapely.Point(p["x"], p["y"]))
    ]
    head = f"{leg} stood on {what} at {_at(xy)}; {gave}."
    if fh is not None and fh["state"] in ("tested", "start"):
        centre = shapely.Point(fh["x"], fh["y"])
        off = math.dist(xy, (fh["x"], fh["y"]))
        if not box.covers(centre) and fh["state"] == "tested":
            outside = box.exterior.distance(centre)
            return FallExplanation(
                "follower_offset",
                leg,
                region.name,
                f"{head} Its foothold #{fh['id']} was tested by {fh['probed_by']} at "
                f"{_at((fh['x'], fh['y']))}, {100 * outside:.1f} cm outside the patch, and "
                f"held; {leg} was placed {100 * off:.1f} cm from that point (the "
                "follow-the-leader offset), onto the patch: no probe had pushed where this "
                "foot stood.",
            )
        if event["probing"] and event["leg"] != leg:
            tested = (
                f"tested by {fh['probed_by']} to {fh['limit_n']:.0f} N and held"
                if fh["state"] == "tested"
                else "a start foothold"
            )
            inside = box.exterior.distance(centre)
            rim = (
                f", {100 * inside:.1f} cm inside the patch's edge: the foot's "
                f"{100 * FOOT_RADIUS:.1f} cm sphere also rested on the ground beyond the edge, "
                "which took most of that push, so the patch held its share"
                if fh["state"] == "tested" and inside < FOOT_RADIUS
                else ""
            )
            far = _probe_distance(event, record, xy)
            where = (
                f"{100 * far:.0f} cm away"
                if math.isfinite(far)
                else "still under way when the robot fell"
            )
            return FallExplanation(
                "same_patch",
                leg,
                region.name,
                f"{head} {leg}'s own foothold #{fh['id']} ({tested}) lies on the same "
                f"patch{rim}. {event['leg']}'s probe ({where}) found the patch and broke it "
                f"as a whole, taking away the support under {leg} too.",
            )
        if not event["probing"]:
            limit = fh.get("limit_n")
            tested = (
                f"its probe pushed it to {limit:.1f} N and it held"
                if limit is not None
                else "it was never probed"
            )
            return FallExplanation(
                "under_weight",
                leg,
                region.name,
                f"{head} Foothold #{fh['id']}: {tested}; the standing load "
                f"{event['load']:.1f} N went past the patch's strength "
                f"{region.strength:.1f} N"
                + (
                    f", above the tested {limit:.1f} N (the force limit did not hold)."
                    if limit is not None and event["load"] > limit
                    else "."
                ),
            )
    if fh is None or fh["state"] == "untested":
        seen = (
            f" {len(probes_here)} probe(s) had been made on this patch."
            if probes_here
            else " No probe had been made on this patch."
        )
        return FallExplanation(
            "untested",
            leg,
            region.name,
            f"{head} The foothold under {leg} was stepped on without probing.{seen}",
        )
    return FallExplanation(
        "other",
        leg,
        region.name,
        f"{head} Foothold #{fh['id']} ({fh['state']}); {len(events)} collapse(s) before the "
        f"fall at t={t_fall:.2f} s.",
    )


def _probe_distance(
    event: dict[str, Any], record: dict[str, Any], xy: tuple[float, float]
) -> float:
    """How far `xy` is from the probe during which `event` happened (inf if none spans it)."""
    for p in record.get("probes") or []:
        if p["leg"] == event["leg"] and p["t_start"] - 1e-6 <= event["time"] <= p["t_end"] + 1e-6:
            return math.dist(xy, (p["x"], p["y"]))
    return math.inf


def _tipped(record: dict[str, Any], events: list[dict[str, Any]], t_fall: float) -> FallExplanation:
    """No foot over a hole: the body tipped; the collapses before it, if any, say why."""
    under = [e for e in events if not e["probing"]]
    if under:
        e = under[-1]
        cause = (
            f" A patch (region {e['region']}) gave way under {e['leg']}'s weight "
            f"({e['load']:.1f} N) at t={e['time']:.2f} s and the robot lost that support."
        )
        leg: str | None = e["leg"]
    else:
        cause = " No patch gave way under a standing foot; the CoM left the loaded feet."
        leg = None
    return FallExplanation("tipped", leg, None, f"The body tipped (t={t_fall:.2f} s).{cause}")


def _at(xy: tuple[float, float]) -> str:
    return f"({xy[0]:.3f}, {xy[1]:.3f}) m"
