"""Experiment B (Sec. VII-B): one collapsible balsa region met at different points of the
probing stride (s = 30, d = 5, t = 7 cm): successful traversals per region I, II, III.
Paper: 5/5, 1/5, 5/5.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.errors import RunError
from bt_probe.files import atomic
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import load_materials
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import Testbed, parse_testbed
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.run.experiments.common import (
    PAPER,
    Progress,
    Settings,
    detected_words,
    every_collapse_at_push,
    finish,
    run_all,
    to_toml,
)
from bt_probe.run.result import RunResult, collapses_detected_at_push
from bt_probe.walk.gait import initial_stance, leaders
from bt_probe.walk.records import ProbeRecord

#: Exp. B geometry (m): stride s, region width d, foothold radius t.
S, D, T = 0.30, 0.05, 0.07
#: The regions of k (Fig. 7).
REGIONS = ("I", "II", "III")
#: The least k drawn (m): just past the start foot's disc (the URDF's foot radius).
START_CLEAR = FOOT_RADIUS + 0.001


def region_bounds() -> dict[str, tuple[float, float]]:
    """The k intervals of regions I, II, III (Fig. 7): (low, high] except III [0, high]."""
    return {"I": (S - D, S), "II": (S - (D + T), S - D), "III": (0.0, S - (D + T))}


def b_testbed(k: float, robot_name: str) -> tuple[Testbed, dict]:
    """A platform with one balsa region d wide whose near edge is k ahead of the start of the
    probing (right front) foot's stride."""
    robot = load_robot(robot_name)
    start = {"x": 0.42, "y": 0.0, "yaw": 0.0}
    direction, stance = robot.gait.default, robot.gait.stance
    feet = initial_stance(robot, np.array([start["x"], start["y"]]), 0.0, direction, stance)
    first = next(n for n in robot.gait.sequence(direction) if n in leaders(robot).values())
    i = robot.leg_index(first)
    x0, y0 = float(feet[i, 0]), float(feet[i, 1])
    near = x0 + k
    doc = {
        "name": f"exp-b-k{100 * k:.1f}cm",
        "length": 2.2,
        "width": 1.0,
        "panel_width": 0.09,
        "height": 0.3,
        "start": start,
        # every leg must pass the region: the back feet trail the body by about 0.4 m
        "goal_x": round(near + D + 0.45, 4),
        "region": [
            {
                "name": "balsa",
                "x": round(near + D / 2, 6),
                "y": y0,
                "size_x": D,
                "size_y": 0.16,
                "material": "balsa",
            }
        ],
    }
    return parse_testbed(Table(doc, Path(f"{doc['name']}.toml"), ""), load_materials()), doc


def b_positions(
    runs: int, seed: int = 0, regions: Collection[str] = REGIONS
) -> dict[str, list[float]]:
    """`runs` values of k per region, drawn uniformly over each whole interval (seeded; each
    region its own stream, so picking regions does not move the others' k).

    The paper's regions treat the probe foot as a point; k anywhere in an interval includes
    feet that land across an edge of the collapsible region, which the walk has to handle.
    One exception: region III starts `START_CLEAR` out, past the start foot's edge, since a
    region under a start foot is refused (a walk starts on sound ground).
    """
    out = {}
    for index, (name, (lo, hi)) in enumerate(region_bounds().items()):
        lo = max(lo, START_CLEAR)
        if name in regions:
            rng = np.random.default_rng([seed, index])
            out[name] = [round(float(k), 5) for k in rng.uniform(lo, hi, runs)]
    return out


def experiment_b(
    s: Settings, out: Path, progress: Progress | None = None, regions: Collection[str] = REGIONS
) -> dict[str, Any]:
    """Walk `s.runs` testbeds per region (of `regions`), k drawn uniformly in each."""
    unknown = sorted(set(regions) - set(REGIONS))
    if unknown or not regions:
        raise RunError(f"experiment B: regions must be some of I, II, III, got {sorted(regions)}")
    specs, docs = [], []
    ks_of: dict[str, float] = {}
    for region, ks in b_positions(s.runs, s.seed, regions).items():
        for j, k in enumerate(ks):
            tb, doc = b_testbed(k, s.robot)
            docs.append(doc)
            label = f"region {region} k={100 * k:.1f}cm"
            ks_of[label] = k
            specs.append(
                (
                    label,
                    s.spec(tb, j),
                )
            )
    for doc in docs:
        atomic.write_text(out / "testbeds" / f"{doc['name']}.toml", to_toml(doc))
    results = run_all(specs, out, progress, s.engine)
    per_region: dict[str, dict[str, Any]] = {}
    rows = []
    probe_legs = set(load_robot(s.robot).gait.probe_legs)
    for (label, r, record), spec in zip(results, specs, strict=True):
        region = label.split()[1]
        ok, through = b_success(r), b_fell_through(r)
        d = per_region.setdefault(
            region,
            {
                "success": 0,
                "crossed": 0,
                "runs": 0,
                "outcomes": [],
                "fell_through": 0,
                "every_collapse_detected_at_the_push": 0,
            },
        )
        d["runs"] += 1
        d["success"] += ok
        d["crossed"] += r.outcome == "crossed"
        d["fell_through"] += through
        d["every_collapse_detected_at_the_push"] += every_collapse_at_push(r, record)
        d["outcomes"].append(r.outcome)
        testbed = spec[1].testbed
        assert isinstance(testbed, Testbed)
        rows.append(
            {
                "label": label,
                "k_m": ks_of[label],
                "success": ok,
                "outcome": r.outcome,
                "reason": record.get("reason", ""),
                "detected": r.collapses_detected,
                "at_push": collapses_detected_at_push(record),
                "encountered": r.collapses_encountered,
                "collapses": [
                    {k: c[k] for k in ("time", "leg", "load", "probing")}
                    for c in record.get("collapses") or []
                ],
                "why": b_explain(record, testbed, probe_legs),
                "testbed": testbed.name,
            }
        )
    summary = {
        "experiment": "B",
        "backend": s.backend,
        "tree": s.tree,
        "runs_per_region": s.runs,
        "seed": s.seed,
        "regions": per_region,
        "k_bounds_m": region_bounds(),
        "k_sampling": "uniform over each whole interval, seeded by the base seed and region",
        "success_rule": "crossed, every collapse met detected by the foothold test that broke "
        "it (no leg fell through the region), and no alert raised",
        "paper": PAPER["B"],
        "per_run": rows,
    }
    md = [
        f"# Experiment B: the collapsible region within the stride ({s.backend})",
        "",
        f"s = {100 * S:.0f} cm, d = {100 * D:.0f} cm, t = {100 * T:.0f} cm; k is the distance "
        "from the probing foot's stride start to the region, drawn uniformly over each whole "
        f"interval (seed {s.seed}). Success (paper): every leg passed the region without "
        "falling through it, i.e. crossed, every collapse met was detected by the foothold "
        "test that broke it (that push, or a later spot of the same foothold), and no alert "
        "was raised. The last column counts the runs where the push that broke each collapse "
        "said so itself.",
        "",
        "| region | k (cm) | bt_probe | paper | crossed | a leg fell through | every collapse "
        "detected at the push |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (lo, hi) in region_bounds().items():
        if name not in per_region:
            continue
        d = per_region[name]
        md.append(
            f"| {name} | {100 * lo:.0f}–{100 * hi:.0f} | {d['success']}/{d['runs']} | "
            f"{PAPER['B'][name]} | {d['crossed']}/{d['runs']} | {d['fell_through']} | "
            f"{d['every_collapse_detected_at_the_push']}/{d['runs']} |"
        )
    md += [
        "",
        "| run | success | outcome | collapses detected/encountered | reason | why (from the "
        "record) |",
        "|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r['label']} | {'yes' if r['success'] else 'no'} | {r['outcome']} | "
        f"{detected_words(r['detected'], r['encountered'], r['at_push'])} | {r['reason']} | "
        f"{r['why']} |"
        for r in rows
    ]
    return finish(out, summary, md)


def b_fell_through(r: RunResult) -> bool:
    """A leg broke through the region without a probe detecting it (a collapse met that no
    probe found). On a physical backend that need not topple the robot: five legs hold it."""
    return (r.collapses_encountered or 0) > (r.collapses_detected or 0)


def b_success(r: RunResult) -> bool:
    """The paper's success: every leg passed the region without falling through it, and no
    alert was raised ("no alerts were raised during any of the experiments", Sec. VII)."""
    return r.outcome == "crossed" and not b_fell_through(r) and not r.alerts


def b_explain(record: dict, testbed: Testbed, probe_legs: Collection[str]) -> str:
    """What happened at the region, from the record: who broke it, and where the probes of
    that track landed relative to it (cm along x from its near edge; inside is 0 to d)."""
    region = testbed.regions[0]
    near, far = region.x - region.size_x / 2, region.x + region.size_x / 2
    y_lo, y_hi = region.y - region.size_y / 2, region.y + region.size_y / 2
    every = [ProbeRecord.from_json(p) for p in record.get("probes") or []]
    probes = [p for p in every if y_lo <= p.y <= y_hi and near - 0.15 <= p.x <= far + 0.15]
    where = ", ".join(
        f"{p.leg} probe at {100 * (p.x - near):+.1f} cm" + (" (collapsed)" if p.collapsed else "")
        for p in probes
    )
    where = f"{where or 'no probe near it'} (region 0 to {100 * region.size_x:.0f} cm)"
    collapses = record.get("collapses") or []
    if not collapses:
        return f"nothing broke the region; {where}"
    c = collapses[0]
    under_probe = any(p.leg == c["leg"] and p.spans(c["time"]) for p in every)
    if under_probe:
        how = "under its probe"
    elif c["leg"] in probe_legs:
        how = "standing on it, not probing"
    else:
        how = "stepping onto it: a follower foot on a part of the region no probe tested"
    return f"{c['leg']} broke it {how} (t={c['time']:.1f} s, {c['load']:.0f} N); {where}"
