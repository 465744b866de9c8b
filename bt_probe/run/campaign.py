"""Campaigns: one walk tree over a set of terrains, on one or more backends, on Dask.

Every (terrain, backend) pair is one run. Tasks go to the engine (`bt_probe.run.engine`); a
worker walks and returns the run's result, record and statuses as plain data, and this
process writes each run directory as it comes back (`DIR/runs/<terrain>--<backend>/`, with
the terrain's testbed.toml beside result.json so that any run can be walked again by hand).
A run whose directory holds a result.json is finished: a campaign started again in the same
DIR skips it, so an interrupted campaign picks up where it stopped, as long as the code is the
same (campaign.json keeps the code's fingerprint, `bt_probe.files.code_fingerprint`; a worker
running other code has its runs refused). At the end DIR gets summary.json, summary.md and
the plots (outcomes.png, margins.png).
"""

from __future__ import annotations

import json
import statistics
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bt_probe.errors import check_stop
from bt_probe.files import atomic
from bt_probe.files.code_fingerprint import code_fingerprint, code_identity
from bt_probe.files.toml_check import Table
from bt_probe.model.testbed import Testbed, load_testbed, parse_testbed, testbed_toml
from bt_probe.run.engine import Engine, EngineSpec, TaskError
from bt_probe.run.falls import explain_fall
from bt_probe.run.report.per_run import (
    DEFAULT_POLICY,
    reports_markdown,
    write_reports,
    write_run_report,
)
from bt_probe.run.result import collapses_detected_at_push, run_files, write_run
from bt_probe.run.terrains import Terrain, TerrainParameters, terrain_set

RUNS = "runs"
#: Every invocation of a campaign in its directory: engine, workers, runs walked, wall time.
SESSIONS = "sessions.json"


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign walks: `tree` over the terrains `terrains` on each of `backends`."""

    terrains: str
    tree: str = "probe_walk"
    robot: str = "hexapod"
    backends: tuple[str, ...] = ("kinematic",)
    seed: int = 0
    max_time: float = 600.0
    #: Per backend, its settings as (name, value) pairs: ((backend, ((name, value), ...)), ...).
    backend_options: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    terrain_parameters: TerrainParameters = field(default_factory=TerrainParameters)

    def options_of(self, backend: str) -> dict[str, Any]:
        return dict(dict(self.backend_options).get(backend, ()))

    def describe(self) -> dict[str, Any]:
        """The spec as plain data (campaign.json: what a resumed campaign must match)."""
        return {
            "terrains": self.terrains,
            "tree": self.tree,
            "robot": self.robot,
            "backends": list(self.backends),
            "seed": self.seed,
            "max_time_s": self.max_time,
            "backend_options": {b: dict(o) for b, o in self.backend_options},
            "terrain_parameters": self.terrain_parameters.describe(),
        }


def open_campaign(out: Path, spec: CampaignSpec, force: bool = False) -> bool:
    """Make `out` this campaign's directory: new, or an earlier run of the same campaign (to
    resume; True). One line refuses another campaign's directory unless `force` (which
    starts afresh) and a directory of anything else always."""
    import shutil

    from bt_probe.errors import RunError

    marker = out / "campaign.json"
    wanted = json.loads(json.dumps(spec.describe()))
    code = code_identity()
    if out.exists() and any(out.iterdir()):
        if not marker.is_file():
            raise RunError(
                f"{out}: not empty and not a bt_probe campaign directory; choose another --out"
            )
        found = json.loads(marker.read_text(encoding="utf-8"))
        walked_by = found.pop("code", None) if isinstance(found, dict) else None
        if found == wanted and walked_by == code:
            return True
        if not force:
            if found != wanted:
                why = "holds another campaign (campaign.json differs)"
            else:
                why = (
                    f"its runs were walked by other bt_probe code ({_code(walked_by)}; "
                    f"this is {_code(code)})"
                )
            raise RunError(
                f"{out}: {why}; give --force to start this one afresh there, or another --out"
            )
        shutil.rmtree(out)
    atomic.write_json(marker, {**wanted, "code": code})
    return False


def _code(identity: Any) -> str:
    if not isinstance(identity, dict):
        return "not recorded"
    return f"{identity.get('version', '?')}, code {identity.get('code', '?')}"


def run_id(terrain: str, backend: str) -> str:
    return f"{terrain}--{backend}"


def task_payloads(spec: CampaignSpec) -> list[dict[str, Any]]:
    """One plain-data task per (terrain, backend): what a worker needs to walk it."""
    tasks = []
    for terrain in terrain_set(spec.terrains, spec.terrain_parameters):
        doc = terrain.doc or None
        for backend in spec.backends:
            tasks.append(
                {
                    "id": run_id(terrain.name, backend),
                    "terrain": terrain.name,
                    "backend": backend,
                    "tree": spec.tree,
                    "robot": spec.robot,
                    "seed": spec.seed,
                    "max_time": spec.max_time,
                    "backend_options": sorted(spec.options_of(backend).items()),
                    "testbed_doc": doc,
                    "testbed_path": None if doc else str(terrain.testbed.source),
                }
            )
    return tasks


def walk_task(task: dict[str, Any]) -> dict[str, Any]:
    """Walk one task (on a worker): its result, record and per-tick statuses, as plain data."""
    from bt_probe.errors import BtProbeError
    from bt_probe.model.materials import load_materials
    from bt_probe.run.runner import RunSpec, run

    try:
        testbed = _testbed_of(task, load_materials)
    except BtProbeError as e:
        return {"id": task["id"], "error": str(e)}
    spec = RunSpec(
        tree=task["tree"],
        robot=task["robot"],
        testbed=testbed,
        backend=task["backend"],
        seed=task["seed"],
        max_time=task["max_time"],
        backend_options=dict(task["backend_options"]),
    )
    t0 = time.perf_counter()
    try:
        result, record = run(spec, progress=False)
    except BtProbeError as e:  # a user's mistake (a broken testbed file): the run's error
        return {"id": task["id"], "error": str(e)}
    return {
        "id": task["id"],
        "result": result.to_dict(),
        "record": record,
        "task_wall_s": round(time.perf_counter() - t0, 3),
        "code": code_fingerprint(),
    }


def _testbed_of(task: dict[str, Any], materials: Callable[[], Any]) -> Testbed:
    if task["testbed_doc"]:
        doc = task["testbed_doc"]
        return parse_testbed(Table(doc, Path(f"{doc['name']}.toml"), ""), materials())
    return load_testbed(task["testbed_path"])


@dataclass
class CampaignProgress:
    """Counts as runs finish (what the progress bar shows)."""

    total: int
    skipped: int = 0
    done: int = 0
    failures: int = 0
    outcomes: Counter[str] = field(default_factory=Counter)


def run_campaign(
    spec: CampaignSpec,
    out: Path,
    engine: EngineSpec,
    on_progress: Callable[[CampaignProgress], None] | None = None,
    reports: str = DEFAULT_POLICY,
) -> dict[str, Any]:
    """Walk every run of `spec` not finished in `out` yet; write its directory, and its
    report.html if `reports` picks it (`bt_probe.run.report.per_run`), as it comes back;
    then the summary of every run in `out` (finished before or now), linking the reports."""
    tasks = task_payloads(spec)
    runs = out / RUNS
    finished = {t["id"] for t in tasks if (runs / t["id"] / "result.json").is_file()}
    todo = [t for t in tasks if t["id"] not in finished]
    progress = CampaignProgress(total=len(tasks), skipped=len(finished))
    docs = {t["id"]: t["testbed_doc"] for t in todo}
    t0, cpu0 = time.perf_counter(), time.process_time()
    failures: dict[str, str] = _read_failures(out)
    workers, used = 0, engine.describe()
    try:
        with Engine(engine) as eng:
            workers, used = eng.workers, eng.describe()
            if on_progress:
                on_progress(progress)
            for i, answer in eng.map(walk_task, todo):
                _keep(runs, todo[i], docs[todo[i]["id"]], answer, failures, progress)
                write_run_report(runs / todo[i]["id"], reports, out)
                check_stop()
                if on_progress:
                    on_progress(progress)
    finally:  # a stopped campaign still says what it walked, and what could not be
        atomic.write_json(out / "failures.json", failures)
        sessions = _read_list(out / SESSIONS)
        sessions.append(
            {
                "engine": used,
                "workers": workers,
                **code_identity(),
                "walked": progress.done,
                "skipped_as_finished": len(finished),
                "wall_time_s": round(time.perf_counter() - t0, 2),
                # what this process spent (engine, writing runs), beside the workers' walking
                "client_cpu_s": round(time.process_time() - cpu0, 2),
            }
        )
        atomic.write_json(out / SESSIONS, sessions)
    # the runs finished by an earlier session of this campaign
    written = write_reports([runs / t["id"] for t in tasks], reports, out)
    return summarise(spec, out, tasks, sessions, failures, (reports, written))


def _keep(
    runs: Path,
    task: dict[str, Any],
    doc: dict[str, Any] | None,
    answer: Any,
    failures: dict[str, str],
    progress: CampaignProgress,
) -> None:
    """A worker's answer for `task`: its run directory written whole, or its error noted."""
    walked = not isinstance(answer, TaskError) and "error" not in answer
    if walked and answer.get("code") != code_fingerprint():  # a worker's other install
        answer = {
            "error": f"its worker runs other bt_probe code (code {answer.get('code')}; "
            f"this is code {code_fingerprint()}): not kept"
        }
    if isinstance(answer, TaskError) or "error" in answer:
        failures[task["id"]] = str(answer) if isinstance(answer, TaskError) else answer["error"]
        progress.failures += 1
    else:
        files = run_files(answer["result"], answer["record"])
        if doc:
            files["testbed.toml"] = testbed_toml(doc, "bt-probe campaign")
        write_run(runs / task["id"], files)
        failures.pop(task["id"], None)
        outcome = answer["result"]["outcome"]
        progress.outcomes[outcome] += 1
        if outcome != "crossed":
            progress.failures += 1
    progress.done += 1


def _read_list(path: Path) -> list[dict[str, Any]]:
    if path.is_file():
        data = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(data, list):
            return [d for d in data if isinstance(d, dict)]
    return []


def _read_failures(out: Path) -> dict[str, str]:
    path = out / "failures.json"
    if path.is_file():
        data = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(data, dict):
            return {str(k): str(v) for k, v in data.items()}
    return {}


def summarise(
    spec: CampaignSpec,
    out: Path,
    tasks: list[dict[str, Any]],
    sessions: list[dict[str, Any]],
    failures: dict[str, str],
    reports: tuple[str, list[Path]] = ("none", []),
) -> dict[str, Any]:
    """summary.json, summary.md and the plots, over every finished run of the campaign;
    `reports` is the report policy and the reports written, which the summary links.

    The wall time and throughput are the last session's (the invocation that just ended);
    `sessions` lists every one, so a campaign resumed after a stop still shows its whole
    cost."""
    last = sessions[-1]
    walked, wall_s = last["walked"], last["wall_time_s"]
    walked_total = sum(x["walked"] for x in sessions)
    wall_total = sum(x["wall_time_s"] for x in sessions)
    rows = []
    for t in tasks:
        d = out / RUNS / t["id"]
        if not (d / "result.json").is_file():
            continue
        result = json.loads((d / "result.json").read_text(encoding="utf-8"))
        record = json.loads((d / "record.json").read_text(encoding="utf-8"))
        row = _row(t, result, record)
        if row["outcome"] == "fell":
            row["fall"] = _explain(t, result, record)
        rows.append(row)
    by_backend: dict[str, Any] = {}
    for backend in spec.backends:
        mine = [r for r in rows if r["backend"] == backend]
        by_backend[backend] = _aggregate(mine)
    summary = {
        "campaign": spec.describe(),
        "code": code_identity(),
        "engine": last["engine"],
        "workers": last["workers"],
        "runs": len(tasks),
        "finished": len(rows),
        "walked_now": walked,
        "skipped_as_finished": last["skipped_as_finished"],
        "errors": failures,
        "wall_time_s": wall_s,
        "walks_per_minute": _per_minute(walked, wall_s),
        "sessions": sessions,
        "all_sessions": {
            "walked": walked_total,
            "wall_time_s": round(wall_total, 2),
            "walks_per_minute": _per_minute(walked_total, wall_total),
        },
        "by_backend": by_backend,
        "falls": [
            {**{k: r[k] for k in ("id", "backend", "reason")}, **r["fall"]}
            for r in rows
            if r["outcome"] == "fell"
        ],
        "per_run": rows,
        "reports": [p.relative_to(out).as_posix() for p in reports[1]],
    }
    atomic.write_json(out / "summary.json", summary)
    md = _markdown(summary) + reports_markdown(out, reports[1], reports[0])
    atomic.write_text(out / "summary.md", "\n".join(md) + "\n")
    _plots(out, spec.backends, rows)
    return summary


def _explain(
    task: dict[str, Any], result: dict[str, Any], record: dict[str, Any]
) -> dict[str, Any]:
    """A fall's explanation (`bt_probe.run.falls`) against the terrain it was walked on."""
    from bt_probe.model.materials import load_materials

    return explain_fall(result, record, _testbed_of(task, load_materials)).to_json()


def _count(n: int | None) -> str:
    return "–" if n is None else str(n)


def _per_minute(walks: int, wall_s: float) -> float | None:
    return round(60.0 * walks / wall_s, 2) if walks and wall_s > 0 else None


def _row(task: dict[str, Any], result: dict[str, Any], record: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": task["id"],
        "terrain": task["terrain"],
        "backend": task["backend"],
        "outcome": result["outcome"],
        "reason": record.get("reason", ""),
        "distance_m": result["distance_m"],
        "steps": result["steps"],
        "probes": result["probes"],
        "collapses_encountered": result["collapses_encountered"],
        "collapses_detected": result["collapses_detected"],
        "collapses_detected_at_push": collapses_detected_at_push(record),
        "alerts": len(result["alerts"]),
        "min_margin_m": result["min_stability_margin_m"],
        "mean_margin_m": result["mean_stability_margin_m"],
        "sim_time_s": result["sim_time_s"],
        "wall_time_s": result["wall_time_s"],
    }


def _aggregate(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    rows = list(rows)
    outcomes = Counter(r["outcome"] for r in rows)
    met = sum(r["collapses_encountered"] or 0 for r in rows)
    found = sum(r["collapses_detected"] or 0 for r in rows)
    at_push = [
        r.get("collapses_detected_at_push") for r in rows if r["collapses_encountered"] is not None
    ]
    mins = [r["min_margin_m"] for r in rows if r["min_margin_m"] is not None]
    means = [r["mean_margin_m"] for r in rows if r["mean_margin_m"] is not None]
    return {
        "runs": len(rows),
        "outcomes": dict(sorted(outcomes.items())),
        "collapses_encountered": met,
        "collapses_detected": found,
        # None when some record predates the count (`result.collapses_detected_at_push`)
        "collapses_detected_at_push": None if None in at_push else sum(at_push),
        "alerts": sum(r["alerts"] for r in rows),
        "mean_stability_margin_m": round(statistics.fmean(means), 4) if means else None,
        "min_stability_margin_m": round(min(mins), 4) if mins else None,
    }


def _markdown(s: dict[str, Any]) -> list[str]:
    c = s["campaign"]
    md = [
        f"# Campaign: {c['tree']} over {c['terrains']}",
        "",
        f"{s['finished']} of {s['runs']} runs finished ({s['walked_now']} walked now on "
        f"{s['engine']}, {s['skipped_as_finished']} found finished); wall time "
        f"{s['wall_time_s']:.1f} s"
        + (f", {s['walks_per_minute']:.1f} walks per minute" if s["walks_per_minute"] else "")
        + "."
        + _sessions_line(s)
        + f" Walked by bt_probe {_code(s['code'])}.",
        "",
        "| backend | runs | crossed | stopped | fell | timeout | fault | collapses detected / "
        "met | of them at the push | alerts | mean margin | min margin |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for backend, a in s["by_backend"].items():
        o = a["outcomes"]
        md.append(
            f"| {backend} | {a['runs']} | {o.get('crossed', 0)} | {o.get('stopped', 0)} | "
            f"{o.get('fell', 0)} | {o.get('timeout', 0)} | {o.get('fault', 0)} | "
            f"{a['collapses_detected']} / {a['collapses_encountered']} | "
            f"{_count(a['collapses_detected_at_push'])} | {a['alerts']} | "
            f"{_cm(a['mean_stability_margin_m'])} | {_cm(a['min_stability_margin_m'])} |"
        )
    md += ["", f"## Falls ({len(s['falls'])})", ""]
    kinds = Counter(f["kind"] for f in s["falls"])
    if kinds:
        md += ["| kind | falls |", "|---|---|"]
        md += [f"| {k} | {n} |" for k, n in kinds.most_common()]
        md += ["", "Kinds: see `bt_probe.run.falls`.", ""]
    md += [f"- {f['id']} ({f['reason']}): {f['text']}" for f in s["falls"]] or ["None."]
    if s["errors"]:
        md += ["", f"## Runs that could not be walked ({len(s['errors'])})", ""]
        md += [f"- {k}: {v}" for k, v in sorted(s["errors"].items())]
    md += ["", "Plots: outcomes.png, margins.png. Every run: runs/<terrain>--<backend>/."]
    return md


def _sessions_line(s: dict[str, Any]) -> str:
    if len(s["sessions"]) < 2:
        return ""
    a = s["all_sessions"]
    rate = f", {a['walks_per_minute']:.1f} walks per minute" if a["walks_per_minute"] else ""
    return (
        f" Over all {len(s['sessions'])} sessions: {a['walked']} walks in "
        f"{a['wall_time_s']:.1f} s{rate}."
    )


def _cm(v: float | None) -> str:
    return "–" if v is None else f"{100 * v:.1f} cm"


def _plots(out: Path, backends: Iterable[str], rows: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ("crossed", "stopped", "fell", "timeout", "fault")
    backends = list(backends)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    width = 0.8 / max(1, len(backends))
    for k, backend in enumerate(backends):
        counts = Counter(r["outcome"] for r in rows if r["backend"] == backend)
        xs = [i + k * width for i in range(len(names))]
        ax.bar(xs, [counts.get(n, 0) for n in names], width, label=backend)
    ax.set_xticks([i + width * (len(backends) - 1) / 2 for i in range(len(names))], names)
    ax.set_ylabel("runs")
    ax.set_title("outcomes")
    ax.legend()
    _save(fig, out / "outcomes.png")
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for backend in backends:
        mins = [
            100 * r["min_margin_m"]
            for r in rows
            if r["backend"] == backend and r["min_margin_m"] is not None
        ]
        if mins:
            ax.hist(mins, bins=30, alpha=0.6, label=backend)
    ax.set_xlabel("smallest stability margin of a run (cm)")
    ax.set_ylabel("runs")
    ax.legend()
    _save(fig, out / "margins.png")


def _save(fig: Any, path: Path) -> None:
    """Write a finished figure as PNG, whole or not at all, and free it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic.replacing(path, ".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def regenerate(terrain: Terrain) -> str:
    """The TOML of a terrain, as a campaign writes it beside a run."""
    return testbed_toml(terrain.doc, "bt-probe campaign")
