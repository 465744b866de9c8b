"""Reports for the runs of an experiment or campaign, and the summary's links to them.

A report holds Plotly's script (about 4.7 MB), so a thousand-run campaign does not write one
per run by default: `failed` (the default) writes one for every run that fell, timed out,
faulted, raised an alert or missed a collapse: the runs someone will want to look at. `all`
writes one for every run, `none` for none; `bt-probe report RUN` makes any other later.
"""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

REPORT_POLICIES = ("failed", "all", "none")
REPORT_NAME = "report.html"


def wants_report(result: dict[str, Any], policy: str) -> bool:
    """Whether a run with this result.json gets a report under `policy`."""
    if policy == "all":
        return True
    if policy == "none":
        return False
    missed = (result.get("collapses_encountered") or 0) > (result.get("collapses_detected") or 0)
    return (
        result.get("outcome") in ("fell", "timeout", "fault")
        or bool(result.get("alerts"))
        or missed
    )


def reports_available() -> bool:
    """Whether plotly, which reports need, is installed (the `report` extra)."""
    return importlib.util.find_spec("plotly") is not None


def write_reports(run_dirs: Iterable[Path], policy: str) -> list[Path]:
    """A report in each run directory that `policy` wants one for (and has none yet)."""
    from bt_probe.run.report.page import write_report

    if policy == "none" or not reports_available():
        return []
    written = []
    for d in run_dirs:
        path = d / REPORT_NAME
        result_file = d / "result.json"
        if not result_file.is_file() or not (d / "series.npz").is_file():
            continue
        result = json.loads(result_file.read_text(encoding="utf-8"))
        if not wants_report(result, policy):
            continue
        if not path.is_file():
            write_report(d, path)
        written.append(path)
    return written


def reports_markdown(out: Path, reports: list[Path], policy: str) -> list[str]:
    """The summary's section linking each run's report (paths relative to `out`)."""
    md = ["", f"## Reports ({len(reports)}, --reports {policy})", ""]
    if policy != "none" and not reports_available():
        return [*md, "None: plotly is not installed (pip install 'bt_probe[report]')."]
    if not reports:
        return [*md, "None. `bt-probe report runs/<run>` makes one for any run."]
    rel = [p.relative_to(out).as_posix() for p in reports]
    return [*md, *(f"- [{r.rsplit('/', 2)[-2]}]({r})" for r in rel)]
