"""`bt-probe report RUN`: one self-contained HTML page that shows a walk (docs/seeing-a-walk.md).

`run_view` reads a run directory; `figures` makes its Plotly figures; `page` puts them, the
tree drawing, the probe table and the data for the time cursor into one file that opens
offline (Plotly's script inline, no CDN).
"""

from bt_probe.run.report.page import write_report

__all__ = ["write_report"]
