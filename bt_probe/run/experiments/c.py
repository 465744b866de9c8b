"""Experiment C (Sec. VII-C): the four gait/stance combinations on flat ground, probing at
each front step: mean probe force and CoM-to-probe distance per side. Paper: Table I.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.files import atomic
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import load_materials
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import Testbed, parse_testbed
from bt_probe.run.experiments.common import (
    PAPER,
    START_JITTER,
    Progress,
    Settings,
    cm_plain,
    finish,
    mean,
    newtons,
    pair,
    run_all,
    start_jitter,
    to_toml,
    yes_no,
)
from bt_probe.walk.force_model import load_bound
from bt_probe.walk.gait import leaders
from bt_probe.walk.records import ProbeRecord

COMBOS = (
    ("forward", "symmetric"),
    ("forward", "asymmetric"),
    ("backward", "symmetric"),
    ("backward", "asymmetric"),
)


def c_testbed() -> tuple[Testbed, dict]:
    """Level ground long enough for several probes per side."""
    doc = {
        "name": "exp-c-flat",
        "length": 3.0,
        "width": 1.0,
        "panel_width": 0.09,
        "height": 0.3,
        "start": {"x": 0.42, "y": 0.0, "yaw": 0.0},
        "goal_x": 2.2,
    }
    return parse_testbed(Table(doc, Path("exp-c-flat.toml"), ""), load_materials()), doc


def experiment_c(s: Settings, out: Path, progress: Progress | None = None) -> dict[str, Any]:
    tb, doc = c_testbed()
    atomic.write_text(out / "testbeds" / "exp-c-flat.toml", to_toml(doc))
    offsets = start_jitter(s.seed, s.runs, START_JITTER)
    specs = []
    for gait, stance in COMBOS:
        for j, off in enumerate(offsets):
            specs.append(
                (
                    f"{gait} {stance} run {j}",
                    s.spec(tb, j, gait=gait, stance=stance, start_offset=off),
                )
            )
    results = run_all(specs, out, progress, s.engine)
    desc = load_robot(s.robot)
    lead = leaders(desc)
    table = c_table(
        [(label, r.outcome, rec) for label, r, rec in results],
        lead[1],
        lead[-1],
        desc.weight,
    )
    summary = {
        "experiment": "C",
        "backend": s.backend,
        "tree": s.tree,
        "runs_per_combination": s.runs,
        "seed": s.seed,
        "table": table,
        "paper": PAPER["C"],
        "checks": c_checks(table),
        "at_paper_distances": c_bound_checks(table),
    }
    return finish(out, summary, c_markdown(summary))


def c_markdown(summary: dict[str, Any]) -> list[str]:
    """summary.md of experiment C: Table I beside the paper's, the checks, the bounds."""
    table = summary["table"]
    md = [
        f"# Experiment C: gait and stance on level ground ({summary['backend']}, "
        f"{summary['runs_per_combination']} runs each)",
        "",
        "Mean probe force (N) and CoM-to-probe-point distance (cm), left / right; the paper's "
        "Table I beside. Target: what ProbeStep aimed for (0.9 x the largest load the foot can "
        "take at the CoM's position, capped by motion.probe_force); probes: sound probes per "
        "side; out of reach: probe points refused before the foot lifted (the alternative "
        "10 cm behind was probed instead); outcomes: how the runs ended.",
        "",
        "| gait | force L / R | paper | distance L / R | paper | target L / R | probes L / R "
        "| out of reach L / R | outcomes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, row in table.items():
        paper = PAPER["C"][key]
        outcomes = ", ".join(f"{n} {o}" for o, n in Counter(row["outcomes"]).items())
        md.append(
            f"| {key} | {pair(row, 'mean_force_n')} | {pair(paper['force'], fmt=newtons)} "
            f"| {pair(row, 'mean_distance_m', cm_plain)} "
            f"| {pair(paper['distance'], fmt=lambda v: f'{v:.1f}')} "
            f"| {pair(row, 'mean_target_force_n')} | {pair(row, 'probes', str)} "
            f"| {pair(row, 'unreachable', str)} | {outcomes} |"
        )
    md += ["", "Checks:", "", *yes_no(summary["checks"])]
    md += [
        "",
        "## What the CoM distances allow",
        "",
        "With the CoM a distance d from the probe point, no posing puts more than "
        "W (1 - d / D) on the probing foot (D: from the probe point to the farthest support "
        "foot; `force_model.load_bound`). Per side, the mean of that bound over the same probes, "
        "at our distance and at the paper's Table I distance, beside the paper's force.",
        "",
        "| gait | bound at our distance L / R | bound at the paper's distance L / R "
        "| paper's force L / R |",
        "|---|---|---|---|",
    ]
    for key, row in table.items():
        md.append(
            f"| {key} | {pair(row, 'mean_bound_n')} "
            f"| {pair(row, 'mean_bound_at_paper_distance_n')} "
            f"| {pair(PAPER['C'][key]['force'], fmt=newtons)} |"
        )
    md += ["", "At the paper's distances:", "", *yes_no(summary["at_paper_distances"])]
    return md


def c_table(
    results: list[tuple[str, str, dict]], left: str, right: str, weight: float
) -> dict[str, dict[str, Any]]:
    """Table I from runs (label starting with "GAIT STANCE", outcome, record): per gait and
    stance, the number of sound probes, their mean maximum force (the first probe feature)
    and mean CoM-to-probe-point distance, for the left and the right probing leg, and how many
    probe points ProbeStep refused as out of reach. Collapsed, untested and refused probes
    are left out of the means (no collapse on level ground). Per side too, the mean of the
    static bound on the probe load (`load_bound`, robot weight `weight` N) at our distance
    and at the paper's."""
    table: dict[str, Any] = {}
    for gait, stance in COMBOS:
        key = f"{gait} {stance}"
        paper_distance = dict(zip(("left", "right"), PAPER["C"][key]["distance"], strict=True))
        mine = [(o, rec) for label, o, rec in results if label.startswith(key + " ")]
        every = [ProbeRecord.from_json(p) for _, rec in mine for p in rec["probes"]]
        probes = [p for p in every if p.outcome == "held" and not p.collapsed]
        row: dict[str, Any] = {"outcomes": [o for o, _ in mine]}
        for side, leg in (("left", left), ("right", right)):
            these = [p for p in probes if p.leg == leg]
            row[side] = {
                "probes": len(these),
                "unreachable": sum(1 for p in every if p.leg == leg and p.outcome == "unreachable"),
                "mean_force_n": mean([p.features[0] for p in these]),
                "mean_target_force_n": mean([p.target_force_n for p in these]),
                "mean_distance_m": mean([p.com_to_probe_m for p in these]),
                "mean_bound_n": mean(_bounds(these, weight)),
                "mean_bound_at_paper_distance_n": mean(
                    _bounds(these, weight, paper_distance[side] / 100.0)
                ),
            }
        table[key] = row
    return table


def _bounds(probes: list[ProbeRecord], weight: float, distance: float | None = None) -> list[float]:
    """`load_bound` of each probe at its own CoM distance, or at `distance` (m)."""
    return [
        load_bound(weight, p.com_to_probe_m if distance is None else distance, p.farthest_support_m)
        for p in probes
    ]


def c_bound_checks(table: dict[str, Any]) -> dict[str, bool]:
    """Whether the static bounds at the paper's own CoM distances order the gaits as its
    Table I does (what the distances alone explain), and whether its forward asymmetric
    forces fit under them."""
    bound = {
        k: [row[s]["mean_bound_at_paper_distance_n"] for s in ("left", "right")]
        for k, row in table.items()
    }
    means = {k: None if None in b else float(np.mean(b)) for k, b in bound.items()}
    fa = means["forward asymmetric"]
    paper_fa = PAPER["C"]["forward asymmetric"]["force"]
    return {
        "forward asymmetric has the highest bound": fa is not None
        and all(m is not None and fa >= m for m in means.values()),
        "the paper's forward asymmetric forces fit under that bound": None
        not in bound["forward asymmetric"]
        and all(f <= b for f, b in zip(paper_fa, bound["forward asymmetric"], strict=True)),
    }


def c_checks(table: dict[str, Any]) -> dict[str, bool]:
    """The paper's own claims from Table I, evaluated on our table: forward beats backward,
    and the asymmetric stance evens left and right. ("Forward asymmetric gives the highest
    mean probe force" is not among them: on this robot the paper's 60 N lies above the
    static bound W (1 - d / D) at its own CoM distances, see `c_bound_checks`.)

    A combination's probe force is the mean of its left and right mean forces. A check that
    needs a figure the runs did not produce (no sound probe on a side) fails.
    """

    def force(key: str) -> float | None:
        row = table[key]
        sides = [row["left"]["mean_force_n"], row["right"]["mean_force_n"]]
        return None if None in sides else float(np.mean(sides))

    def above(a: float | None, b: float | None, strict: bool = True) -> bool:
        if a is None or b is None:
            return False
        return a > b if strict else a >= b

    fa = table["forward asymmetric"]
    l_, r_ = fa["left"]["mean_force_n"], fa["right"]["mean_force_n"]
    fwd = force("forward asymmetric")
    return {
        "forward asymmetric left/right within 10%": l_ is not None
        and r_ is not None
        and abs(l_ - r_) <= 0.1 * max(l_, r_),
        "forward above backward (symmetric)": above(
            force("forward symmetric"), force("backward symmetric")
        ),
        "forward above backward (asymmetric)": above(fwd, force("backward asymmetric")),
    }
