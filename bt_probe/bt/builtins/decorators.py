"""BehaviorTree.CPP v4's decorators as py_trees decorators, with BT.CPP's semantics.

Checked against BT.CPP v4 (src/decorators/inverter_node.cpp, retry_node.cpp, repeat_node.cpp,
timeout_node.cpp, delay_node.cpp; include/behaviortree_cpp/decorators/force_success_node.h,
force_failure_node.h, run_once_node.h, keep_running_until_failure_node.h, retry_node.h,
repeat_node.h, timeout_node.h, delay_node.h).

Two things differ from py_trees' own decorators and are reproduced here:

- RetryUntilSuccessful and Repeat re-tick a child that finishes at once *within the same
  tick* (BT.CPP loops while the child returns SUCCESS/FAILURE synchronously), and only yield
  RUNNING when the child is RUNNING. py_trees' Retry/Repeat return RUNNING between attempts.
- Timeout and Delay run on the backend's clock (see `bt_probe.bt.builtins.clock`), not on wall
  time, so they need `setup(clock=...)` or `setup(robot=...)`.

A decorator that finishes while its child is RUNNING halts the child (py_trees'
`Decorator.stop` calls `child.stop(Status.INVALID)`), so the child's `terminate` runs.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.clock import Clock, clock_from_setup, require_clock
from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import (
    SKIPPED_ATTR,
    clear_skipped,
    mark_skipped,
    was_skipped,
)
from bt_probe.bt.ports import Port

__all__ = [
    "MAX_SYNC_LOOPS",
    "RUN_ONCE_SKIPPED",
    "Delay",
    "ForceFailure",
    "ForceSuccess",
    "Inverter",
    "KeepRunningUntilFailure",
    "Repeat",
    "RetryUntilSuccessful",
    "RunOnce",
    "Timeout",
]

#: With -1 (forever), RetryUntilSuccessful / Repeat stop looping over a child that finishes
#: at once after this many attempts in one tick and return RUNNING, to carry on next tick.
#: BT.CPP would spin forever inside the tick and freeze the control loop; this keeps retrying
#: forever too, but lets the tree (and the robot's control period) breathe.
MAX_SYNC_LOOPS = 10_000

#: The py_trees status RunOnce(then_skip=true) returns once its child has run, with
#: `bt_skipped` set (BT.CPP: SKIPPED).
RUN_ONCE_SKIPPED = Status.SUCCESS

_EPS_MS = 1e-6  # floating-point slack when comparing elapsed milliseconds


def _who(node: Behaviour) -> str:
    return f"{type(node).__name__} '{node.name}'"


class PassesSkip(py_trees.decorators.Decorator):
    """Mixin for a decorator that returns SKIPPED when its child is skipped, as BT.CPP's
    Inverter, ForceSuccess, ForceFailure and a SubTree do (`bt_probe.bt.builtins.skipping`)."""

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        yield from super().tick()

    def update(self) -> Status:
        if was_skipped(self.decorated):
            return mark_skipped(self)
        return super().update()


class Inverter(PassesSkip, py_trees.decorators.Inverter):
    """SUCCESS -> FAILURE, FAILURE -> SUCCESS, RUNNING and SKIPPED pass through.

    BT.CPP `Inverter` (inverter_node.cpp); py_trees' Inverter, with SKIPPED.
    """

    def __init__(self, name: str, child: Behaviour):
        super().__init__(name=name, child=child)


class ForceSuccess(PassesSkip, py_trees.decorators.FailureIsSuccess):
    """A finished child gives SUCCESS; RUNNING and SKIPPED pass through.

    BT.CPP `ForceSuccess` (force_success_node.h) is py_trees' FailureIsSuccess, with SKIPPED.
    """

    def __init__(self, name: str, child: Behaviour):
        super().__init__(name=name, child=child)


class ForceFailure(PassesSkip, py_trees.decorators.SuccessIsFailure):
    """A finished child gives FAILURE; RUNNING and SKIPPED pass through.

    BT.CPP `ForceFailure` (force_failure_node.h) is py_trees' SuccessIsFailure, with SKIPPED.
    """

    def __init__(self, name: str, child: Behaviour):
        super().__init__(name=name, child=child)


class KeepRunningUntilFailure(py_trees.decorators.Decorator):
    """RUNNING while the child succeeds (it is restarted each tick); FAILURE when it fails.

    BT.CPP `KeepRunningUntilFailure` (keep_running_until_failure_node.h): child SUCCESS ->
    reset the child, return RUNNING; child FAILURE -> FAILURE; child RUNNING (or SKIPPED) ->
    RUNNING. A child that succeeded is initialised afresh on the next tick.
    """

    def __init__(self, name: str, child: Behaviour):
        super().__init__(name=name, child=child)

    def update(self) -> Status:
        if self.decorated.status == Status.FAILURE:
            return Status.FAILURE
        return Status.RUNNING


class _Looping(PortReader, py_trees.decorators.Decorator):
    """Shared loop of RetryUntilSuccessful and Repeat (see their docstrings)."""

    COUNT_PORT = ""
    #: True: a SUCCESS counts one more cycle and loops (Repeat); a FAILURE ends the node.
    #: False: a FAILURE counts one more attempt and loops (Retry); a SUCCESS ends the node.
    LOOP_ON_SUCCESS = False

    def __init__(self, name: str, child: Behaviour, ports: dict[str, Any]) -> None:
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        self.limit = 0
        self.count = 0

    def initialise(self) -> None:
        self.limit = self.read_port(self.COUNT_PORT)
        self.count = 0

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    def _more(self) -> bool:
        return self.limit == -1 or self.count < self.limit

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            self.initialise()
        loops = 0
        while self._more():
            yield from self.decorated.tick()
            child_status = self.decorated.status
            if was_skipped(self.decorated):  # BT.CPP: reset the child, return SKIPPED
                self.feedback_message = f"child skipped after {self.count} loops"
                self.stop(mark_skipped(self))
                yield self
                return
            if child_status == Status.RUNNING:
                self.feedback_message = f"{self.count} done, child running"
                self.status = Status.RUNNING
                yield self
                return
            ok = child_status == Status.SUCCESS
            if ok != self.LOOP_ON_SUCCESS:
                self.feedback_message = f"child {child_status.value} after {self.count} loops"
                self.stop(Status.SUCCESS if ok else Status.FAILURE)
                yield self
                return
            self.count += 1
            loops += 1
            if self.limit == -1 and loops >= MAX_SYNC_LOOPS:
                self.feedback_message = f"{self.count} done (forever); yielding this tick"
                self.status = Status.RUNNING
                yield self
                return
        self.feedback_message = f"{self.count} of {self.limit} done"
        self.stop(Status.SUCCESS if self.LOOP_ON_SUCCESS else Status.FAILURE)
        yield self


class RetryUntilSuccessful(_Looping):
    """Re-tick a failing child up to `num_attempts` times (-1: forever); SUCCESS on its
    first success, FAILURE after `num_attempts` failures.

    BT.CPP `RetryUntilSuccessful` (retry_node.cpp): a child that fails at once is re-ticked in
    the *same* tick (a synchronous loop); a RUNNING child makes the node RUNNING, and the
    attempts so far are kept for the next tick. The attempt count resets when the node
    finishes or is halted. `num_attempts=0` fails without ticking the child. Difference: with
    -1, after MAX_SYNC_LOOPS immediate failures in one tick it returns RUNNING and goes on
    next tick, where BT.CPP would spin inside the tick forever. `{key}` is read when the node
    (re)starts (BT.CPP re-reads it after each failure).
    """

    PORTS = (
        Port(
            "num_attempts",
            type=int,
            minimum=-1,
            description="execute a failing child again up to N times; -1: forever",
        ),
    )
    COUNT_PORT = "num_attempts"
    LOOP_ON_SUCCESS = False

    def __init__(self, name: str, child: Behaviour, **ports: Any):
        super().__init__(name, child, ports)


class Repeat(_Looping):
    """Re-tick a succeeding child until it has succeeded `num_cycles` times (-1: forever);
    FAILURE as soon as it fails.

    BT.CPP `Repeat` (repeat_node.cpp): a child that succeeds at once is re-ticked in the *same*
    tick; a RUNNING child makes the node RUNNING with the cycles so far kept; a FAILURE ends it
    with FAILURE. The count resets when the node finishes or is halted. `num_cycles=0`
    succeeds without ticking the child. With -1, after MAX_SYNC_LOOPS immediate successes in
    one tick it returns RUNNING and goes on next tick (BT.CPP would spin forever).
    """

    PORTS = (
        Port(
            "num_cycles",
            type=int,
            minimum=-1,
            description="repeat a successful child N times; -1: forever",
        ),
    )
    COUNT_PORT = "num_cycles"
    LOOP_ON_SUCCESS = True

    def __init__(self, name: str, child: Behaviour, **ports: Any):
        super().__init__(name, child, ports)


class _Clocked(PortReader, py_trees.decorators.Decorator):
    """A decorator on the backend's clock: `setup(clock=...)` or `setup(robot=...)`."""

    def __init__(self, name: str, child: Behaviour, ports: dict[str, Any]) -> None:
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        self.clock: Clock | None = None
        self.msec = 0
        self.started = 0.0
        #: BT.CPP's timeout_started_ / delay_started_: the timer runs from the first tick
        #: until the node finishes or is halted; a skipped child ends neither, so the next
        #: tick goes on with the same timer.
        self.timing = False

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    def setup(self, **kwargs: Any) -> None:
        self.clock = clock_from_setup(kwargs, _who(self))

    def _start(self, port: str) -> None:
        self.started = require_clock(self.clock, _who(self))()
        self.msec = self.read_port(port)
        self.timing = True

    def terminate(self, new_status: Status) -> None:
        # py_trees calls terminate before it sets the new status: read the mark itself
        if not (new_status == Status.SUCCESS and getattr(self, SKIPPED_ATTR, False)):
            self.timing = False

    def elapsed_ms(self) -> float:
        return (require_clock(self.clock, _who(self))() - self.started) * 1000.0

    def _tick_child(self) -> Iterator[Behaviour]:
        yield from self.decorated.tick()
        child_status = self.decorated.status
        if child_status == Status.RUNNING:
            self.status = Status.RUNNING
        elif was_skipped(self.decorated):
            self.stop(mark_skipped(self))
        else:
            self.stop(Status.SUCCESS if child_status == Status.SUCCESS else Status.FAILURE)
        yield self


class Timeout(_Clocked):
    """Halt the child and FAIL if it is still RUNNING `msec` ms after the node started;
    otherwise return the child's status.

    BT.CPP `Timeout` (timeout_node.cpp): the timer starts on the node's first tick, in which
    the child is ticked too. When the time is up while the child is RUNNING, the child is
    halted (here `stop(INVALID)`, so its `terminate` runs) and the node returns FAILURE
    without ticking the child again. `msec=0` means no timeout at all (BT.CPP only arms its
    timer for msec > 0). Difference: BT.CPP's timer fires on wall time between ticks; this one
    reads the backend clock at each tick, so the child is halted on the first tick at or after
    the deadline. A skipped child (SKIPPED is not a result) keeps the timer: the deadline is
    still the one set when the node started.
    """

    PORTS = (
        Port(
            "msec",
            type=int,
            minimum=0,
            description="halt the child and fail if it is still running after this many ms",
        ),
    )

    def __init__(self, name: str, child: Behaviour, **ports: Any):
        super().__init__(name, child, ports)

    def initialise(self) -> None:
        self._start("msec")

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if not self.timing:
            self.initialise()
        elif (
            self.msec > 0
            and self.decorated.status == Status.RUNNING
            and self.elapsed_ms() + _EPS_MS >= self.msec
        ):
            self.feedback_message = f"timed out after {self.msec} ms"
            self.stop(Status.FAILURE)  # halts the running child
            yield self
            return
        yield from self._tick_child()


class Delay(_Clocked):
    """RUNNING for `delay_msec` ms without ticking the child, then tick the child and return
    its status.

    BT.CPP `Delay` (delay_node.cpp): the delay starts on the node's first tick; once it has
    passed, the child is ticked on every tick until it finishes, then the next start delays
    again. Difference: BT.CPP's timer fires on wall time; this reads the backend clock, so the
    child is first ticked on the first tick at or after the delay (in the first tick itself
    for delay_msec=0). After a skipped child the delay is not started again: the child is
    ticked at once on the next tick, as in BT.CPP.
    """

    PORTS = (
        Port(
            "delay_msec",
            type=int,
            minimum=0,
            description="tick the child after this many ms",
        ),
    )

    def __init__(self, name: str, child: Behaviour, **ports: Any):
        super().__init__(name, child, ports)
        self.delay_complete = False

    def initialise(self) -> None:
        self._start("delay_msec")
        self.delay_complete = False

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if not self.timing:
            self.initialise()
        if not self.delay_complete:
            if self.elapsed_ms() + _EPS_MS < self.msec:
                self.feedback_message = f"delaying {self.msec} ms"
                self.status = Status.RUNNING
                yield self
                return
            self.delay_complete = True
            self.feedback_message = ""
        yield from self._tick_child()


class RunOnce(PortReader, py_trees.decorators.Decorator):
    """Tick the child until it finishes once; afterwards never tick it again and return
    SKIPPED (then_skip=true) or the child's stored result (then_skip=false).

    BT.CPP `RunOnce` (run_once_node.h). The "already run" flag lasts the node's lifetime: it
    is not cleared by finishing or by a halt; a skipped child has not run (the node is
    skipped, and ticks the child again next time). SKIPPED is py_trees' SUCCESS with
    `bt_skipped` (`bt_probe.bt.builtins.skipping`): our Sequences and Fallbacks move on past
    it as BT.CPP's do; a parent that does not know the convention sees a success.
    `then_skip` given as `{key}` is read on every tick after the first run.
    """

    PORTS = (
        Port(
            "then_skip",
            type=bool,
            default=True,
            description="after the first run: true = return SKIPPED, "
            "false = return the child's result again",
        ),
    )

    def __init__(self, name: str, child: Behaviour, **ports: Any):
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        self.already_ticked = False
        self.returned_status: Status = Status.INVALID

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    @property
    def skipped(self) -> bool:
        """Whether the last tick was skipped."""
        return was_skipped(self)

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.already_ticked:
            if self.read_port("then_skip"):
                self.feedback_message = "skipped (ran once already)"
                self.stop(mark_skipped(self))
            else:
                self.feedback_message = f"ran once already: {self.returned_status.value}"
                self.stop(self.returned_status)
            yield self
            return
        if self.status != Status.RUNNING:
            self.initialise()
        yield from self.decorated.tick()
        child_status = self.decorated.status
        if child_status == Status.RUNNING:
            self.status = Status.RUNNING
        elif was_skipped(self.decorated):  # BT.CPP: not a run; SKIPPED, and it runs later
            self.stop(mark_skipped(self))
        else:
            finished = Status.SUCCESS if child_status == Status.SUCCESS else Status.FAILURE
            self.already_ticked = True
            self.returned_status = finished
            self.stop(finished)
        yield self
