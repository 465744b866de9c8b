"""What every walking behaviour shares: the robot handle, a ticked task, safe termination.

A walking behaviour writes its work as a generator (`run`): each `yield` hands control back
for one control period, so `update` never blocks and the robot advances one tick at a time.
The generator's return value is the behaviour's final status. The moves themselves (pose the
CoM along a safe path, swing a foot, put a foot back) are a `Walker`'s
(`bt_probe.behaviours.manoeuvres`), made when the behaviour starts: a behaviour module loads
no numerical code, so a tree loads, draws and validates without it.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any, ClassVar

from py_trees.common import Status

from bt_probe.bt.ports import PortedBehaviour
from bt_probe.walk import blackboard_schema as bb

if TYPE_CHECKING:
    from bt_probe.robot.facade import Robot
    from bt_probe.walk.footholds import FootholdLedger

    from .manoeuvres import Walker

#: A walking behaviour's work: one control period per yield, its status at the end.
Task = Generator[None, None, Status]


class WalkBehaviour(PortedBehaviour):
    """Base of the walking behaviours: `setup(robot=...)`, then `run()` ticked to completion.

    Lifecycle: `setup` takes the robot; `initialise` makes the `walker` (this robot and the
    blackboard's foothold ledger) and starts `run`; each `update` advances it one period;
    `terminate` drops it, and an interrupted robot holds its last command.
    """

    READS: ClassVar[tuple[str, ...]] = (bb.FOOTHOLDS,)
    WRITES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.robot: Robot | None = None
        self._walker: Walker | None = None
        self._task: Task | None = None

    def setup(self, **kwargs: Any) -> None:
        """Take the robot handle (`robot=`); a tree without one can still be built and drawn."""
        self.robot = self.need_robot(kwargs)

    def initialise(self) -> None:
        from .manoeuvres import Walker  # the numerical stack: loaded when a walk first runs

        if self.robot is None:
            raise RuntimeError(f"{self.name}: not set up with a robot")
        self._walker = Walker(self.robot, self.ledger)
        self._task = self.run()

    def update(self) -> Status:
        assert self._task is not None
        try:
            next(self._task)
        except StopIteration as done:
            return done.value
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        """Drop the task. Interrupted mid-motion, the robot simply holds its last command."""
        self._task = None

    def run(self) -> Task:  # pragma: no cover - abstract
        raise NotImplementedError
        yield

    @property
    def walker(self) -> Walker:
        """The robot and foothold ledger this activation moves (made in `initialise`)."""
        if self._walker is None:
            raise RuntimeError(f"{self.name}: not running")
        return self._walker

    @property
    def ledger(self) -> FootholdLedger:
        return self.blackboard.get(bb.FOOTHOLDS)

    def count_step(self) -> None:
        self.blackboard.set(bb.STEPS, self.blackboard.get(bb.STEPS) + 1, overwrite=True)


__all__ = ["Task", "WalkBehaviour"]
