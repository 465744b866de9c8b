"""A backend from another package: one class and one entry point, no edit to bt_probe.

The package is written here, built into a wheel by pip and installed outside the checkout
(`pip install --target`); `bt-probe` then finds it through the `bt_probe.backends` entry
point, shows its option in `--help`, and walks it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PYPROJECT = """\
[build-system]
requires = ["setuptools>=70.1"]
build-backend = "setuptools.build_meta"

[project]
name = "noisy-backend"
version = "0.1.0"

[project.entry-points."bt_probe.backends"]
noisy = "noisy_backend:NoisyKinematic"

[tool.setuptools]
py-modules = ["noisy_backend"]
"""

MODULE = '''\
"""The ideal kinematic robot with seeded Gaussian noise on every sensed joint torque."""

import numpy as np

from bt_probe import BackendOption
from bt_probe.backends.kinematic import KinematicBackend
from bt_probe.robot.backend import Sensing


class NoisyKinematic(KinematicBackend):
    """The kinematic robot, its joint torques read with seeded noise."""

    name = "noisy"
    OPTIONS = (
        BackendOption("torque_noise", float, 0.0, "torque noise, one sigma (N m)", minimum=0.0),
    )

    @classmethod
    def create(cls, testbed, seed=0, torque_noise=0.0):
        backend = cls(testbed, seed=seed)
        backend.torque_noise = torque_noise
        backend.rng = np.random.default_rng(seed)
        return backend

    def sense(self):
        s = super().sense()
        noisy = [t + self.rng.normal(0.0, self.torque_noise, t.shape) for t in s.tau]
        return Sensing(s.time, s.q, noisy)
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The plugin built into a wheel and installed into a directory of its own."""
    root = tmp_path_factory.mktemp("plugin")
    pkg = root / "noisy-backend"
    pkg.mkdir()
    (pkg / "pyproject.toml").write_text(PYPROJECT, encoding="utf-8")
    (pkg / "noisy_backend.py").write_text(MODULE, encoding="utf-8")
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]
    flags = ["--no-deps", "--no-index", "--no-build-isolation"]
    subprocess.run([*pip, "wheel", *flags, "-w", str(root / "dist"), str(pkg)], check=True)
    (wheel,) = (root / "dist").glob("noisy_backend-0.1.0-*.whl")
    site = root / "site"
    subprocess.run(
        [*pip, "install", "--no-deps", "--no-index", "--target", str(site), str(wheel)], check=True
    )
    assert (site / "noisy_backend-0.1.0.dist-info" / "entry_points.txt").is_file()
    return site


def bt_probe(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(
        [sys.executable, "-m", "bt_probe", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=env,
    )


def test_the_plugin_backend_is_listed_with_its_option(site: Path, tmp_path: Path) -> None:
    proc = bt_probe(site, "run", "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "kinematic, noisy, pybullet, servo" in " ".join(proc.stdout.split())
    assert "noisy backend options:" in proc.stdout and "--torque-noise" in proc.stdout


def test_the_plugin_backend_walks(site: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = bt_probe(
        site,
        "run",
        "--backend",
        "noisy",
        "--torque-noise",
        "0.02",
        "--testbed",
        "double-collapse",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert proc.returncode == 1, proc.stderr  # stopped: both footholds collapsed
    result = json.loads((out / "result.json").read_text())
    assert result["backend"] == "noisy" and result["outcome"] == "stopped"
    assert result["collapses_detected"] == result["collapses_encountered"] == 2


def test_a_plugin_option_given_to_another_backend_is_refused(site: Path, tmp_path: Path) -> None:
    proc = bt_probe(
        site, "run", "--torque-noise", "0.1", "--out", str(tmp_path / "r"), cwd=tmp_path
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "bt-probe: error: --torque-noise is an option of the noisy backend, not kinematic"
    ]
    assert not (tmp_path / "r").exists()
