"""Tick one behaviour, or a small subtree, against the ideal kinematic robot.

The harness does what the runner does, minus the walk: `make_robot` loads a robot and a
testbed, stands the robot in its start stance on the `KinematicBackend` and seeds the
blackboard, all through `bt_probe.run.runner.prepare`, so a test starts from exactly the
state a real run starts from. `Ticker` (from `bt_probe.run.tick`) makes any py_trees behaviour
the root of a tree, sets it up with the robot, and runs the runner's control period (tick the
tree, apply the commands, step the backend) one tick at a time, keeping the status and the
stability margin of every tick.

Typical use::

    robot, ledger, testbed = make_robot("flat")
    ticker = Ticker(NonProbeStep(leg="BR"), robot)   # build behaviours *after* make_robot
    seq = ticker.run(max_ticks=2000)
    assert statuses(seq)[-1] == (Status.SUCCESS, 1)
    assert blackboard("steps") == 1

`make_robot` clears the blackboard (as every run does), so behaviours, whose blackboard
clients register their keys when they are built, must be built after it.

The test kit sits above the runner layer (docs/architecture.md): it may join backends and
behaviours.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Access, Status

from bt_probe.model.testbed import Testbed
from bt_probe.robot.facade import Robot
from bt_probe.run import runner
from bt_probe.run.tick import DEFAULT_MAX_TICKS, Ticker, stability_margin_now, statuses
from bt_probe.walk.footholds import FootholdLedger

__all__ = [
    "Ticker",
    "blackboard",
    "make_robot",
    "run_to_end",
    "set_blackboard",
    "stability_margin_now",
    "statuses",
]


def make_robot(
    testbed: str = "flat",
    robot: str = "hexapod",
    direction: str | None = None,
    stance: str | None = None,
    seed: int = 0,
    script: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[Robot, FootholdLedger, Testbed]:
    """A robot standing in its start stance on the kinematic backend, blackboard seeded.

    Everything is set up by `bt_probe.run.runner.prepare`, exactly as for a run: the blackboard
    is cleared and seeded with every shared key of `bt_probe.walk.blackboard_schema` (the ledger,
    an empty probe list, no outcome, the testbed's goal, gait step 0, the robot's probe
    legs, 0 steps). The walk tree `prepare` builds is discarded.

    Args:
        testbed: a shipped testbed name or a path to a testbed TOML file.
        robot: a shipped robot name or a path to a robot TOML file.
        direction: "forward" or "backward"; None for the robot's default gait.
        stance: "symmetric" or "asymmetric"; None for the robot's default stance.
        seed: the backend's seed.
        script: a load script for a scripted robot (`bt_probe.backends.scripted`):
            `script(time_s, feet_world, model_loads) -> loads`; None for the plain kinematic
            robot.

    Returns:
        (robot, ledger, testbed). The backend is `robot.backend`; its ground truth is
        `robot.backend.truth()`.

    Raises:
        bt_probe.errors.BtProbeError: bad robot or testbed file, or a start off the platform.
    """
    spec = runner.RunSpec(
        tree="probe_walk",
        robot=robot,
        testbed=testbed,
        backend="kinematic",
        seed=seed,
        gait=direction,
        stance=stance,
    )
    factory = None
    if script is not None:
        from bt_probe.backends.scripted import ScriptedBackend

        def factory(tb: Testbed) -> ScriptedBackend:
            return ScriptedBackend(tb, script, seed=seed)

    walk = runner.prepare(spec, backend_factory=factory)
    return walk.robot, walk.ledger, walk.testbed


def run_to_end(
    root: Behaviour,
    robot: Robot,
    max_ticks: int = DEFAULT_MAX_TICKS,
    detector: Any = None,
) -> Ticker:
    """Tick `root` on `robot` with a fresh `Ticker` until it ends; return the ticker.

    For setting up a scenario (step these legs first, then test that behaviour).

    Raises:
        RuntimeError: `root` was still RUNNING after `max_ticks` ticks.
    """
    ticker = Ticker(root, robot, detector=detector)
    ticker.run(max_ticks)
    if ticker.status == Status.RUNNING:
        raise RuntimeError(f"{root.name}: still RUNNING after {max_ticks} ticks")
    return ticker


def _absolute(key: str) -> str:
    return key if key.startswith("/") else "/" + key


def set_blackboard(values: Mapping[str, Any] | None = None, /, **more: Any) -> None:
    """Write blackboard keys, e.g. `set_blackboard(goal_x=0.1, swing_leg="BR")`.

    Keys may be given with or without the leading "/" (`{"/goal_x": 0.1}` or `goal_x=0.1`);
    a mapping serves keys that are not Python identifiers. Existing values are overwritten.
    """
    items = {**(values or {}), **more}
    client = py_trees.blackboard.Client(name="bt_probe.testing")
    for key, value in items.items():
        name = _absolute(key)
        client.register_key(key=name, access=Access.WRITE)
        client.set(name, value, overwrite=True)


def blackboard(key: str) -> Any:
    """The value of a blackboard key (with or without the leading "/").

    Raises:
        KeyError: the key has not been written.
    """
    name = _absolute(key)
    try:
        return py_trees.blackboard.Blackboard.get(name)
    except KeyError:
        raise KeyError(f"blackboard key {name!r} has not been written") from None
