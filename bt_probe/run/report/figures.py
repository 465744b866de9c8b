"""The report's Plotly figures: the plan view of the testbed, and loads and margin over time.

Each figure is a plain dict (`fig.to_plotly_json()`), embedded in the page as JSON. Traces the
time cursor moves have a `name` the page's script looks them up by (`CURSOR_TRACES`), and the
time figure's first shape is the cursor line. Traces of a whole series carry no points: their
`meta.series` names the page data's columns to draw (`{"x": "t", "y": ["load", 2]}`), so each
column is written once however many traces share it, and Plotly does not validate thousands of
points in Python.
"""

from __future__ import annotations

from typing import Any

from bt_probe.run.report.run_view import RunView
from bt_probe.walk.records import spot_words

#: Fill colours by material; others get FALLBACK_COLOUR.
MATERIAL_COLOURS = {
    "wood": "#d9c7a3",
    "balsa": "#f2a65a",
    "peat": "#8c6d46",
    "styrofoam": "#b9d7f0",
    "thin_ice": "#9fe0e6",
    "hard_ice": "#5fb8c2",
    "gravel": "#9e9e9e",
    "sand": "#e8d48b",
}
FALLBACK_COLOUR = "#c7a0d9"
OUTCOME_COLOURS = {"held": "#2e9e44", "collapsed": "#d62728", "untested": "#ff9f1c"}
FOOTHOLD_SYMBOLS = {"start": "circle-open", "tested": "square", "rejected": "x"}
#: Names of the traces that follow the cursor: plan view (feet, support polygon, CoM).
CURSOR_TRACES = ("feet now", "support now", "CoM now")


def series_ref(x: str | list[Any], y: str | list[Any]) -> dict[str, Any]:
    """A trace's `meta` naming its columns in the page data: a name, or [name, index]."""
    return {"series": {"x": x, "y": y}}


def plan_view(run: RunView) -> dict[str, Any]:
    """The testbed from above: regions by material, footholds and probes by outcome, the CoM
    path, and (moved by the cursor) the feet, their support polygon and the CoM."""
    import plotly.graph_objects as go

    tb, rec = run.testbed, run.record
    fig = go.Figure()
    half = tb.width / 2.0
    fig.add_shape(
        type="rect",
        x0=0,
        y0=-half,
        x1=tb.length,
        y1=half,
        layer="below",
        fillcolor=MATERIAL_COLOURS.get(tb.surface.name, FALLBACK_COLOUR),
        line={"color": "#555"},
    )
    collapsed = {c["region"]: c for c in rec.get("collapses") or []}
    shown: set[str] = {tb.surface.name}
    fig.add_trace(_legend_swatch(tb.surface.name))
    for region in tb.regions:
        name = region.material.name
        x0, x1 = region.x - region.size_x / 2, region.x + region.size_x / 2
        y0, y1 = region.y - region.size_y / 2, region.y + region.size_y / 2
        broke = collapsed.get(region.index)
        fig.add_shape(
            type="rect",
            x0=x0,
            y0=y0,
            x1=x1,
            y1=y1,
            layer="below",
            fillcolor=MATERIAL_COLOURS.get(name, FALLBACK_COLOUR),
            opacity=0.9,
            line={
                "color": "#d62728" if broke else "#555",
                "dash": "dash" if broke else "solid",
                "width": 2 if broke else 1,
            },
        )
        text = f"{region.name}: {name}" + (
            f", collapsed at t = {broke['time']:.2f} s under {broke['leg']}" if broke else ""
        )
        fig.add_trace(
            go.Scatter(
                x=[region.x],
                y=[region.y],
                mode="markers",
                marker={"size": 1, "opacity": 0},
                hovertext=[text],
                hoverinfo="text",
                showlegend=False,
            )
        )
        if name not in shown:
            shown.add(name)
            fig.add_trace(_legend_swatch(name))
    fig.add_trace(
        go.Scatter(
            x=[],
            y=[],
            meta=series_ref("cx", "cy"),
            mode="lines",
            name="CoM path",
            line={"color": "#1f3b73", "width": 1.5},
        )
    )
    footholds, probes = rec["footholds"], rec["probes"]
    states = [*FOOTHOLD_SYMBOLS, *sorted({f["state"] for f in footholds} - set(FOOTHOLD_SYMBOLS))]
    for state in states:
        symbol = FOOTHOLD_SYMBOLS.get(state)
        marker = (
            {"symbol": symbol, "size": 9, "color": "#333", "line": {"width": 1.5, "color": "#333"}}
            if symbol
            else {"symbol": "diamond", "size": 8}
        )
        fh = [f for f in footholds if f["state"] == state]
        _add_points(fig, fh, f"foothold: {state}", marker, [_foothold_text(f) for f in fh])
    for outcome, colour in OUTCOME_COLOURS.items():
        pr = [p for p in probes if p["outcome"] == outcome]
        marker = {"symbol": "x" if outcome == "collapsed" else "circle", "size": 8, "color": colour}
        _add_points(fig, pr, f"probe: {outcome}", marker, [_probe_text(p) for p in pr])
    fig.add_trace(
        go.Scatter(
            x=[],
            y=[],
            mode="lines",
            name="support now",
            fill="toself",
            fillcolor="rgba(46,158,68,0.15)",
            line={"color": "#2e9e44", "width": 1.5},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=[],
            y=[],
            mode="markers+text",
            name="feet now",
            text=[],
            textposition="top center",
            marker={"size": 10, "color": [], "line": {"width": 1, "color": "#000"}},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=[],
            y=[],
            mode="markers",
            name="CoM now",
            marker={"symbol": "star", "size": 14, "color": "#1f3b73"},
        )
    )
    fig.add_vline(x=tb.goal_x, line={"color": "#2e9e44", "dash": "dot"}, annotation_text="goal")
    fig.update_layout(
        title="Plan view",
        height=460,
        margin={"l": 50, "r": 10, "t": 40, "b": 40},
        xaxis={"title": "x (m)", "constrain": "domain"},
        yaxis={"title": "y (m)", "scaleanchor": "x", "scaleratio": 1},
        legend={"font": {"size": 10}},
        template="plotly_white",
    )
    return fig.to_plotly_json()


def _add_points(
    fig: Any, items: list[dict[str, Any]], name: str, marker: dict[str, Any], text: list[str]
) -> None:
    """Markers at the items' x, y (none added for no items), hovering `text`."""
    import plotly.graph_objects as go

    if items:
        fig.add_trace(
            go.Scatter(
                x=[i["x"] for i in items],
                y=[i["y"] for i in items],
                mode="markers",
                name=name,
                marker=marker,
                hovertext=text,
                hoverinfo="text",
            )
        )


def _legend_swatch(material: str) -> Any:
    import plotly.graph_objects as go

    return go.Scatter(
        x=[None],
        y=[None],
        mode="markers",
        name=material,
        marker={
            "symbol": "square",
            "size": 12,
            "color": MATERIAL_COLOURS.get(material, FALLBACK_COLOUR),
        },
    )


def _foothold_text(f: dict[str, Any]) -> str:
    limit = "" if f.get("limit_n") is None else f", limit {f['limit_n']:.1f} N"
    by = f" by {f['probed_by']}" if f.get("probed_by") else ""
    return f"foothold {f['id']}: {f['state']}{by}{limit}"


def _probe_text(p: dict[str, Any]) -> str:
    behind = p.get("behind_m") or 0.0
    spot = f",{spot_words(behind, 'P')}" if behind else ""
    prob = "" if p.get("probability") is None else f", p(collapse) {p['probability']:.3f}"
    return (
        f"{p['leg']} {p['foothold']}{spot}: {p['outcome']} at {p['features'][0]:.1f} N"
        f" (target {p['target_force_n']:.1f} N){prob}, t = {p['t_start']:.2f} s"
    )


def time_view(run: RunView) -> dict[str, Any]:
    """Each leg's load against its foothold's limit, and the stability margin, over time; the
    probes shaded on their leg's row, alerts marked, and the cursor as the first shape."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    s, res, rec = run.series, run.result, run.record
    legs = [str(leg) for leg in s["legs"]]
    rows = len(legs) + 1
    fig = make_subplots(
        rows=rows,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.012,
        subplot_titles=[*(f"{leg}: load and limit (N)" for leg in legs), "stability margin (m)"],
    )
    fig.add_shape(
        type="line",
        x0=0,
        x1=0,
        xref="x",
        y0=0,
        y1=1,
        yref="paper",
        line={"color": "#000", "width": 1.5},
    )
    for i, leg in enumerate(legs):
        row = i + 1
        fig.add_trace(
            go.Scatter(
                x=[],
                y=[],
                meta=series_ref("t", ["load", i]),
                name=f"{leg} load",
                mode="lines",
                line={"color": "#1f77b4", "width": 1},
                legendgroup="load",
                showlegend=i == 0,
            ),
            row=row,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=[],
                y=[],
                meta=series_ref("t", ["limit", i]),
                name=f"{leg} limit",
                mode="lines",
                line={"color": "#d62728", "width": 1, "dash": "dot"},
                legendgroup="limit",
                showlegend=i == 0,
            ),
            row=row,
            col=1,
        )
        for p in rec["probes"]:
            if p["leg"] == leg:
                fig.add_vrect(
                    x0=p["t_start"],
                    x1=p["t_end"],
                    row=row,
                    col=1,
                    line_width=0,
                    opacity=0.25,
                    fillcolor=OUTCOME_COLOURS.get(p["outcome"], "#888"),
                )
    fig.add_trace(
        go.Scatter(
            x=[],
            y=[],
            meta=series_ref("t", "margin"),
            name="margin",
            mode="lines",
            line={"color": "#2e9e44"},
        ),
        row=rows,
        col=1,
    )
    alerts = res.get("alerts") or []
    for a in alerts:
        if a["leg"] in legs and a["value"] is not None:
            fig.add_trace(
                go.Scatter(
                    x=[a["time_s"]],
                    y=[a["value"]],
                    mode="markers",
                    name=f"alert: {a['kind']}",
                    marker={"symbol": "x", "size": 11, "color": "#d62728"},
                    hovertext=[f"{a['kind']} on {a['leg']}: {a['value']} (limit {a['limit']})"],
                    hoverinfo="text",
                    showlegend=False,
                ),
                row=legs.index(a["leg"]) + 1,
                col=1,
            )
        else:
            fig.add_vline(
                x=a["time_s"],
                line={"color": "#d62728", "dash": "dash"},
                annotation_text=a["kind"],
            )
    fig.update_layout(
        height=140 * rows,
        margin={"l": 50, "r": 10, "t": 30, "b": 40},
        template="plotly_white",
        legend={"orientation": "h", "y": 1.02, "x": 0},
    )
    fig.update_annotations(font_size=11)
    fig.update_xaxes(title_text="t (s)", row=rows, col=1)
    return fig.to_plotly_json()
