"""Project fixtures: a kinematic robot standing on a testbed, and tickers for behaviours.

Built on the test kit's pytest plugin (`bt_robot`, `bt_tick`, registered by bt_probe's
`pytest11` entry point), exactly as a user's own tests would be. Every fixture that stands a
robot up clears and re-seeds the global py_trees blackboard, so build behaviours inside the
test, after the robot.
"""

from __future__ import annotations

import importlib.metadata
import os
from collections.abc import Callable

import py_trees
import pytest
from hypothesis import settings
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.behaviours import NonProbeStep
from bt_probe.bt import py_trees_compat
from bt_probe.model.testbed import Testbed
from bt_probe.robot.facade import Robot
from bt_probe.testing import Ticker, make_robot, run_to_end
from bt_probe.walk.footholds import FootholdLedger

Rig = tuple[Robot, FootholdLedger, Testbed]

# `make test` is deterministic: hypothesis draws the same examples every run. Set
# HYPOTHESIS_PROFILE=explore to search afresh (and keep any failure it finds as a test).
settings.register_profile("repeatable", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


def pytest_report_header(config: pytest.Config) -> str:
    """The py_trees this run imports, and the range bt_probe declares: `make test` runs the
    suite on the newest and on the oldest supported release (docs/architecture.md). Shown
    unless -q (the Makefile passes --verbosity=0 over pyproject's -q)."""
    declared = [
        r for r in importlib.metadata.requires("bt_probe") or [] if r.startswith("py_trees")
    ]
    return (
        f"py_trees {py_trees_compat.version()} from {os.path.dirname(py_trees.__file__)}"
        f" (bt_probe requires {', '.join(declared) or 'py_trees'})"
    )


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow: a whole walk that takes several seconds (deselect with -m 'not slow')"
    )


@pytest.fixture
def kinematic_robot(bt_robot: Callable[..., Rig]) -> Rig:
    """(robot, ledger, testbed): the hexapod in its start stance on the flat testbed."""
    return bt_robot("flat")


@pytest.fixture
def ticker(request: pytest.FixtureRequest, bt_tick: Callable[..., Ticker]) -> Callable[..., Ticker]:
    """Factory: `ticker(behaviour, robot=None, detector=None)` -> a set-up `Ticker`.

    Without `robot` it uses the `kinematic_robot` fixture's robot (built on first use).
    """

    def make(behaviour: Behaviour, robot: Robot | None = None, detector: object = None) -> Ticker:
        if robot is None:
            robot = request.getfixturevalue("kinematic_robot")[0]
        return bt_tick(behaviour, robot, detector=detector)

    return make


@pytest.fixture
def ready_to_probe() -> Callable[[str], Rig]:
    """Factory: `ready_to_probe(testbed)` stands the robot up and steps BR then MR, as the
    forward gait does before FR's first probe; returns (robot, ledger, testbed)."""

    def make(testbed: str) -> Rig:
        rig = make_robot(testbed)
        for leg in ("BR", "MR"):
            t = run_to_end(NonProbeStep(leg=leg), rig[0])
            assert t.status == Status.SUCCESS, f"{leg}: {t.root.feedback_message}"
        return rig

    return make
