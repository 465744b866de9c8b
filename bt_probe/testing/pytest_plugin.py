"""pytest plugin (entry point `pytest11`): fixtures to unit-test behaviours in a few lines.

Installed with bt_probe, so any project's tests can use them without a conftest:

    def test_my_behaviour(bt_robot, bt_tick):
        robot, ledger, testbed = bt_robot("flat")
        ticker = bt_tick(MyBehaviour(leg="FR"), robot)
        assert_statuses(ticker.run(), "R+S")

Fixtures:
    bt_robot: factory `bt_robot(testbed="flat", robot="hexapod", script=None, ...)` standing
        the kinematic robot (or a scripted one) in its start stance, blackboard seeded.
    bt_tick: factory `bt_tick(behaviour_or_tree_file, robot=None, tree_id=None)` -> a
        `Ticker` (one control period a tick); a tree file or a shipped tree name loads
        through the XML loader, `tree_id` picks one `<BehaviorTree>` of it.
    bt_blackboard: `.set(key=value, ...)`, `[key]`; cleared after the test.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import py_trees
import pytest
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.testing.harness import Ticker, blackboard, make_robot, set_blackboard

_LETTERS = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "-"}


def status_letters(sequence: Iterable[Status]) -> str:
    """A status sequence as letters: S success, F failure, R running, - invalid."""
    return "".join(_LETTERS[s] for s in sequence)


def assert_statuses(sequence: Iterable[Status], pattern: str) -> None:
    """Assert a status sequence matches a regular expression over its letters (e.g. "R+S",
    "S{6}", "R{10,}F")."""
    letters = status_letters(sequence)
    if re.fullmatch(pattern, letters) is None:
        shown = letters if len(letters) <= 60 else letters[:30] + "..." + letters[-27:]
        raise AssertionError(f"statuses {shown!r} ({len(letters)} ticks) do not match {pattern!r}")


class BlackboardView:
    """Read and seed blackboard keys in a test (keys with or without the leading "/")."""

    def set(self, values: dict[str, Any] | None = None, /, **more: Any) -> None:
        set_blackboard(values, **more)

    def __getitem__(self, key: str) -> Any:
        return blackboard(key)


@pytest.fixture
def bt_blackboard() -> Iterator[BlackboardView]:
    """Seed and read blackboard keys; the blackboard is cleared after the test."""
    yield BlackboardView()
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def bt_robot() -> Iterator[Callable[..., tuple]]:
    """Factory: `bt_robot(testbed="flat", robot="hexapod", script=None, direction=None,
    stance=None, seed=0)` -> (robot, ledger, testbed) standing in the start stance."""
    made: list = []

    def make(testbed: str = "flat", robot: str = "hexapod", **kwargs: Any) -> tuple:
        rig = make_robot(testbed, robot, **kwargs)
        made.append(rig)
        return rig

    yield make
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def bt_tick(bt_robot: Callable[..., tuple]) -> Callable[..., Ticker]:
    """Factory: `bt_tick(behaviour, robot=None, detector=None)` or
    `bt_tick("my_tree.xml", robot=None, tree_id="Sub")` -> a set-up `Ticker`.

    Without `robot` a kinematic robot on the flat testbed is stood up first (build the
    behaviour after it, or pass a tree file: it is built after the robot)."""

    def make(
        subject: Behaviour | str | Path,
        robot: Any = None,
        detector: Any = None,
        tree_id: str | None = None,
    ) -> Ticker:
        if robot is None:
            robot = bt_robot()[0]
        if isinstance(subject, Behaviour):
            root = subject
        else:
            from bt_probe.bt.loader import load_tree

            root = load_tree(subject, main=tree_id).root
        return Ticker(root, robot, detector=detector)

    return make


__all__ = ["BlackboardView", "assert_statuses", "status_letters"]
