"""The report page: one HTML file with its data, Plotly and its own script inside.

Plotly because it writes figures that work offline from one inline script (the Python package
carries plotly.js), and its JavaScript API moves a cursor across several figures in a few
calls (`Plotly.restyle`, `Plotly.relayout`); Bokeh would need a server or CustomJS callbacks
for the same. The tree is graphviz's SVG (`bt.render.svg_with_ids`), coloured by the page.
"""

from __future__ import annotations

import base64
import gzip
import html
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.bt.render import svg_with_ids
from bt_probe.bt.tick_statuses import displayed, parents
from bt_probe.errors import BtProbeError
from bt_probe.files import atomic
from bt_probe.run.report.figures import OUTCOME_COLOURS, plan_view, time_view
from bt_probe.run.report.run_view import RunView, run_view

_STYLE = """
body { font-family: Helvetica, Arial, sans-serif; margin: 16px; color: #222; }
h1 { font-size: 20px; margin: 0 0 4px 0; }
.outcome { font-size: 16px; padding: 8px 12px; border-radius: 6px; margin: 8px 0; }
.crossed { background: #e3f5e6; } .stopped { background: #fff4d6; }
.fell, .fault, .timeout { background: #fbe1e1; }
table { border-collapse: collapse; font-size: 12px; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f2f2f2; } td.l, th.l { text-align: left; }
#figures { display: flex; flex-wrap: wrap; gap: 12px; }
#plan { flex: 1 1 520px; min-width: 420px; } #tree { flex: 1 1 520px; min-width: 420px;
  max-height: 620px; overflow: auto; border: 1px solid #ddd; }
#tree svg { width: 100%; height: auto; }
#cursor-bar { position: sticky; top: 0; background: #fff; padding: 6px 0; z-index: 10;
  border-bottom: 1px solid #ddd; }
#cursor { width: 70%; } #cursor-label { font-size: 12px; font-family: monospace; }
#probes tbody tr { cursor: pointer; } #probes tbody tr.now { background: #fff3b0; }
.legend span { display: inline-block; padding: 1px 6px; margin-right: 4px; border: 1px solid #aaa; }
"""


def _figures_row(run: RunView) -> dict[str, Any]:
    return {"plan": plan_view(run), "time": time_view(run)}


def _rounded(values: np.ndarray, digits: int) -> list[Any]:
    """Rounded, with NaN and inf as None (JSON has neither)."""
    out = np.round(np.asarray(values, dtype=float), digits)
    return [None if not math.isfinite(v) else v for v in out.tolist()]


def _data(run: RunView, node_ids: list[str]) -> dict[str, Any]:
    """The columns the page's script draws and moves the cursor through, one entry per tick."""
    s, ticks = run.series, run.ticks
    rows = displayed(ticks["statuses"], ticks["ticked"], parents(list(run.tree.iterate())))
    feet = np.round(s["feet"].astype(float), 4)
    legs = range(s["load"].shape[1])
    return {
        "t": np.round(s["t"], 4).tolist(),
        "load": [_rounded(s["load"][:, i], 2) for i in legs],
        "limit": [_rounded(s["limit"][:, i], 2) for i in legs],
        "margin": _rounded(s["margin"], 4),
        "legs": [str(x) for x in s["legs"]],
        "fx": feet[:, :, 0].tolist(),
        "fy": feet[:, :, 1].tolist(),
        "stance": ["".join("1" if v else "0" for v in row) for row in s["stance"]],
        "cx": np.round(s["com"][:, 0].astype(float), 4).tolist(),
        "cy": np.round(s["com"][:, 1].astype(float), 4).tolist(),
        "statuses": rows,
        "node_ids": node_ids,
        "paths": [str(p) for p in s["paths"]],
        "node": s["node"].tolist(),
        "start_tick": len(rows) - 1,
    }


def _json_script(element_id: str, data: Any) -> str:
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, default=_plain)
    text = text.replace("</", "<\\/")  # a string can never close the script element
    return f'<script id="{element_id}" type="application/json">{text}</script>'


def _packed_json_script(element_id: str, data: Any) -> str:
    """`data` as gzipped JSON in base64, which the page unpacks with the browser's own
    DecompressionStream: a tick-by-tick walk's columns shrink about fivefold."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, default=_plain)
    packed = base64.b64encode(gzip.compress(text.encode("utf-8"), mtime=0)).decode("ascii")
    return f'<script id="{element_id}" type="application/gzip+base64">{packed}</script>'


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot put {type(value).__name__} in the report")


def _summary(run: RunView) -> str:
    r, rec = run.result, run.record
    e = html.escape
    head = (
        f"<h1>{e(r['tree'])} on {e(r['testbed'])}: {e(r['backend'])} backend, seed {r['seed']}</h1>"
    )
    outcome = (
        f'<div class="outcome {e(r["outcome"])}"><b>{e(r["outcome"])}</b>: {e(rec["reason"])}</div>'
    )
    collapses = (
        "n/a"
        if r.get("collapses_encountered") is None
        else f"{r['collapses_detected']} of {r['collapses_encountered']} detected"
    )
    later = sum(1 for c in rec.get("collapses") or [] if c.get("detected") == "test")
    if later:
        collapses += f" ({later} by a later spot of the foothold whose push broke it)"

    def cm(v: float | None) -> str:
        return "n/a" if v is None else f"{100 * v:.1f} cm"

    cells = [
        ("distance", f"{r['distance_m']:.2f} m"),
        ("steps", str(r["steps"])),
        ("probes", str(r["probes"])),
        ("collapses", collapses),
        (
            "margin mean / min",
            f"{cm(r['mean_stability_margin_m'])} / {cm(r['min_stability_margin_m'])}",
        ),
        ("alerts", str(len(r["alerts"]))),
        ("simulated time", f"{r['sim_time_s']:.1f} s"),
        ("wall time", f"{r['wall_time_s']:.1f} s"),
    ]
    table = "<table><tr>" + "".join(f"<th>{e(k)}</th>" for k, _ in cells) + "</tr><tr>"
    table += "".join(f"<td>{e(v)}</td>" for _, v in cells) + "</tr></table>"
    alerts = ""
    if r["alerts"]:
        items = "".join(
            f"<li>t = {a['time_s']:.2f} s: {e(a['kind'])}"
            + (f" on {e(a['leg'])}" if a["leg"] else "")
            + (f", {a['value']} against {a['limit']}" if a["value"] is not None else "")
            + "</li>"
            for a in r["alerts"]
        )
        alerts = f"<p>Alerts:</p><ul>{items}</ul>"
    return head + outcome + table + alerts


def _probe_table(run: RunView) -> str:
    e = html.escape
    head = (
        "<tr><th>#</th><th class=l>leg</th><th class=l>foothold</th><th>behind P (cm)</th>"
        "<th>x (m)</th><th>y (m)</th><th>t (s)</th><th>target (N)</th><th>max force (N)</th>"
        "<th>disp at max (mm)</th><th>end disp (mm)</th><th>end force (N)</th>"
        "<th>give way (%)</th><th class=l>decision</th><th class=l>detector</th>"
        "<th>p(collapse)</th></tr>"
    )
    rows = []
    for i, p in enumerate(run.record["probes"], start=1):
        f = list(p["features"]) or [math.nan] * 4  # empty: nothing was pushed
        give_way = f"{100 * f[4]:.1f}" if len(f) > 4 else ""  # records before give_way: four
        prob = "" if p.get("probability") is None else f"{p['probability']:.3f}"
        colour = OUTCOME_COLOURS.get(p["outcome"], "#888")
        rows.append(
            f'<tr data-start="{p["t_start"]}" data-end="{p["t_end"]}"><td>{i}</td>'
            f"<td class=l>{e(p['leg'])}</td><td class=l>{e(p['foothold'])}</td>"
            f"<td>{100 * (p.get('behind_m') or 0.0):.1f}</td><td>{p['x']:.3f}</td>"
            f"<td>{p['y']:.3f}</td><td>{p['t_start']:.2f}</td><td>{p['target_force_n']:.1f}</td>"
            f"<td>{f[0]:.1f}</td><td>{1000 * f[1]:.1f}</td><td>{1000 * f[2]:.1f}</td>"
            f"<td>{f[3]:.1f}</td><td>{give_way}</td>"
            f"<td class=l style='color:{colour}'><b>{e(p['outcome'])}</b></td>"
            f"<td class=l>{e(p.get('detector') or '')}</td><td>{prob}</td></tr>"
        )
    body = "".join(rows) or "<tr><td colspan=16 class=l>no probes</td></tr>"
    return f'<table id="probes"><thead>{head}</thead><tbody>{body}</tbody></table>'


def plotly_js() -> str:
    """Plotly's script, from the installed plotly package (never a CDN)."""
    try:
        import plotly.offline
    except ImportError:
        raise BtProbeError("bt-probe report needs plotly: pip install 'bt_probe[report]'") from None
    return str(plotly.offline.get_plotlyjs())


def report_html(run: RunView, plotly_src: str | None = None) -> str:
    """The whole page for one run. Plotly's script is inside it, or, with `plotly_src`, loaded
    from that relative path (the copy an experiment or campaign shares among its reports)."""
    plotly = (
        f"<script>{plotly_js()}</script>"
        if plotly_src is None
        else f'<script src="{html.escape(plotly_src)}"></script>'
    )
    svg, node_ids = svg_with_ids(run.tree, title="")
    svg = svg[svg.index("<svg") :]  # graphviz's XML prolog and doctype do not belong in HTML
    script = resources.files("bt_probe.run.report").joinpath("cursor.js").read_text("utf-8")
    legend = "".join(
        f'<span style="background:{c}">{n}</span>'
        for n, c in (("SUCCESS", "#9be29b"), ("FAILURE", "#f08c8c"), ("RUNNING", "#ffd966"),
                     ("not ticked / IDLE", "#ececec"))
    )  # fmt: skip
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>bt-probe report: {html.escape(str(run.path))}</title>",
        f"<style>{_STYLE}</style>",
        plotly,
        "</head><body>",
        _summary(run),
        '<div id="cursor-bar"><button id="play" type="button">play</button> ',
        '<input id="cursor" type="range" min="0" max="0" step="1" value="0" '
        'aria-label="time cursor"> <span id="cursor-label"></span></div>',
        '<div id="figures"><div id="plan"></div>',
        f'<div id="tree"><div class="legend">{legend}</div>{svg}</div></div>',
        '<div id="time"></div>',
        "<h2>Probes</h2>",
        _probe_table(run),
        _json_script("bt-figures", _figures_row(run)),
        _packed_json_script("bt-data", _data(run, node_ids)),
        f"<script>{script}</script>",
        "</body></html>",
    ]
    return "\n".join(parts)


def write_report(
    run_dir: str | Path, out: str | Path | None = None, plotly_file: Path | None = None
) -> Path:
    """Write RUN's report (default RUN/report.html), whole or not at all; returns its path.
    With `plotly_file` (an existing plotly.min.js) the page loads that file instead of
    carrying its own copy."""
    run_dir = Path(run_dir)
    path = Path(out) if out is not None else run_dir / "report.html"
    if path.suffix.lower() not in (".html", ".htm"):
        raise BtProbeError(f"{path}: a report is an .html file")
    src = None
    if plotly_file is not None:
        src = Path(os.path.relpath(plotly_file.resolve(), path.resolve().parent)).as_posix()
    page = report_html(run_view(run_dir), src)
    atomic.write_text(path, page)
    return path
