"""Reports for the runs of an experiment or campaign, and the summary's links to them.

Every run gets one by default (`all`). The reports of one experiment or campaign share one
copy of Plotly's script (about 4.7 MB), `plotly-<version>.min.js` beside its summary, so each
report is its own data only (about 0.15 MB for a kinematic walk, less than its series.npz).
The directory as a whole still opens offline, and `bt-probe report RUN` still writes a page
that carries its own copy. `failed` writes reports only for the runs that fell, timed out,
faulted, raised an alert or missed a collapse; `none` for none.
"""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bt_probe.files import atomic

REPORT_POLICIES = ("all", "failed", "none")
DEFAULT_POLICY = "all"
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


def shared_plotly(out: Path) -> Path:
    """OUT's copy of Plotly's script, written once per Plotly version, for its reports."""
    import plotly

    from bt_probe.run.report.page import plotly_js

    path = out / f"plotly-{plotly.__version__}.min.js"
    if not path.is_file():
        atomic.write_text(path, plotly_js())
    return path


def write_run_report(run_dir: Path, policy: str, out: Path) -> Path | None:
    """RUN's report if `policy` wants one (written unless there already), sharing OUT's
    Plotly; None for a run without one (or not finished)."""
    from bt_probe.run.report.page import write_report

    if policy == "none" or not reports_available():
        return None
    path, result_file = run_dir / REPORT_NAME, run_dir / "result.json"
    if not result_file.is_file() or not (run_dir / "series.npz").is_file():
        return None
    if not wants_report(json.loads(result_file.read_text(encoding="utf-8")), policy):
        return None
    if not path.is_file():
        write_report(run_dir, path, plotly_file=shared_plotly(out))
    return path


def write_reports(run_dirs: Iterable[Path], policy: str, out: Path) -> list[Path]:
    """A report in each run directory under OUT that `policy` wants one for."""
    return [p for d in run_dirs if (p := write_run_report(d, policy, out)) is not None]


def reports_markdown(out: Path, reports: list[Path], policy: str) -> list[str]:
    """The summary's section linking each run's report (paths relative to `out`)."""
    md = ["", f"## Reports ({len(reports)}, --reports {policy})", ""]
    if policy != "none" and not reports_available():
        return [*md, "None: plotly is not installed (pip install 'bt_probe[report]')."]
    if not reports:
        return [*md, "None. `bt-probe report runs/<run>` makes one for any run."]
    rel = [p.relative_to(out).as_posix() for p in reports]
    return [*md, *(f"- [{r.rsplit('/', 2)[-2]}]({r})" for r in rel)]
