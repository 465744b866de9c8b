"""The paper's experiments (Sec. VII) as commands: many runs, one summary beside the paper's.

- A: walking on collapsible terrain (experiment-a): crossings, collapses detected of
  encountered, alerts, stability margins. Paper: 5/5, mean margin 15.1 cm. Where the backend
  has contact ground truth, one more walk of run 0's spec compares the estimated foot loads
  (`robot.loads`, from joint torques) with the true ones each tick: the median absolute error
  per leg while it stands, against a bound of 5 % of body weight.
- B: one collapsible balsa region met at different points of the probing stride
  (s = 30, d = 5, t = 7 cm): successful traversals per region I, II, III. Paper: 5/5, 1/5, 5/5.
- C: the four gait/stance combinations on flat ground, probing at each front step: mean probe
  force and CoM-to-probe distance per side. Paper: Table I.

Each run's result.json and record.json are kept under DIR/runs/; the generated testbeds of
B and C are written as TOML beside them, so every run can be repeated by hand.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.errors import RunError
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import load_materials
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import Testbed, load_testbed, parse_testbed
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.run import runner
from bt_probe.run.result import RunResult, write_run
from bt_probe.run.runner import RunSpec, run
from bt_probe.walk.force_model import load_bound
from bt_probe.walk.gait import initial_stance, leaders

PAPER = {
    "A": {"crossed": "5/5", "mean_stability_margin_cm": 15.1, "alerts": 0},
    "B": {"I": "5/5", "II": "1/5", "III": "5/5", "s_cm": 30, "d_cm": 5, "t_cm": 7},
    "C": {  # Table I: probe force (N) and CoM-to-probe distance (cm), left / right
        "forward symmetric": {"force": (47.80, 34.97), "distance": (44.7, 54.1)},
        "forward asymmetric": {"force": (60.44, 58.27), "distance": (47.0, 47.4)},
        "backward symmetric": {"force": (31.50, 21.92), "distance": (50.8, 56.2)},
        "backward asymmetric": {"force": (38.06, 31.23), "distance": (52.9, 53.1)},
    },
}


@dataclass(frozen=True)
class Settings:
    """What every experiment run shares."""

    backend: str = "kinematic"
    robot: str = "hexapod"
    tree: str = "probe_walk"
    seed: int = 0
    runs: int = 5
    max_time: float = 1200.0

    def spec(self, testbed: str | Testbed, run: int, **more: Any) -> RunSpec:
        """The RunSpec of run number `run` of an experiment (its seed is the base + run)."""
        return RunSpec(
            tree=self.tree,
            robot=self.robot,
            testbed=testbed,
            backend=self.backend,
            seed=self.seed + run,
            max_time=self.max_time,
            **more,
        )


Progress = Callable[[str], None]


def _run_all(
    specs: list[tuple[str, RunSpec]], out: Path, progress: Progress | None
) -> list[tuple[str, RunResult, dict]]:
    results = []
    for i, (label, spec) in enumerate(specs):
        if progress:
            progress(f"[{i + 1}/{len(specs)}] {label}")
        result, record = run(spec, progress=False)
        record.pop("ticks", None)
        write_run(
            out / "runs" / f"{i:03d}-{_slug(label)}",
            {"result.json": result.to_dict(), "record.json": record},
        )
        results.append((label, result, record))
    return results


def _slug(text: str) -> str:
    """A directory name for a run label; signs kept as p/m ("start +0.005 -0.009" ->
    "start-p0-005-m0-009")."""
    signs = {"+": "p", "-": "m"}
    return "".join(c if c.isalnum() else signs.get(c, "-") for c in text).strip("-")


def _jitter(seed: int, n: int, amplitude: float) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    return [tuple(v) for v in rng.uniform(-amplitude, amplitude, size=(n, 2))]


# -- A --------------------------------------------------------------------------------------


def experiment_a(
    s: Settings, out: Path, jitter: float = 0.0, progress: Progress | None = None
) -> dict[str, Any]:
    """Walk experiment-a `s.runs` times (start jittered by +/- `jitter` m when > 0)."""
    offsets = _jitter(s.seed, s.runs, jitter) if jitter > 0 else [(0.0, 0.0)] * s.runs
    specs = [
        (
            f"run {i} start {dx:+.3f} {dy:+.3f}",
            s.spec("experiment-a", i, start_offset=(dx, dy)),
        )
        for i, (dx, dy) in enumerate(offsets)
    ]
    results = _run_all(specs, out, progress)
    if progress:
        progress(f"[force estimate] {specs[0][0]}: estimated against contact loads")
    force = force_estimate_check(specs[0][1])
    force["walk"] = specs[0][0]
    first = results[0][1]
    force["same_walk_as_run"] = (force["outcome"], force["sim_time_s"]) == (
        first.outcome,
        first.sim_time_s,
    )
    rows = [_row_a(label, r) for label, r, _ in results]
    margins = [
        r.mean_stability_margin_m for _, r, _ in results if r.mean_stability_margin_m is not None
    ]
    mins = [r.min_stability_margin_m for _, r, _ in results if r.min_stability_margin_m is not None]
    crossed = sum(r.outcome == "crossed" for _, r, _ in results)
    all_detected = sum(r.collapses_detected == r.collapses_encountered for _, r, _ in results)
    summary = {
        "experiment": "A",
        "backend": s.backend,
        "runs": s.runs,
        "jitter_m": jitter,
        "seed": s.seed,
        "crossed": crossed,
        "runs_with_every_collapse_detected": all_detected,
        "alerts": sum(len(r.alerts) for _, r, _ in results),
        "mean_stability_margin_m": _mean(margins),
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
        f"| alerts | {summary['alerts']} | 0 |",
        f"| mean stability margin | {_cm(summary['mean_stability_margin_m'])} | 15.1 cm |",
        f"| min stability margin | {_cm(summary['min_stability_margin_m'])} | (positive) |",
        "",
        "| run | outcome | collapses detected/encountered | probes | steps | mean margin | "
        "min margin | alerts |",
        "|---|---|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r['label']} | {r['outcome']} | {r['detected']}/{r['encountered']} | {r['probes']}"
        f" | {r['steps']} | {_cm(r['mean_margin_m'])} | {_cm(r['min_margin_m'])} | "
        f"{r['alerts']} |"
        for r in rows
    ]
    md += ["", *_force_md(force)]
    return _finish(out, summary, md)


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
            f"| {leg} | {d['stance_ticks']} | {_n(d['median_abs_error_n'])} N | "
            f"{_pct(d['percent_of_weight'])} | {probe['ticks']} | "
            f"{_n(probe['median_abs_error_n'])}{' N' if probe['ticks'] else ''} |"
        )
    lines += [
        "",
        f"Every leg within {bound:.0f} %: {'yes' if force['within_bound'] else 'NO'} "
        f"(worst {_pct(force['max_percent_of_weight'])}).",
    ]
    return lines


def _pct(v: float | None) -> str:
    return "–" if v is None else f"{v:.2f} %"


# -- the force estimate against ground truth -------------------------------------------------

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

    def __init__(self, names: list[str], weight: float) -> None:
        self.names = list(names)
        self.weight = weight
        self._time: list[float] = []
        self._err: list[np.ndarray] = []
        self._stance: list[np.ndarray] = []

    def __call__(self, walk: runner.Walk) -> None:
        truth = walk.backend.truth()
        if truth is None or truth.foot_loads is None:
            return
        robot = walk.robot
        self._time.append(robot.time)
        self._err.append(np.abs(robot.loads - np.asarray(truth.foot_loads, dtype=float)))
        self._stance.append(robot.stance.copy())

    def summary(self, probes: list[dict] | None = None) -> dict[str, Any]:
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
                if p["leg"] == leg:
                    probing |= (t >= p["t_start"] - 1e-9) & (t <= p["t_end"] + 1e-9)
            ep = err[probing & ~stance[:, i], i]
            per_leg[leg] = {
                "stance_ticks": int(e.size),
                "median_abs_error_n": _round(med, 3),
                "percent_of_weight": _round(pct, 3),
                "p95_abs_error_n": _round(float(np.percentile(e, 95)), 3) if e.size else None,
                "probing": {
                    "ticks": int(ep.size),
                    "median_abs_error_n": _round(float(np.median(ep)), 3) if ep.size else None,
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


def _round(v: float | None, nd: int) -> float | None:
    return None if v is None else round(v, nd)


def force_estimate_check(spec: RunSpec) -> dict[str, Any]:
    """Walk `spec` once, comparing the estimated foot loads with the backend's contact loads
    after every control period (the runner's own walk, watched through `on_tick`)."""
    desc = load_robot(spec.robot)
    errors = LoadErrors(desc.leg_names, desc.weight)
    result, record = runner.run(spec, progress=False, on_tick=errors)
    return {
        "outcome": result.outcome,
        "sim_time_s": result.sim_time_s,
        **errors.summary(record["probes"]),
    }


def _row_a(label: str, r: RunResult) -> dict[str, Any]:
    return {
        "label": label,
        "outcome": r.outcome,
        "detected": r.collapses_detected,
        "encountered": r.collapses_encountered,
        "probes": r.probes,
        "steps": r.steps,
        "mean_margin_m": r.mean_stability_margin_m,
        "min_margin_m": r.min_stability_margin_m,
        "alerts": len(r.alerts),
    }


# -- B --------------------------------------------------------------------------------------

#: Exp. B geometry (m): stride s, region width d, foothold radius t.
S, D, T = 0.30, 0.05, 0.07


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


def b_positions(runs: int, margin: float = FOOT_RADIUS) -> dict[str, list[float]]:
    """`runs` values of k spread evenly inside each region, `margin` clear of its ends.

    The paper's regions treat the probe foot as a point. A foot of radius r whose point lands
    within r of a boundary lies across an edge of the collapsible region (or of its foothold
    region), a case none of I, II, III describes; so by default k stays a foot radius (the
    URDF's sphere, `bt_probe.model.urdf.FOOT_RADIUS`) inside each interval. With `margin=0`
    the values spread over the whole interval (never on a boundary).
    """
    out = {}
    for name, (lo, hi) in region_bounds().items():
        lo, hi = lo + margin, hi - margin
        out[name] = [round(lo + (j + 0.5) * (hi - lo) / runs, 5) for j in range(runs)]
    return out


def experiment_b(s: Settings, out: Path, progress: Progress | None = None) -> dict[str, Any]:
    specs, docs = [], []
    ks_of: dict[str, float] = {}
    for region, ks in b_positions(s.runs).items():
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
    (out / "testbeds").mkdir(parents=True, exist_ok=True)
    for doc in docs:
        (out / "testbeds" / f"{doc['name']}.toml").write_text(to_toml(doc), encoding="utf-8")
    results = _run_all(specs, out, progress)
    per_region: dict[str, dict[str, Any]] = {}
    rows = []
    probe_legs = set(load_robot(s.robot).gait.probe_legs)
    for (label, r, record), spec in zip(results, specs, strict=True):
        region = label.split()[1]
        ok, through = b_success(r), b_fell_through(r)
        d = per_region.setdefault(
            region, {"success": 0, "crossed": 0, "runs": 0, "outcomes": [], "fell_through": 0}
        )
        d["runs"] += 1
        d["success"] += ok
        d["crossed"] += r.outcome == "crossed"
        d["fell_through"] += through
        d["outcomes"].append(r.outcome)
        tb = spec[1].testbed
        rows.append(
            {
                "label": label,
                "k_m": ks_of[label],
                "success": ok,
                "outcome": r.outcome,
                "reason": record.get("reason", ""),
                "detected": r.collapses_detected,
                "encountered": r.collapses_encountered,
                "collapses": [
                    {k: c[k] for k in ("time", "leg", "load", "probing")}
                    for c in record.get("collapses") or []
                ],
                "why": b_explain(record, tb, probe_legs),
                "testbed": tb.name,
            }
        )
    summary = {
        "experiment": "B",
        "backend": s.backend,
        "runs_per_region": s.runs,
        "seed": s.seed,
        "regions": per_region,
        "k_bounds_m": region_bounds(),
        "k_margin_m": FOOT_RADIUS,
        "success_rule": "crossed, and every collapse met was detected by a probe (no leg fell "
        "through the region)",
        "paper": PAPER["B"],
        "per_run": rows,
    }
    md = [
        f"# Experiment B: the collapsible region within the stride ({s.backend})",
        "",
        f"s = {100 * S:.0f} cm, d = {100 * D:.0f} cm, t = {100 * T:.0f} cm; k is the distance "
        "from the probing foot's stride start to the region, sampled a foot radius "
        f"({100 * FOOT_RADIUS:.1f} cm) inside each interval. Success (paper): every leg passed "
        "the region without falling through it, i.e. crossed, and every collapse met was "
        "detected by a probe.",
        "",
        "| region | k (cm) | bt_probe | paper | crossed | a leg fell through |",
        "|---|---|---|---|---|---|",
    ]
    for name, (lo, hi) in region_bounds().items():
        d = per_region.get(name, {"success": 0, "runs": 0, "crossed": 0, "fell_through": 0})
        md.append(
            f"| {name} | {100 * lo:.0f}–{100 * hi:.0f} | {d['success']}/{d['runs']} | "
            f"{PAPER['B'][name]} | {d['crossed']}/{d['runs']} | {d['fell_through']} |"
        )
    md += [
        "",
        "| run | success | outcome | collapses detected/encountered | reason | why (from the "
        "record) |",
        "|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r['label']} | {'yes' if r['success'] else 'no'} | {r['outcome']} | "
        f"{r['detected']}/{r['encountered']} | {r['reason']} | {r['why']} |"
        for r in rows
    ]
    return _finish(out, summary, md)


def b_fell_through(r: RunResult) -> bool:
    """A leg broke through the region without a probe detecting it (a collapse met that no
    probe found). On a physical backend that need not topple the robot: five legs hold it."""
    return (r.collapses_encountered or 0) > (r.collapses_detected or 0)


def b_success(r: RunResult) -> bool:
    """The paper's success: every leg passed the region without falling through it."""
    return r.outcome == "crossed" and not b_fell_through(r)


def b_explain(record: dict, testbed: Testbed, probe_legs: Collection[str]) -> str:
    """What happened at the region, from the record: who broke it, and where the probes of
    that track landed relative to it (cm along x from its near edge; inside is 0 to d)."""
    region = testbed.regions[0]
    near, far = region.x - region.size_x / 2, region.x + region.size_x / 2
    y_lo, y_hi = region.y - region.size_y / 2, region.y + region.size_y / 2
    probes = [
        p
        for p in record.get("probes") or []
        if y_lo <= p["y"] <= y_hi and near - 0.15 <= p["x"] <= far + 0.15
    ]
    where = ", ".join(
        f"{p['leg']} probe at {100 * (p['x'] - near):+.1f} cm"
        + (" (collapsed)" if p["collapsed"] else "")
        for p in probes
    )
    where = f"{where or 'no probe near it'} (region 0 to {100 * region.size_x:.0f} cm)"
    collapses = record.get("collapses") or []
    if not collapses:
        return f"nothing broke the region; {where}"
    c = collapses[0]
    under_probe = any(
        p["leg"] == c["leg"] and p["t_start"] - 1e-6 <= c["time"] <= p["t_end"] + 1e-6
        for p in record.get("probes") or []
    )
    if under_probe:
        how = "under its probe"
    elif c["leg"] in probe_legs:
        how = "standing on it, not probing"
    else:
        how = "stepping onto it: a follower foot on a part of the region no probe tested"
    return f"{c['leg']} broke it {how} (t={c['time']:.1f} s, {c['load']:.0f} N); {where}"


# -- C --------------------------------------------------------------------------------------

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
    (out / "testbeds").mkdir(parents=True, exist_ok=True)
    (out / "testbeds" / "exp-c-flat.toml").write_text(to_toml(doc), encoding="utf-8")
    offsets = _jitter(s.seed, s.runs, 0.02)
    specs = []
    for gait, stance in COMBOS:
        for j, off in enumerate(offsets):
            specs.append(
                (
                    f"{gait} {stance} run {j}",
                    s.spec(tb, j, gait=gait, stance=stance, start_offset=off),
                )
            )
    results = _run_all(specs, out, progress)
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
        "runs_per_combination": s.runs,
        "seed": s.seed,
        "table": table,
        "paper": PAPER["C"],
        "checks": c_checks(table),
        "at_paper_distances": c_bound_checks(table),
    }
    return _finish(out, summary, c_markdown(summary))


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
            f"| {key} | {_pair(row, 'mean_force_n')} | {_pair(paper['force'], fmt=_n)} "
            f"| {_pair(row, 'mean_distance_m', _cm_plain)} "
            f"| {_pair(paper['distance'], fmt=lambda v: f'{v:.1f}')} "
            f"| {_pair(row, 'mean_target_force_n')} | {_pair(row, 'probes', str)} "
            f"| {_pair(row, 'unreachable', str)} | {outcomes} |"
        )
    md += ["", "Checks:", "", *_yes_no(summary["checks"])]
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
            f"| {key} | {_pair(row, 'mean_bound_n')} "
            f"| {_pair(row, 'mean_bound_at_paper_distance_n')} "
            f"| {_pair(PAPER['C'][key]['force'], fmt=_n)} |"
        )
    md += ["", "At the paper's distances:", "", *_yes_no(summary["at_paper_distances"])]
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
        every = [p for _, rec in mine for p in rec["probes"]]
        probes = [p for p in every if p.get("outcome", "held") == "held" and not p["collapsed"]]
        row: dict[str, Any] = {"outcomes": [o for o, _ in mine]}
        for side, leg in (("left", left), ("right", right)):
            these = [p for p in probes if p["leg"] == leg]
            row[side] = {
                "probes": len(these),
                "unreachable": sum(
                    1 for p in every if p["leg"] == leg and p.get("outcome") == "unreachable"
                ),
                "mean_force_n": _mean([p["features"][0] for p in these]),
                "mean_target_force_n": _mean([p["target_force_n"] for p in these]),
                "mean_distance_m": _mean([p["com_to_probe_m"] for p in these]),
                "mean_bound_n": _mean(_bounds(these, weight)),
                "mean_bound_at_paper_distance_n": _mean(
                    _bounds(these, weight, paper_distance[side] / 100.0)
                ),
            }
        table[key] = row
    return table


def _bounds(probes: list[dict], weight: float, distance: float | None = None) -> list[float]:
    """`load_bound` of each probe at its own CoM distance, or at `distance` (m)."""
    return [
        load_bound(
            weight, p["com_to_probe_m"] if distance is None else distance, p["farthest_support_m"]
        )
        for p in probes
        if "farthest_support_m" in p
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
    """The claims Table I supports, evaluated on our table.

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
        "forward asymmetric has the highest mean probe force": all(
            above(fwd, force(k), strict=False) for k in table
        ),
        "forward asymmetric left/right within 10%": l_ is not None
        and r_ is not None
        and abs(l_ - r_) <= 0.1 * max(l_, r_),
        "forward above backward (symmetric)": above(
            force("forward symmetric"), force("backward symmetric")
        ),
        "forward above backward (asymmetric)": above(fwd, force("backward asymmetric")),
    }


# -- shared ---------------------------------------------------------------------------------


def _finish(out: Path, summary: dict[str, Any], md: list[str]) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / ".summary.json.partial"
    tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    tmp.replace(out / "summary.json")
    (out / "summary.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    return summary


def _mean(values: Iterable[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return round(float(np.mean(v)), 4) if v else None


def _cm(v: float | None, unit: bool = True) -> str:
    return "–" if v is None else f"{100 * v:.1f}" + (" cm" if unit else "")


def _n(v: float | None) -> str:
    return "–" if v is None else f"{v:.2f}"


def _pair(
    row: dict[str, Any] | tuple, field: str | None = None, fmt: Callable[[Any], str] = _n
) -> str:
    """The "L / R" cell of a table row's `field` per side, or of a (left, right) pair."""
    left, right = (row["left"][field], row["right"][field]) if field else row
    return f"{fmt(left)} / {fmt(right)}"


def _cm_plain(v: float | None) -> str:
    return _cm(v, unit=False)


def _yes_no(checks: dict[str, bool]) -> list[str]:
    return [f"- {name}: {'yes' if ok else 'NO'}" for name, ok in checks.items()]


def to_toml(doc: dict[str, Any]) -> str:
    """A testbed document as TOML (the few value kinds a testbed has)."""

    def value(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = ["# generated by bt-probe experiment"]
    tables = []
    for k, v in doc.items():
        if isinstance(v, list):
            tables += [(k, item) for item in v]
        else:
            lines.append(f"{k} = {value(v)}")
    for k, item in tables:
        lines += ["", f"[[{k}]]"] + [f"{a} = {value(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"


def run_experiment(
    name: str, s: Settings, out: Path, jitter: float = 0.0, progress: Progress | None = None
) -> dict[str, Any]:
    """Run experiment A, B or C; writes DIR/summary.json and DIR/summary.md."""
    if name == "A":
        return experiment_a(s, out, jitter, progress)
    if name == "B":
        return experiment_b(s, out, progress)
    if name == "C":
        return experiment_c(s, out, progress)
    raise RunError(f"unknown experiment {name!r} (A, B or C)")


__all__ = ["PAPER", "Settings", "load_testbed", "run_experiment"]
