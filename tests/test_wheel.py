"""The wheel that `pip install bt_probe` gets holds every module and data file of the checkout.

Editable installs (the venv of `make test`) read the source tree, so a package left out of
pyproject's list, or a data file outside its globs, shows only in a built wheel. The wheel is
built from the tracked files, installed into a directory of its own and used from there.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")


def _installed_name(path: str, package_dir: dict[str, str]) -> str | None:
    """Where a tracked file lands in the wheel, by pyproject's package-dir map (None: not in)."""
    for package, folder in sorted(package_dir.items(), key=lambda kv: -len(kv[1])):
        if path.startswith(folder + "/"):
            return package.replace(".", "/") + path[len(folder) :]
    return None


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, set[str]]:
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    tracked = (
        subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
        .stdout.decode()
        .split("\0")
    )
    for name in filter(None, tracked):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]
    flags = ["--no-deps", "--no-index", "--no-build-isolation"]
    subprocess.run([*pip, "wheel", *flags, "-w", str(root / "dist"), str(src)], check=True)
    (whl,) = (root / "dist").glob("bt_probe-*.whl")
    with zipfile.ZipFile(whl) as z:
        names = set(z.namelist())
    site = root / "site"
    subprocess.run(
        [*pip, "install", "--no-deps", "--no-index", "--target", str(site), str(whl)], check=True
    )
    return site, names


def test_every_module_and_data_file_is_in_the_wheel(wheel: tuple[Path, set[str]]) -> None:
    _, names = wheel
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    package_dir = config["tool"]["setuptools"]["package-dir"]
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    wanted = {
        dest
        for path in tracked
        if (path.endswith(".py") or "/data/" in path or path.endswith(".xml"))
        and (dest := _installed_name(path, package_dir)) is not None
    }
    assert len(wanted) > 100  # the mapping found the package, not nothing
    missing = sorted(wanted - names)
    assert not missing, f"not in the wheel: {missing}"


def test_the_installed_wheel_runs_an_experiment(
    wheel: tuple[Path, set[str]], tmp_path: Path
) -> None:
    site, _ = wheel
    env = {**os.environ, "PYTHONPATH": str(site)}
    probe = "import bt_probe, sys; print(bt_probe.__file__)"
    where = subprocess.run(
        [sys.executable, "-c", probe], env=env, cwd=tmp_path, capture_output=True, text=True
    )
    assert where.stdout.startswith(str(site)), where.stdout  # the wheel's copy, not the checkout
    proc = subprocess.run(
        [sys.executable, "-m", "bt_probe", "experiment", "A", "--runs", "1", "--out", "a"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "a" / "summary.json").is_file()
