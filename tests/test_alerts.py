"""The runner's alerts (Sec. VII's a-c and falls), raised once when a condition starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_probe.files import resources
from bt_probe.run.runner import RunSpec, run


def weak_robot(tmp_path: Path, effort: float) -> Path:
    """The shipped hexapod with every joint's effort limit set to `effort` (N·m)."""
    text = resources.resolve("robots", "hexapod").read_text(encoding="utf-8")
    lines = [
        f"effort = {effort}  # N*m" if line.startswith("effort = ") else line
        for line in text.splitlines()
    ]
    path = tmp_path / "weak.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
def test_over_torque_is_raised_against_the_joints_effort(tmp_path: Path, backend: str) -> None:
    """Standing on the start stance holds legs with 1.1-2.5 N·m at their worst joint (less
    on PyBullet, whose feet share the weight differently): with a 1 N·m effort limit they are
    over-torqued from the first periods (PyBullet's motors saturate at the limit, the ideal
    robot's torques pass it), each alert naming the torque and the limit; with the shipped
    8.4 N·m no joint is."""
    if backend == "pybullet":
        pytest.importorskip("pybullet")
    spec = RunSpec(backend=backend, testbed="flat", max_time=1.0)
    result, _ = run(spec, progress=False)
    assert [a for a in result.alerts if a.kind == "over_torque"] == []

    robot = str(weak_robot(tmp_path, 1.0))
    result, _ = run(
        RunSpec(backend=backend, testbed="flat", max_time=1.0, robot=robot), progress=False
    )
    over = [a for a in result.alerts if a.kind == "over_torque"]
    assert len({a.leg for a in over}) >= 2
    assert min(a.time_s for a in over) <= 0.1
    for a in over:
        assert a.limit == 1.0 and a.value is not None and 0.99 <= a.value < 8.4
    assert len(over) < 5 * len({a.leg for a in over})  # raised as it starts, not each tick
