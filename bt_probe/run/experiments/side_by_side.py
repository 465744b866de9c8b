"""One experiment walked by several trees, its headline figures side by side.

Each tree's experiment is a whole experiment of its own (its summary.json, summary.md and
runs); `headline` reads the few figures that say how a walk did from one summary, and
`side_by_side` puts those of several summaries of the same experiment in one table, one
column per tree, the paper's beside them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from bt_probe.errors import RunError
from bt_probe.run.experiments.common import PAPER, cm, newtons

#: A headline: (what, figure) rows in a fixed order.
Headline = list[tuple[str, str]]

_C_GAITS = tuple(PAPER["C"])


def headline(summary: dict[str, Any]) -> Headline:
    """The figures of one experiment's summary that say how the walk did."""
    name = summary.get("experiment")
    if name == "A":
        n = summary["runs"]
        runs = summary.get("per_run", [])
        sim = [r["sim_time_s"] for r in runs if r["outcome"] == "crossed" and "sim_time_s" in r]
        return [
            ("crossed", f"{summary['crossed']}/{n}"),
            ("every collapse detected", f"{summary['runs_with_every_collapse_detected']}/{n}"),
            ("... by the push that broke it", _of(summary.get(AT_PUSH_A), n)),
            ("alerts", str(summary["alerts"])),
            ("mean stability margin", cm(summary["mean_stability_margin_m"])),
            ("min stability margin", cm(summary["min_stability_margin_m"])),
            ("mean crossing time (crossed runs)", f"{sum(sim) / len(sim):.1f} s" if sim else "–"),
        ]
    if name == "B":
        rows: Headline = []
        for region in ("I", "II", "III"):
            d = summary["regions"].get(region)
            rows.append((f"region {region}: success", f"{d['success']}/{d['runs']}" if d else "–"))
        for region in ("I", "II", "III"):
            d = summary["regions"].get(region)
            rows.append(
                (f"region {region}: a leg fell through", str(d["fell_through"]) if d else "–")
            )
        for region in ("I", "II", "III"):
            d = summary["regions"].get(region)
            rows.append(
                (
                    f"region {region}: every collapse detected at the push",
                    _of(d.get(AT_PUSH_B), d["runs"]) if d else "–",
                )
            )
        return rows
    if name == "C":
        table = summary["table"]
        return [
            (
                f"{gait}: force L / R",
                f"{newtons(table[gait]['mean_force_n'][0])} / "
                f"{newtons(table[gait]['mean_force_n'][1])}"
                if gait in table
                else "–",
            )
            for gait in _C_GAITS
        ]
    raise RunError(f"not an experiment summary (experiment {name!r}: A, B or C)")


#: The summaries' counts of runs whose every collapse the push that broke it said (absent in
#: summaries written before detections were told apart).
AT_PUSH_A = "runs_with_every_collapse_detected_at_the_push"
AT_PUSH_B = "every_collapse_detected_at_the_push"


def _of(count: int | None, n: int) -> str:
    return "–" if count is None else f"{count}/{n}"


def _paper(name: str) -> dict[str, str]:
    """The paper's figure for each headline row it has one for."""
    if name == "A":
        return {
            "crossed": "5/5",
            "every collapse detected": "5/5",
            "alerts": "0",
            "mean stability margin": "15.1 cm",
            "min stability margin": "(positive)",
        }
    if name == "B":
        return {f"region {r}: success": PAPER["B"][r] for r in ("I", "II", "III")}
    forces = {g: PAPER["C"][g]["force"] for g in _C_GAITS}
    return {f"{g}: force L / R": f"{f[0]:.2f} / {f[1]:.2f}" for g, f in forces.items()}


def side_by_side(labelled: Sequence[tuple[str, dict[str, Any]]]) -> list[str]:
    """Markdown: one table with a column per (label, summary), all of one experiment."""
    if not labelled:
        raise RunError("side by side: no experiment to show")
    names = {s.get("experiment") for _, s in labelled}
    if len(names) != 1:
        raise RunError(f"side by side: one experiment at a time, got {sorted(map(str, names))}")
    name = str(names.pop())
    heads = [(label, dict(headline(s))) for label, s in labelled]
    rows = [what for what, _ in headline(labelled[0][1])]
    paper = _paper(name)
    backends = sorted({str(s.get("backend")) for _, s in labelled})
    md = [
        f"# Experiment {name}, walk by walk ({', '.join(backends)})",
        "",
        "| | " + " | ".join(label for label, _ in heads) + " | paper |",
        "|---|" + "---|" * (len(heads) + 1),
    ]
    for what in rows:
        cells = [h.get(what, "–") for _, h in heads]
        md.append(f"| {what} | " + " | ".join(cells) + f" | {paper.get(what, '')} |")
    return md
