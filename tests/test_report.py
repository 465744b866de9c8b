"""`bt-probe report`: the page for a real run, opened in a real browser (Debian's chromium,
driven by Selenium through the system chromedriver; nothing downloads a browser)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bt_probe.run.runner import run_walk

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
#: `make test` installs the browser and sets BT_PROBE_REQUIRE_BROWSER=1: there a missing
#: browser fails the test instead of skipping it.
REQUIRED = os.environ.get("BT_PROBE_REQUIRE_BROWSER") == "1"
needs_browser = pytest.mark.skipif(
    (CHROMIUM is None or CHROMEDRIVER is None) and not REQUIRED,
    reason="Debian's chromium and chromium-driver (make test installs them)",
)
SHOTS = Path(__file__).resolve().parents[1] / "build" / "screenshots"


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A region-aware walk over double-collapse (two collapses, then the safe stop)."""
    run = tmp_path_factory.mktemp("report") / "run"
    run_walk("probe_walk", "double-collapse", out=run)
    done = subprocess.run(
        [sys.executable, "-m", "bt_probe", "report", str(run)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "report ->" in done.stdout
    return run / "report.html"


def test_the_page_holds_everything_and_loads_nothing(report: Path) -> None:
    page = report.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    # no element of the page loads anything from outside the file
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)\s*=""", page)
    assert "@import" not in page
    # no URL in the file but XML namespace names, outside Plotly's own script (which carries
    # map-tile and font addresses for trace types a report never draws)
    import plotly.offline

    plotly_js = plotly.offline.get_plotlyjs()
    assert page.count(plotly_js) == 1
    ours = page.replace(plotly_js, "")
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", ours))
    assert urls <= {"http://www.w3.org/2000/svg", "http://www.w3.org/1999/xlink"}, urls
    # the outcome and its reason at the top, the probe table, the tree drawing
    head = page[page.index("<body>") : page.index('id="cursor-bar"')]
    assert "stopped" in head and "the alternative foothold collapsed" in head
    assert page.count('<tr data-start="') == 2  # one row a probe: each foothold's lead spot
    assert "<svg" in page and 'id="bt-data"' in page


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (
        "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--window-size=1400,1800",
        # the network is off: any request to a host fails at once
        "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=http://127.0.0.1:9",
    ):  # fmt: skip
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def _fills(driver) -> list[str]:
    return driver.execute_script(
        "return window.btReport.data.node_ids"
        ".map(id => { const g = document.getElementById(id);"
        " const s = g && g.querySelector('polygon, ellipse, path');"
        " return s ? s.getAttribute('fill') : null; });"
    )


@needs_browser
def test_the_report_in_chromium(report: Path, browser) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait

    browser.get(report.as_uri())
    WebDriverWait(browser, 60).until(
        lambda d: d.execute_script("return !!window.btReport && window.btReport.tick() >= 0")
    )
    # both figures drew, offline: Plotly made its SVG, and the page fetched nothing
    assert browser.execute_script("return document.querySelectorAll('#plan .main-svg').length") > 0
    assert browser.execute_script("return document.querySelectorAll('#time .main-svg').length") > 0
    fetched = browser.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)"
    )
    assert [u for u in fetched if not u.startswith(("file:", "data:", "blob:"))] == []
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == []

    n = browser.execute_script("return window.btReport.ticks")
    assert browser.execute_script("return window.btReport.tick()") == n - 1  # opens at the end
    slider = browser.find_element(By.ID, "cursor")
    # to the start, by keyboard on the slider as a user would: nothing has run yet
    slider.send_keys(Keys.HOME)
    assert browser.execute_script("return window.btReport.tick()") == 0
    at_start = _fills(browser)
    cursor_start = browser.execute_script(
        "return document.getElementById('time').layout.shapes[0].x0"
    )
    label_start = browser.find_element(By.ID, "cursor-label").text
    # a click on the first probe's row in the table jumps to it
    browser.find_element(By.CSS_SELECTOR, "#probes tbody tr").click()
    k = browser.execute_script("return window.btReport.tick()")
    assert 0 < k < n - 1
    during_probe = _fills(browser)
    cursor_probe = browser.execute_script(
        "return document.getElementById('time').layout.shapes[0].x0"
    )
    assert cursor_probe > cursor_start
    assert during_probe != at_start
    assert "#ffd966" in during_probe  # a node RUNNING
    label = browser.find_element(By.ID, "cursor-label").text
    assert label != label_start and "probe primary" in label
    # the plan view's feet moved with the cursor
    feet = browser.execute_script(
        "const p = document.getElementById('plan');"
        "return p.data[p.data.findIndex(d => d.name === 'feet now')].x.length"
    )
    assert feet == 6
    # the time plots drew every tick of each series from the page's packed data
    lengths = browser.execute_script(
        "return document.getElementById('time').data.filter(d => d.meta && d.meta.series)"
        ".map(d => [d.x.length, d.y.length])"
    )
    # 6 loads, 6 limits and the margin
    assert len(lengths) == 13 and all(pair == [n, n] for pair in lengths)
    slider.send_keys(Keys.END)
    assert _fills(browser) != during_probe
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.find_element(By.CSS_SELECTOR, "#probes tbody tr").click()
    browser.execute_script("window.scrollTo(0, 0)")
    assert browser.save_screenshot(str(SHOTS / "report.png"))
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []


@needs_browser
def test_the_report_of_a_fall(tmp_path: Path, browser) -> None:
    """plain_walk (no probing) falls on experiment-a: the page says so first, marks the
    collapsed region, and works in the browser like any other."""
    from selenium.webdriver.support.ui import WebDriverWait

    from bt_probe.run.report import write_report

    run = tmp_path / "fell"
    walk = run_walk("plain_walk", "experiment-a", out=run)
    assert walk.outcome == "fell"
    page = write_report(run).read_text(encoding="utf-8")
    head = page[page.index("<body>") : page.index('id="cursor-bar"')]
    assert '<div class="outcome fell"><b>fell</b>' in head and "put weight on" in head
    assert "fall" in head  # the fall alert is listed
    browser.get((run / "report.html").as_uri())
    WebDriverWait(browser, 60).until(lambda d: d.execute_script("return !!window.btReport"))
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []
    # the plan view drew the region the foot broke as collapsed (a dashed red outline)
    dashed = browser.execute_script(
        "return document.getElementById('plan').layout.shapes"
        ".filter(s => s.line && s.line.dash === 'dash').length"
    )
    assert dashed >= 1


@needs_browser
def test_reports_of_an_experiment_share_one_plotly(tmp_path: Path, browser) -> None:
    """An experiment's reports load the one copy of Plotly beside its summary, a local file,
    and work as the standalone page does."""
    import plotly
    from selenium.webdriver.support.ui import WebDriverWait

    out = tmp_path / "A"
    done = subprocess.run(
        [sys.executable, "-m", "bt_probe", "experiment", "A", "--runs", "2", "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    shared = out / f"plotly-{plotly.__version__}.min.js"
    assert shared.read_text(encoding="utf-8") == plotly.offline.get_plotlyjs()
    reports = sorted(out.glob("runs/*/report.html"))
    assert len(reports) == len(list((out / "runs").iterdir())) > 0  # every run has one
    md = (out / "summary.md").read_text(encoding="utf-8")
    for page in reports:
        text = page.read_text(encoding="utf-8")
        assert f'<script src="../../{shared.name}"></script>' in text
        assert len(text) < len(shared.read_text(encoding="utf-8")) / 4
        assert f"]({page.relative_to(out).as_posix()})" in md
    browser.get(reports[0].as_uri())
    WebDriverWait(browser, 60).until(
        lambda d: d.execute_script("return !!window.btReport && window.btReport.tick() >= 0")
    )
    fetched = browser.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)"
    )
    assert [u for u in fetched if not u.startswith(("file:", "data:", "blob:"))] == []
    assert browser.execute_script("return document.querySelector('script[src]').src") == (
        shared.as_uri()
    )
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []
    assert browser.execute_script("return document.querySelectorAll('#time .main-svg').length") > 0


def test_report_errors_are_one_line(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "bt_probe", "report", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "not a run directory" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    (tmp_path / "r").mkdir()
    for name in ("result.json", "record.json", "ticks.json"):
        (tmp_path / "r" / name).write_text("{}")
    done = subprocess.run([*cmd[:-1], str(tmp_path / "r")], capture_output=True, text=True)
    assert done.returncode == 2 and "series.npz" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "r" / "report.html").exists()
