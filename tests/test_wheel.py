"""The wheel that `pip install bt_probe` gets holds every module and data file of the checkout.

Editable installs (the venv of `make test`) read the source tree, so a package left out of
pyproject's list, or a data file outside its globs, shows only in a built wheel. The wheel is
built from the checkout's files, and its contents are checked against them.

A user gets more than the files: `pip install bt_probe-*.whl` into a venv of their own, the
dependencies from the package index. The last test does that, outside the checkout, and runs
the commands a user meets first (run, render, validate, nodes, classifier evaluate) from it.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from checkout_files import checkout_files

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")


def _installed_name(path: str, package_dir: dict[str, str]) -> str | None:
    """Where a tracked file lands in the wheel, by pyproject's package-dir map (None: not in)."""
    for package, folder in sorted(package_dir.items(), key=lambda kv: -len(kv[1])):
        if path.startswith(folder + "/"):
            return package.replace(".", "/") + path[len(folder) :]
    return None


@pytest.fixture(scope="module")
def built_wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """bt_probe's wheel, built from a copy of the files git tracks or would add (not the
    ignored ones: no build output, no venv, no runs)."""
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    for name in checkout_files(ROOT):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]
    flags = ["--no-deps", "--no-index", "--no-build-isolation"]
    subprocess.run([*pip, "wheel", *flags, "-w", str(root / "dist"), str(src)], check=True)
    (whl,) = (root / "dist").glob("bt_probe-*.whl")
    return whl


def test_every_module_and_data_file_is_in_the_wheel(built_wheel: Path) -> None:
    with zipfile.ZipFile(built_wheel) as z:
        names = set(z.namelist())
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


def test_the_wheel_carries_the_licence_version_and_project_urls(built_wheel: Path) -> None:
    import bt_probe

    info = f"bt_probe-{bt_probe.__version__}.dist-info"
    with zipfile.ZipFile(built_wheel) as z:
        names = set(z.namelist())
        metadata = z.read(f"{info}/METADATA").decode()
    assert f"{info}/licenses/LICENSE" in names
    headers = metadata.split("\n\n", 1)[0].splitlines()
    assert f"Version: {bt_probe.__version__}" in headers
    assert "License-Expression: BSD-3-Clause" in headers
    urls = {h.split(": ", 1)[1].split(", ")[0] for h in headers if h.startswith("Project-URL:")}
    assert urls == {"Homepage", "Documentation", "Repository", "Issues", "Changelog"}
    assert "Topic :: Scientific/Engineering :: Robotics" in metadata


def _fresh_venv(where: Path) -> Path:
    """A venv made by the interpreter the test venv was made from, not by the test venv's
    python, so nothing installed in the checkout's venv (bt_probe's editable install above
    all) can be seen from it."""
    base = getattr(sys, "_base_executable", "") or ""
    if not base or Path(base).resolve() == Path(sys.executable).resolve():
        base = str(
            Path(sys.base_prefix) / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
        )
    subprocess.run([base, "-m", "venv", str(where)], check=True, timeout=300)
    return where


def test_the_wheel_alone_in_a_fresh_venv_walks_renders_validates_and_classifies(
    built_wheel: Path, tmp_path: Path
) -> None:
    """The wheel installed with its dependencies from the package index into a venv outside
    the checkout, then used from a directory outside the checkout, as a user of another lab
    would. Slow the first time on a machine (the dependencies are downloaded; pip caches them)."""
    import bt_probe

    venv = _fresh_venv(tmp_path / "venv")
    work = tmp_path / "work"
    work.mkdir()
    assert ROOT not in work.resolve().parents and ROOT not in venv.resolve().parents
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP"}
    }
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONNOUSERSITE"] = "1"

    def run(*cmd: str | Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(c) for c in cmd],
            cwd=work,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    python, cli = venv / "bin" / "python", venv / "bin" / "bt-probe"
    pip = run(
        python,
        "-m",
        "pip",
        "install",
        "--disable-pip-version-check",
        "--quiet",
        built_wheel,
        timeout=3000,
    )
    assert pip.returncode == 0, pip.stdout[-3000:] + pip.stderr[-3000:]

    # the venv's own copy is the one imported, and nothing on its path is in the checkout
    where = run(
        python,
        "-c",
        "import bt_probe, importlib.metadata as m, json, sys; "
        "print(json.dumps([bt_probe.__file__, m.version('bt_probe'), sys.prefix, sys.path]))",
    )
    assert where.returncode == 0, where.stderr
    module, installed, prefix, path = json.loads(where.stdout)
    assert Path(module).is_relative_to(venv) and "site-packages" in module, module
    assert Path(prefix) == venv and installed == bt_probe.__version__
    assert not [p for p in path if p and Path(p).resolve().is_relative_to(ROOT)], path

    version = run(cli, "--version")
    assert (version.returncode, version.stdout) == (0, f"bt-probe {installed}\n"), version.stderr

    # a walk on the shipped robot, testbed and tree
    walk = run(
        cli,
        "run",
        "probe_walk",
        "--backend",
        "kinematic",
        "--robot",
        "hexapod",
        "--testbed",
        "experiment-a",
        "--out",
        "walk",
    )
    assert walk.returncode == 0, walk.stderr[-3000:]
    assert walk.stdout.startswith("crossed: "), walk.stdout
    result = json.loads((work / "walk" / "result.json").read_text(encoding="utf-8"))
    assert result["outcome"] == "crossed" and result["collapses_detected"] == 3, result
    assert {"record.json", "ticks.json", "series.npz"} <= {
        p.name for p in (work / "walk").iterdir()
    }

    # an experiment: bt_probe.run.experiments and its data ship too (they once did not)
    experiment = run(cli, "experiment", "A", "--runs", "1", "--backend", "kinematic", "--out", "a")
    assert experiment.returncode == 0, experiment.stderr[-3000:]
    summary = json.loads((work / "a" / "summary.json").read_text(encoding="utf-8"))
    assert (summary["experiment"], summary["runs"], summary["crossed"]) == ("A", 1, 1), summary

    # a testbed with a mistake in it: the shipped materials table names what is known
    bad_testbed = work / "bad_testbed.toml"
    shutil.copy(ROOT / "tests" / "data" / "testbeds" / "unknown_material.toml", bad_testbed)
    refused = run(cli, "run", "--testbed", bad_testbed, "--out", "refused")
    assert refused.returncode == 2 and not (work / "refused").exists()
    assert "region[1].material: unknown material 'foam'" in refused.stderr
    assert "balsa" in refused.stderr and "Traceback" not in refused.stderr

    # drawings: a real SVG and a real PNG
    svg = run(cli, "render", "probe_walk", "-o", "walk.svg")
    assert svg.returncode == 0, svg.stderr
    root = ElementTree.parse(work / "walk.svg").getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert "ProbeStep" in (work / "walk.svg").read_text(encoding="utf-8")
    png = run(cli, "render", "paper_walk", "-o", "walk.png")
    assert png.returncode == 0, png.stderr
    data = (work / "walk.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    width, height = struct.unpack(">II", data[16:24])
    assert width > 200 and height > 100

    # validation: every shipped tree, and a broken tree's file:line message
    valid = run(cli, "validate", "probe_walk", "paper_walk", "plain_walk", "probe_all_legs")
    assert (valid.returncode, valid.stdout.strip()) == (0, "ok: 4 files"), valid.stderr
    (work / "broken.xml").write_text(
        '<root BTCPP_format="4">\n  <BehaviorTree ID="Main">\n    <Sequence>\n'
        "      <NoSuchNode/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n",
        encoding="utf-8",
    )
    broken = run(cli, "validate", "broken.xml")
    assert broken.returncode == 2
    assert "broken.xml:4: unknown node type 'NoSuchNode'" in broken.stdout + broken.stderr

    # the node palette: built-ins and the walk's own behaviours
    nodes = run(cli, "nodes")
    assert nodes.returncode == 0, nodes.stderr
    model = ElementTree.fromstring(nodes.stdout).find("TreeNodesModel")
    assert model is not None
    ids = {n.get("ID"): n.tag for n in model}
    assert ids["Sequence"] == "Control" and ids["ProbeStep"] == "Action", ids
    assert {"Fallback", "NonProbeStep", "CollapseFallback", "Script"} <= set(ids)

    # the shipped collapse SVM on the shipped PyBullet probes
    probes = Path(module).parent / "data" / "probes" / "probes_pybullet.csv"
    evaluated = run(cli, "classifier", "evaluate", "--data", probes, "--out", "eval")
    assert evaluated.returncode == 0, evaluated.stderr[-3000:]
    assert "# Collapse SVM on probes_pybullet.csv" in evaluated.stdout
    assert "Leave one material out" in evaluated.stdout
    report = json.loads((work / "eval" / "evaluation.json").read_text(encoding="utf-8"))
    assert report["n"] == 2100 and report["accuracy"] > 0.95, report["accuracy"]
    assert (work / "eval" / "confusion.png").read_bytes()[:4] == b"\x89PNG"
