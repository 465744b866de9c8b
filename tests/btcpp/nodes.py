"""The test nodes of BT.CPP's gtest suite, as bt_probe leaves, for the case files.

Registered only in the harness's registry (`registry()`), as BT.CPP's suite registers its
own. Each counts its ticks (`tick_count`, BT.CPP's `tickCount()`) and its halts
(`halt_count`: stopped with INVALID while RUNNING, which is when BT.CPP calls `halt()`),
and can be told to return another status from now on (`set_expected`, BT.CPP's
`setExpectedResult`; a case's `set = { name = "FAILURE" }`).

- `TestCondition` (BT.CPP `ConditionTestNode`): returns `returns` at once.
- `TestAction` (BT.CPP `SyncActionTest`, and a tick-counted stand-in for its asynchronous
  actions): RUNNING for `running_ticks` ticks after it starts, then `returns`; every tick
  counts.
- `AsyncActionTest` (BT.CPP `AsyncActionTest`, a ThreadedAction that works for a while):
  RUNNING on the tick it starts, then RUNNING until `msec` ms of the case's fake clock have
  passed since that tick; the first tick at or after that returns `returns`. As in BT.CPP,
  `tick_count` counts the runs (the thread's `tick()`), not the ticks.
- `MockedThreadedAction` (gtest_async_action_node.cpp's gmock ThreadedAction): an
  AsyncActionTest whose first run, with `throws="message"`, raises that error at the tick
  it would finish on (BT.CPP rethrows its thread's exception in the next executeTick).
- `TestNode` (BT.CPP `TestNode` with a `TestNodeConfig`, a StatefulActionNode): `async_delay`
  ms (0: completes in the tick it starts) then `return_status`, after which it runs
  `success_script` / `failure_script` and `post_script` on the main tree's blackboard;
  `tick_count` counts its ticks.
- `KeepRunning` (gtest_preconditions.cpp's StatefulActionNode): RUNNING forever; counts
  its ticks and halts like the others.
- `SimpleOutput` (gtest_preconditions.cpp): writes true to its output port `output`; SUCCESS.
- `RecordIntValue`, `RecordDoubleValue`, `RecordStringValue`, `RecordBoolValue` (the
  registerSimpleAction recorders of gtest_loop.cpp): read input port `value` as that type
  and, if it can be read, append it to the main tree's list entry `received` (another entry
  with `log="name"`); SUCCESS.
"""

from __future__ import annotations

from typing import Any, ClassVar

from py_trees.blackboard import Blackboard
from py_trees.common import Status

from bt_probe.bt.builtins import builtin_types
from bt_probe.bt.builtins.clock import Clock, clock_from_setup, require_clock
from bt_probe.bt.ports import Kind, Port, PortedBehaviour, PortError
from bt_probe.bt.registry import Registry, from_behaviour_class
from bt_probe.bt.script import parse_script
from bt_probe.bt.script_env import BlackboardEnvironment

__all__ = [
    "TEST_NODES",
    "AsyncActionTest",
    "KeepRunning",
    "MockedThreadedAction",
    "RecordBoolValue",
    "RecordDoubleValue",
    "RecordIntValue",
    "RecordStringValue",
    "SimpleOutput",
    "TestAction",
    "TestCondition",
    "TestNode",
    "registry",
]

#: What a test node may be told to return (`set`).
SETTABLE = ("SUCCESS", "FAILURE", "RUNNING")


def _returns(default: str = "SUCCESS") -> Port:
    return Port(
        "returns",
        default=default,
        choices=("SUCCESS", "FAILURE"),
        description="the status it returns once done",
    )


class _Counted(PortedBehaviour):
    """Counts ticks and halts; returns `expected` once done (`set_expected` changes it)."""

    KIND: ClassVar[Kind] = "Action"
    #: The port holding the status it returns once done.
    RESULT_PORT: ClassVar[str] = "returns"
    __test__ = False  # not a pytest class

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.expected = Status[str(self.port(self.RESULT_PORT))]
        self.tick_count = 0
        self.halt_count = 0

    def set_expected(self, status: str) -> None:
        if status not in SETTABLE:
            raise ValueError(f"{self.name}: cannot be told to return {status!r} ({SETTABLE})")
        self.expected = Status[status]

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            self.halt_count += 1


class TestCondition(_Counted):
    """BT.CPP's ConditionTestNode: returns `returns` (default SUCCESS) at once."""

    KIND = "Condition"
    PORTS = (_returns(),)

    def update(self) -> Status:
        self.tick_count += 1
        return self.expected


class TestAction(_Counted):
    """RUNNING for `running_ticks` ticks after it starts, then `returns`."""

    PORTS = (
        _returns(),
        Port(
            "running_ticks",
            type=int,
            default=0,
            minimum=0,
            description="ticks spent RUNNING before it returns",
        ),
    )

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.remaining = 0

    def initialise(self) -> None:
        self.remaining = int(self.port("running_ticks"))

    def update(self) -> Status:
        self.tick_count += 1
        if self.remaining > 0:
            self.remaining -= 1
            return Status.RUNNING
        return self.expected


class _Clocked(_Counted):
    """A test node on the case's fake clock (`setup(clock=...)`)."""

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.clock: Clock | None = None
        self.started = 0.0

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        self.clock = clock_from_setup(kwargs, self.name)

    def now(self) -> float:
        return require_clock(self.clock, self.name)()

    def elapsed_ms(self) -> float:
        return (self.now() - self.started) * 1000.0


class AsyncActionTest(_Clocked):
    """BT.CPP's AsyncActionTest: works `msec` ms (default 100) on the fake clock, then
    returns `returns`; RUNNING on the tick it starts whatever `msec` is."""

    PORTS: ClassVar[tuple[Port, ...]] = (
        _returns(),
        Port("msec", type=int, default=100, minimum=0, description="how long it works, in ms"),
    )

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.just_started = False

    def initialise(self) -> None:
        self.tick_count += 1
        self.started = self.now()
        self.just_started = True

    def update(self) -> Status:
        if self.just_started:
            self.just_started = False
            return Status.RUNNING
        if self.elapsed_ms() + 1e-6 >= int(self.port("msec")):
            return self.expected
        return Status.RUNNING


class MockedThreadedAction(AsyncActionTest):
    """An AsyncActionTest (default 0 ms) whose first run may raise `throws` instead."""

    PORTS: ClassVar[tuple[Port, ...]] = (
        _returns(),
        Port("msec", type=int, default=0, minimum=0, description="how long it works, in ms"),
        Port("throws", default="", description="raise this at the end of the first run"),
    )

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.to_raise = str(self.port("throws"))

    def update(self) -> Status:
        status = super().update()
        if status != Status.RUNNING and self.to_raise:
            message, self.to_raise = self.to_raise, ""
            raise RuntimeError(message)
        return status


class TestNode(_Clocked):
    """BT.CPP's TestNode (TestNodeConfig): `async_delay` ms, then `return_status` and its
    scripts."""

    PORTS = (
        Port(
            "return_status",
            default="SUCCESS",
            choices=("SUCCESS", "FAILURE"),
            description="the status it returns once done",
        ),
        Port("async_delay", type=int, default=0, minimum=0, description="ms before it is done"),
        Port("success_script", default="", description="run when it succeeds"),
        Port("failure_script", default="", description="run when it fails"),
        Port("post_script", default="", description="run when it is done"),
    )

    RESULT_PORT = "return_status"

    def initialise(self) -> None:
        self.started = self.now()

    def update(self) -> Status:
        self.tick_count += 1
        if self.elapsed_ms() + 1e-6 < int(self.port("async_delay")):
            return Status.RUNNING
        status = self.expected
        env = BlackboardEnvironment()
        names = {Status.SUCCESS: "success_script", Status.FAILURE: "failure_script"}
        for port in (names.get(status), "post_script"):
            code = str(self.port(port)) if port else ""
            if code.strip():
                parse_script(code).evaluate(env)
        return status


class KeepRunning(_Counted):
    """RUNNING on every tick, until halted."""

    PORTS = (_returns(),)

    def update(self) -> Status:
        self.tick_count += 1
        return Status.RUNNING


class SimpleOutput(PortedBehaviour):
    """Writes true to `output`; SUCCESS."""

    __test__ = False
    PORTS = (Port("output", direction="output", type=bool, description="set to true"),)

    def update(self) -> Status:
        self.set_port("output", True)
        return Status.SUCCESS


class _Record(PortedBehaviour):
    """Appends its `value` to the main tree's list entry `log` (default `received`)."""

    __test__ = False

    def update(self) -> Status:
        try:
            value = self.port("value")
        except (KeyError, PortError):  # BT.CPP: getInput failed, nothing recorded
            return Status.SUCCESS
        key = Blackboard.absolute_name("/", str(self.port("log")))
        Blackboard.set(key, [*Blackboard.storage.get(key, []), value])
        return Status.SUCCESS


def _record(name: str, kind: type) -> type[_Record]:
    ports = (
        Port("value", type=kind, description="the value to record"),
        Port("log", default="received", description="the main-tree list entry to append to"),
    )
    doc = f"Records its `value` as {kind.__name__} into the main tree's list `log`."
    return type(name, (_Record,), {"PORTS": ports, "__doc__": doc})


RecordIntValue = _record("RecordIntValue", int)
RecordDoubleValue = _record("RecordDoubleValue", float)
RecordStringValue = _record("RecordStringValue", str)
RecordBoolValue = _record("RecordBoolValue", bool)

#: Every test node, by its XML name.
TEST_NODES: tuple[type[PortedBehaviour], ...] = (
    TestCondition,
    TestAction,
    AsyncActionTest,
    MockedThreadedAction,
    TestNode,
    KeepRunning,
    SimpleOutput,
    RecordIntValue,
    RecordDoubleValue,
    RecordStringValue,
    RecordBoolValue,
)


def registry(enums: dict[str, int] | None = None) -> Registry:
    """BT.CPP's built-ins plus the test nodes (these and tests/btcpp/port_nodes.py's typed
    ones), and `enums` as scripting enums."""
    from . import port_nodes

    reg = Registry(builtin_types())
    for cls in TEST_NODES:
        reg.add(from_behaviour_class(cls, cls.KIND, "tests"))
    for node_type in port_nodes.node_types():
        reg.add(node_type)
    for name, value in (enums or {}).items():
        reg.register_enum(name, value)
    return reg
