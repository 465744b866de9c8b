"""One version, written in one place: bt_probe/__init__.py. pyproject.toml reads it from there
(`[tool.setuptools.dynamic]`), so the installed metadata and `bt-probe --version` agree with it."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import pytest
from checkout_files import checkout_files

import bt_probe

ROOT = Path(__file__).resolve().parents[1]


def test_bt_probe_version_prints_the_installed_version(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "bt_probe", "--version"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    installed = importlib.metadata.version("bt_probe")
    assert proc.stdout == f"bt-probe {installed}\n"
    assert installed == bt_probe.__version__


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_the_version_is_written_in_one_file() -> None:
    """The literal is in bt_probe/__init__.py and nowhere else that ships or builds (the
    changelog and the docs name versions as history, so they do not count)."""
    literal = re.compile(r"(?<![\d.])" + re.escape(bt_probe.__version__) + r"(?![\d.])")
    holders = []
    for name in checkout_files(ROOT):
        path = ROOT / name
        if name == "CHANGELOG.md" or name.startswith("docs/"):
            continue
        if literal.search(path.read_bytes().decode("utf-8", errors="replace")):
            holders.append(name)
    assert holders == ["bt_probe/__init__.py"]
