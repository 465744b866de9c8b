"""The docs site builds with no warning, and its generated pages say what the code says.

`mkdocs build --strict` (as `make docs` runs it) into a temporary directory: a broken link, a
page left out of the nav, or a docstring mkdocstrings cannot read fails here with mkdocs'
own warning text. Then the built pages are read back: one HTML page per Markdown page, the
behaviour catalogue lists exactly the nodes `bt-probe nodes` prints, and the API reference
holds the public API's docstrings (bt_probe.behaviours' too, which Griffe reaches only
through docs/hooks/griffe_package_dirs.py).
"""

from __future__ import annotations

import html
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import bt_probe

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GENERATED = ["reference/nodes.md"]  # written at build time by docs/hooks/node_catalogue.py


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    try:
        import mkdocs  # noqa: F401
    except ImportError:
        pytest.fail("mkdocs is not installed: pip install -e '.[docs]' (the dev extra has it)")
    out = tmp_path_factory.mktemp("docs") / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{log}"
    assert "WARNING" not in log, log
    return out


def _text(page: Path) -> str:
    """A built page's article as plain text, whitespace collapsed."""
    body = page.read_text(encoding="utf-8")
    body = body[body.index("<article") : body.index("</article>")]
    text = " ".join(html.unescape(re.sub(r"<[^>]+>", " ", body)).split())
    return re.sub(r" ([,.;:)])", r"\1", text)  # no space left where a tag ended before them


def _plain(docstring_line: str) -> str:
    return " ".join(docstring_line.replace("`", "").split())


def test_every_markdown_page_is_built_once(site: Path) -> None:
    sources = [
        p.relative_to(DOCS).as_posix()
        for p in DOCS.rglob("*.md")
        if p.relative_to(DOCS).parts[0] != "hooks"
    ]
    expected = {
        "index.html" if md == "index.md" else md.removesuffix(".md") + "/index.html"
        for md in [*sources, *GENERATED]
    }
    built = {p.relative_to(site).as_posix() for p in site.rglob("*.html")} - {"404.html"}
    assert built == expected
    assert len(built) >= 25


def test_the_catalogue_lists_every_node_bt_probe_nodes_prints(site: Path) -> None:
    palette = subprocess.run(
        [sys.executable, "-m", "bt_probe", "nodes"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    printed = re.findall(
        r'^\s*<(?:Action|Condition|Control|Decorator|SubTree) ID="([^"]+)"', palette, re.M
    )
    page = (site / "reference" / "nodes" / "index.html").read_text(encoding="utf-8")
    headings = re.findall(r'<h4 class="bt-node" id="[^"]*">([^<]+)<', page)
    assert sorted(headings) == sorted(printed)
    assert len(headings) == len(bt_probe.default_registry().names())
    text = _text(site / "reference" / "nodes" / "index.html")
    assert f"This page lists {len(printed)} nodes" in text
    # grouped by origin, then kind; a port row as the registry declares it
    assert text.index("bt_probe's walking behaviours") < text.index("BehaviorTree.CPP built-ins")
    assert "spots input std::string point what is tested: the probe point alone" in text
    assert "msec input int required how long to sleep, in ms. At least 0." in text


def test_the_api_reference_holds_the_public_docstrings(site: Path) -> None:
    text = _text(site / "reference" / "api" / "index.html")
    for obj in (bt_probe.run_walk, bt_probe.load_tree, bt_probe.WalkBehaviour, bt_probe.Port):
        first = _plain(inspect.getdoc(obj).splitlines()[0])
        assert first in text, obj
    assert "Walk robot across testbed with tree on backend, as bt-probe run does." in text
    pieces = _text(site / "reference" / "probing" / "index.html")
    assert "Lower foot index onto point and push along gravity" in pieces


def test_getting_started_is_the_second_page(site: Path) -> None:
    home = (site / "index.html").read_text(encoding="utf-8")
    links = re.findall(r'<a href="([^"]+)" class="md-nav__link', home)
    pages = list(dict.fromkeys(link for link in links if not link.startswith("#")))
    assert pages[:2] == [".", "getting-started/"], pages[:4]
