"""The report page: its size, and how long headless Chromium takes to open it.

Run ``python bench/bench_report.py RUN [--repeats 5]`` from the repository root, with a run
directory (e.g. from ``bt-probe run --backend pybullet --out runs/pb-a``). It writes RUN's
report, then opens it in Debian's chromium (headless, through chromedriver) ``--repeats``
times and takes, each time, the moment the page's script has drawn everything
(``performance.now()`` since navigation). The baseline, opened alternately in the same
browser, is a page with the same inline Plotly script drawing one empty figure: the part of
the open time the report's own data and views add is the ratio. Writes
``bench/results/report.json``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
from pathlib import Path

from bench_common import machine, write_result

from bt_probe.run.report import write_report


def _browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--window-size=1400,1800"):  # fmt: skip
        options.add_argument(flag)
    driver_path = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    return webdriver.Chrome(service=Service(executable_path=driver_path), options=options)


def _open_ms(driver, url: str) -> float:
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get("about:blank")
    driver.get(url)
    WebDriverWait(driver, 120).until(
        lambda d: d.execute_script("return !!(window.btReport && window.btReport.readyMs)")
    )
    return float(driver.execute_script("return window.btReport.readyMs"))


def main() -> None:
    import plotly.offline

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    load = os.getloadavg()
    report = write_report(args.run)
    baseline = Path(tempfile.mkdtemp()) / "baseline.html"
    baseline.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><script>"
        + plotly.offline.get_plotlyjs()
        + "</script></head><body><div id='f'></div><script>"
        "Plotly.newPlot('f', [], {}); window.btReport = {readyMs: performance.now()};"
        "</script></body></html>",
        encoding="utf-8",
    )
    driver = _browser()
    try:
        _open_ms(driver, report.as_uri())  # the browser's own start-up out of the way
        base, page = [], []
        for _ in range(args.repeats):
            base.append(_open_ms(driver, baseline.as_uri()))
            page.append(_open_ms(driver, report.as_uri()))
    finally:
        driver.quit()
    b, p = statistics.median(base), statistics.median(page)
    out = {
        "run": str(args.run),
        "report_bytes": report.stat().st_size,
        "plotly_js_bytes": len(plotly.offline.get_plotlyjs().encode("utf-8")),
        "open_ms_median": round(p, 1),
        "baseline_open_ms_median": round(b, 1),
        "ratio": round(p / b, 2),
        "repeats": args.repeats,
        "machine": machine(load),
    }
    path = write_result("report", out)
    print(
        f"{report}: {out['report_bytes'] / 1e6:.2f} MB (Plotly's script "
        f"{out['plotly_js_bytes'] / 1e6:.2f} MB); opens in {p:.0f} ms median in headless "
        f"Chromium, against {b:.0f} ms for Plotly alone (ratio {p / b:.2f}) -> {path}"
    )


if __name__ == "__main__":
    main()
