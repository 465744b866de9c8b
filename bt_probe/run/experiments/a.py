"""Experiment A (Sec. VII-A): walking on collapsible terrain (experiment-a): crossings,
collapses detected of encountered, alerts, stability margins. Paper: 5/5, mean margin 15.1 cm.
Where the backend has contact ground truth, one more walk of run 0's spec compares the
estimated foot loads (`robot.loads`, from joint torques) with the true ones each tick: the
median absolute error per leg while it stands, against a bound of 5 % of body weight.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.model.robot_description import load_robot
from bt_probe.robot.backend import ground_truth
from bt_probe.run import runner
from bt_probe.run.experiments.common import (
    PAPER,
    START_JITTER,
    Progress,
    Settings,
    cm,
    detected_words,
    every_collapse_at_push,
    finish,
    mean,
    newtons,
    percent,
    rounded,
    run_all,
    start_jitter,
)
from bt_probe.run.result import RunResult, collapses_detected_at_push
from bt_probe.run.runner import RunSpec
from bt_probe.walk.records import ProbeRecord


def experiment_a(
    s: Settings, out: Path, jitter: float = START_JITTER, progress: Progress | None = None
) -> dict[str, Any]:
    """Walk experiment-a `s.runs` times (start jittered by +/- `jitter` m when > 0)."""
    offsets = start_jitter(s.seed, s.runs, jitter) if jitter > 0 else [(0.0, 0.0)] * s.runs
    specs = [
        (
            f"run {i} start {dx:+.3f} {dy:+.3f}",
            s.spec("experiment-a", i, start_offset=(dx, dy)),
        )
        for i, (dx, dy) in enumerate(offsets)
    ]
    results = run_all(specs, out, progress, s.engine)
    if progress:
        progress(f"[force estimate] {specs[0][0]}: estimated against contact loads")
    force = force_estimate_check(specs[0][1])
    force["walk"] = specs[0][0]
    first = results[0][1]
    force["same_walk_as_run"] = (force["outcome"], force["sim_time_s"]) == (
        first.outcome,
        first.sim_time_s,
    )
    rows = [_row_a(label, r, record) for label, r, record in results]
    margins = [
        r.mean_stability_margin_m for _, r, _ in results if r.mean_stability_margin_m is not None
    ]
    mins = [r.min_stability_margin_m for _, r, _ in results if r.min_stability_margin_m is not None]
    crossed = sum(r.outcome == "crossed" for _, r, _ in results)
    all_detected = sum(r.collapses_detected == r.collapses_encountered for _, r, _ in results)
    all_at_push = sum(every_collapse_at_push(r, record) for _, r, record in results)
    summary: dict[str, Any] = {
        "experiment": "A",
        "backend": s.backend,
        "tree": s.tree,
        "runs": s.runs,
        "jitter_m": jitter,
        "seed": s.seed,
        "crossed": crossed,
        "runs_with_every_collapse_detected": all_detected,
        "runs_with_every_collapse_detected_at_the_push": all_at_push,
        "alerts": sum(len(r.alerts) for _, r, _ in results),
        "mean_stability_margin_m": mean(margins),
        "min_stability_margin_m": min(mins) if mins else None,
        "force_estimate": force,
        "paper": PAPER["A"],
        "per_run": rows,
    }
    md = [
        f"# Experiment A: walking on collapsible terrain ({s.backend}, {s.runs} runs"
        + (f", start jittered ±{100 * jitter:.0f} cm" if jitter else "")
        + ")",
        "",
        "| | bt_probe | paper |",
        "|---|---|---|",
        f"| crossed | {crossed}/{s.runs} | 5/5 |",
        f"| every collapse detected | {all_detected}/{s.runs} | 5/5 |",
        f"| ... by the push that broke it | {all_at_push}/{s.runs} | 5/5 |",
        f"| alerts | {summary['alerts']} | 0 |",
        f"| mean stability margin | {cm(summary['mean_stability_margin_m'])} | 15.1 cm |",
        f"| min stability margin | {cm(summary['min_stability_margin_m'])} | (positive) |",
        "",
        "| run | outcome | collapses detected/encountered | probes | steps | mean margin | "
        "min margin | alerts |",
        "|---|---|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r['label']} | {r['outcome']} | "
        f"{detected_words(r['detected'], r['encountered'], r['at_push'])} | {r['probes']}"
        f" | {r['steps']} | {cm(r['mean_margin_m'])} | {cm(r['min_margin_m'])} | "
        f"{r['alerts']} |"
        for r in rows
    ]
    md += ["", *_force_md(force)]
    return finish(out, summary, md)


def _force_md(force: dict[str, Any]) -> list[str]:
    if not force.get("per_leg"):
        return ["Force estimate: this backend has no contact ground truth."]
    bound = 100 * FORCE_ERROR_BOUND
    lines = [
        f"Force estimate against contact ground truth ({force['walk']}, "
        f"{force['outcome']}, {force['ticks']} ticks; the same walk as run 0: "
        f"{'yes' if force['same_walk_as_run'] else 'NO'}): median |estimated - true| vertical "
        f"load per leg, while the leg stands (bound {bound:.0f} % of body weight, "
        f"{force['weight_n']:.1f} N), and while it probes.",
        "",
        "| leg | stance ticks | median error | % of weight | probe ticks | median error |",
        "|---|---|---|---|---|---|",
    ]
    for leg, d in force["per_leg"].items():
        probe = d["probing"]
        lines.append(
            f"| {leg} | {d['stance_ticks']} | {newtons(d['median_abs_error_n'])} N | "
            f"{percent(d['percent_of_weight'])} | {probe['ticks']} | "
            f"{newtons(probe['median_abs_error_n'])}{' N' if probe['ticks'] else ''} |"
        )
    lines += [
        "",
        f"Every leg within {bound:.0f} %: {'yes' if force['within_bound'] else 'NO'} "
        f"(worst {percent(force['max_percent_of_weight'])}).",
    ]
    return lines


#: Median absolute error of the estimated stance load allowed, as a fraction of body weight.
FORCE_ERROR_BOUND = 0.05


class LoadErrors:
    """Per-tick estimated (`robot.loads`) against true (`backend.truth().foot_loads`) vertical
    foot loads, split by what each leg was doing: standing (`robot.stance`), or probing (inside
    one of its probe records' [t_start, t_end], from first contact to the end of the hold).

    Call it once per control period, after the robot has stepped and sensed. Both loads cover
    the same period: on PyBullet the torques and the contact forces are averaged over the same
    physics steps.
    """

    def __init__(self, names: Iterable[str], weight: float) -> None:
        self.names = list(names)
        self.weight = weight
        self._time: list[float] = []
        self._err: list[np.ndarray] = []
        self._stance: list[np.ndarray] = []

    def __call__(self, walk: runner.Walk) -> None:
        truth = ground_truth(walk.backend)
        if truth is None or truth.foot_loads is None:
            return
        robot = walk.robot
        self._time.append(robot.time)
        self._err.append(np.abs(robot.loads - np.asarray(truth.foot_loads, dtype=float)))
        self._stance.append(robot.stance.copy())

    def summary(self, probes: list[ProbeRecord] | None = None) -> dict[str, Any]:
        """Median absolute errors per leg (N, and % of body weight while standing)."""
        if not self._err:
            return {"ticks": 0, "per_leg": {}, "max_percent_of_weight": None, "within_bound": None}
        t, err, stance = np.array(self._time), np.array(self._err), np.array(self._stance)
        per_leg: dict[str, Any] = {}
        worst = 0.0
        for i, leg in enumerate(self.names):
            e = err[stance[:, i], i]
            med = float(np.median(e)) if e.size else None
            pct = None if med is None else 100.0 * med / self.weight
            worst = max(worst, pct or 0.0)
            probing = np.zeros(len(t), dtype=bool)
            for p in probes or []:
                if p.leg == leg:
                    probing |= (t >= p.t_start - 1e-9) & (t <= p.t_end + 1e-9)
            ep = err[probing & ~stance[:, i], i]
            per_leg[leg] = {
                "stance_ticks": int(e.size),
                "median_abs_error_n": rounded(med, 3),
                "percent_of_weight": rounded(pct, 3),
                "p95_abs_error_n": rounded(float(np.percentile(e, 95)), 3) if e.size else None,
                "probing": {
                    "ticks": int(ep.size),
                    "median_abs_error_n": rounded(float(np.median(ep)), 3) if ep.size else None,
                },
            }
        return {
            "ticks": len(self._err),
            "weight_n": round(self.weight, 3),
            "bound_percent_of_weight": 100 * FORCE_ERROR_BOUND,
            "per_leg": per_leg,
            "max_percent_of_weight": round(worst, 3),
            "within_bound": worst <= 100 * FORCE_ERROR_BOUND,
        }


def force_estimate_check(spec: RunSpec) -> dict[str, Any]:
    """Walk `spec` once, comparing the estimated foot loads with the backend's contact loads
    after every control period (the runner's own walk, watched through `on_tick`)."""
    desc = load_robot(spec.robot)
    errors = LoadErrors(desc.leg_names, desc.weight)
    result, record = runner.run(spec, progress=False, on_tick=errors)
    return {
        "outcome": result.outcome,
        "sim_time_s": result.sim_time_s,
        **errors.summary([ProbeRecord.from_json(p) for p in record["probes"]]),
    }


def _row_a(label: str, r: RunResult, record: dict[str, Any]) -> dict[str, Any]:
    return {
        "label": label,
        "outcome": r.outcome,
        "detected": r.collapses_detected,
        "at_push": collapses_detected_at_push(record),
        "encountered": r.collapses_encountered,
        "probes": r.probes,
        "steps": r.steps,
        "mean_margin_m": r.mean_stability_margin_m,
        "min_margin_m": r.min_stability_margin_m,
        "alerts": len(r.alerts),
        "sim_time_s": r.sim_time_s,
    }
