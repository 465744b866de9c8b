"""BT.CPP 4.10's built-ins that bt_probe added from its factory list, loaded from XML and ticked.

Each behaviour test is named after the BT.CPP gtest it is modelled on (`SwitchTest.Case1` in
tests/gtest_switch.cpp -> `test_switch_test_case1`); the others say what they check. BT.CPP's
timed test actions become `Scripted` leaves that return a status per tick, and its `Script`
writes become `SetBlackboard`. The last tests compare `bt-probe nodes`' palette with
tests/data/btcpp_4_10_builtins.json, the list extracted from BT.CPP's source.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections import deque
from pathlib import Path
from typing import Any

import py_trees
import pytest
from py_trees.behaviour import Behaviour
from py_trees.blackboard import Blackboard
from py_trees.common import Access, Status

from bt_probe.bt.builtins import builtin_types, validate_children, write_stamps
from bt_probe.bt.builtins.skipping import was_skipped
from bt_probe.bt.builtins.switch import strings_match
from bt_probe.bt.loader import TreeError, load_tree, type_aliases, type_name
from bt_probe.bt.ports import AnyTypeAllowed, Port, PortedBehaviour, PortError
from bt_probe.bt.registry import Registry, from_behaviour_class

S, F, R, INVALID = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID
_CODES = {"S": S, "F": F, "R": R}
DATA = Path(__file__).parent / "data" / "btcpp_4_10_builtins.json"

#: What Record leaves saw, in order.
RECORDED: list[Any] = []


class Scripted(PortedBehaviour):
    """Test leaf: returns `script`'s statuses one per tick (S, F, R), then repeats the last.

    Counts `ticks`, and `halts` (terminate(INVALID) while RUNNING).
    """

    PORTS = (Port("script", default="S"),)

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.script = [_CODES[c] for c in self.port("script")]
        self.ticks = 0
        self.halts = 0

    def update(self) -> Status:
        status = self.script[min(self.ticks, len(self.script) - 1)]
        self.ticks += 1
        return status

    def terminate(self, new_status: Status) -> None:
        if new_status == INVALID and self.status == R:
            self.halts += 1


class Record(PortedBehaviour):
    """Test leaf: appends the blackboard value of its `value` port to RECORDED; SUCCESS."""

    PORTS = (Port("value", type=AnyTypeAllowed),)  # BT.CPP's InputPort<>(): any entry type

    def update(self) -> Status:
        key = self.ports.bindings["value"].key
        assert key is not None
        RECORDED.append(self.blackboard.get(key))
        return S


class Writer(py_trees.behaviour.Behaviour):
    """Test leaf: a plain py_trees behaviour writing `key` through its own blackboard client."""

    def __init__(self, name: str, key: str, value: Any) -> None:
        super().__init__(name)
        self.key, self.value = key, value
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=key, access=Access.WRITE)

    def update(self) -> Status:
        self.bb.set(self.key, self.value)
        return S


REGISTRY = Registry(
    [
        *builtin_types(),
        from_behaviour_class(Scripted, "Action", "tests"),
        from_behaviour_class(Record, "Action", "tests"),
    ]
)


@pytest.fixture(autouse=True)
def _clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    RECORDED.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


@pytest.fixture
def load(tmp_path: Path):
    """load(xml_body) -> the root of a tree whose main BehaviorTree holds `xml_body`."""

    def _load(body: str, *, extra: str = "") -> Behaviour:
        path = tmp_path / "tree.xml"
        path.write_text(
            '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
            f'<BehaviorTree ID="Main">\n{body}\n</BehaviorTree>\n{extra}\n</root>\n'
        )
        return load_tree(path, registry=REGISTRY).root

    return _load


def node(root: Behaviour, name: str) -> Any:
    found = [n for n in root.iterate() if n.name == name]
    assert len(found) == 1, name
    return found[0]


def tick(root: Behaviour) -> Status:
    root.tick_once()
    return root.status


def tick_while_running(root: Behaviour, limit: int = 100) -> Status:
    """BT.CPP's Tree::tickWhileRunning: tick at least once, until the root is not RUNNING."""
    for _ in range(limit):
        if tick(root) != R:
            return root.status
    raise AssertionError(f"still RUNNING after {limit} ticks")


def halt(root: Behaviour) -> None:
    """BT.CPP's Tree::haltTree."""
    root.stop(INVALID)


# ------------------------------------------------------------------------------------------
# Switch2 ... Switch6 (tests/gtest_switch.cpp: a Switch2 on {my_var}, cases "1" and "42")

SWITCH = """
<Switch2 name="switch" variable="{{my_var}}" case_1="1" case_2="42">
  <Scripted name="action_1" script="{a1}"/>
  <Scripted name="action_42" script="{a42}"/>
  <Scripted name="action_default" script="{ad}"/>
</Switch2>"""


def switch(load, a1: str = "RS", a42: str = "RS", ad: str = "RS") -> Behaviour:
    return load(SWITCH.format(a1=a1, a42=a42, ad=ad))


def statuses(root: Behaviour, *names: str) -> tuple[Status, ...]:
    return tuple(node(root, n).status for n in names)


ACTIONS = ("action_1", "action_42", "action_default")


def test_switch_test_default_case(load):
    root = switch(load)
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (INVALID, INVALID, R)
    assert tick(root) == S
    assert statuses(root, *ACTIONS) == (INVALID, INVALID, S)


def test_switch_test_case1(load):
    root = switch(load)
    py_trees.blackboard.Blackboard.set("my_var", "1")
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (R, INVALID, INVALID)
    assert tick(root) == S


def test_switch_test_case2(load):
    root = switch(load)
    py_trees.blackboard.Blackboard.set("my_var", "42")
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (INVALID, R, INVALID)
    assert tick(root) == S


def test_switch_test_case_none(load):
    root = switch(load)
    py_trees.blackboard.Blackboard.set("my_var", "none")
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (INVALID, INVALID, R)
    assert tick(root) == S


def test_switch_test_case_switch_to_default(load):
    root = switch(load, a1="RRRS")
    py_trees.blackboard.Blackboard.set("my_var", "1")
    assert tick(root) == R and tick(root) == R
    assert statuses(root, *ACTIONS) == (R, INVALID, INVALID)
    py_trees.blackboard.Blackboard.set("my_var", "")  # not reactive: nothing until the tick
    assert statuses(root, *ACTIONS) == (R, INVALID, INVALID)
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (INVALID, INVALID, R)
    assert node(root, "action_1").halts == 1
    assert tick(root) == S


def test_switch_test_case_switch_to_action2(load):
    root = switch(load, a1="RRRS")
    py_trees.blackboard.Blackboard.set("my_var", "1")
    assert tick(root) == R
    py_trees.blackboard.Blackboard.set("my_var", "42")
    assert tick(root) == R
    assert statuses(root, *ACTIONS) == (INVALID, R, INVALID)
    assert node(root, "action_1").halts == 1
    assert tick(root) == S


def test_switch_test_action_failure(load):
    root = switch(load, a1="RF")
    py_trees.blackboard.Blackboard.set("my_var", "1")
    assert tick(root) == R
    assert tick(root) == F


def test_switch_string_equality_rejects_trailing_characters():
    assert strings_match("5", "5") and strings_match("5", "5.0") and strings_match("42", "42")
    assert strings_match("-7", "-7")
    for a, b in [("5abc", "5"), ("42xxxx", "42"), ("1.0junk", "1.0"), ("5 ", "5"), ("none", "1")]:
        assert not strings_match(a, b), (a, b)


def test_switch_compares_non_text_values_as_bt_cpp_converts_them(load):
    root = switch(load, a1="S", a42="S", ad="S")
    py_trees.blackboard.Blackboard.set("my_var", 42)
    assert tick(root) == S and node(root, "action_42").ticks == 1
    py_trees.blackboard.Blackboard.set("my_var", 1.0)  # "1.000000" matches "1" as a real
    assert tick(root) == S and node(root, "action_1").ticks == 1
    py_trees.blackboard.Blackboard.set("my_var", True)  # a bool is 1 to BT.CPP
    assert tick(root) == S and node(root, "action_1").ticks == 2
    py_trees.blackboard.Blackboard.set("my_var", [1])  # not convertible: the default
    assert tick(root) == S and node(root, "action_default").ticks == 1


def test_switch_case_from_the_blackboard_and_missing_case_entry(load):
    root = load(
        '<Switch3 variable="{v}" case_1="{c1}" case_2="b" case_3="{c3}">'
        '<Scripted name="one"/><Scripted name="two"/><Scripted name="three"/>'
        '<Scripted name="default"/></Switch3>'
    )
    py_trees.blackboard.Blackboard.set("v", "x")
    py_trees.blackboard.Blackboard.set("c3", "x")  # c1 is missing: never matches
    assert tick(root) == S and node(root, "three").ticks == 1
    py_trees.blackboard.Blackboard.set("c1", "x")
    assert tick(root) == S and node(root, "one").ticks == 1


def test_switch_halt_halts_the_running_child_and_restarts(load):
    root = switch(load, a1="R")
    py_trees.blackboard.Blackboard.set("my_var", "1")
    assert tick(root) == R
    halt(root)
    assert node(root, "action_1").halts == 1 and root.status == INVALID
    assert tick(root) == R and node(root, "action_1").ticks == 2


def test_switch_passes_a_skipped_child_on(load):
    root = load(
        '<Switch2 variable="a" case_1="a" case_2="b">'
        '<SkipUnlessUpdated entry="nothing"><Scripted name="x"/></SkipUnlessUpdated>'
        '<Scripted name="y"/><Scripted name="z"/></Switch2>'
    )
    assert tick(root) == S and was_skipped(root)


COLORS = {"Red": 0, "Blue": 1, "Green": 2, "Undefined": 3}
SWITCH_ENUM = """
<Switch4 variable="{my_color}" case_1="Red" case_2="Blue" case_3="Green" case_4="Undefined">
  <AlwaysFailure name="case_red"/>
  <AlwaysSuccess name="case_blue"/>
  <AlwaysFailure name="case_green"/>
  <AlwaysFailure name="case_undefined"/>
  <AlwaysFailure name="default_case"/>
</Switch4>"""


def test_enums_switch_node_with_enum(load):
    root = load(SWITCH_ENUM)
    root.bind_enums(COLORS)
    Blackboard.set("my_color", 1)  # BT.CPP: <Script code=" my_color := Blue "/>
    assert tick_while_running(root) == S
    Blackboard.set("my_color", "Green")  # a name on either side
    assert tick_while_running(root) == F and node(root, "case_green").status == F


def test_enums_switch_node_with_enum_registered_in_the_registry(tmp_path):
    registry = Registry(builtin_types())
    registry.enums.update(COLORS)  # type: ignore[attr-defined]
    path = tmp_path / "tree.xml"
    path.write_text(
        f'<root BTCPP_format="4"><BehaviorTree ID="Main">{SWITCH_ENUM}</BehaviorTree></root>'
    )
    root = load_tree(path, registry=registry).root
    Blackboard.set("my_color", 1)
    assert tick_while_running(root) == S


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_switch_needs_exactly_cases_plus_one_children(load, n):
    kids = "<AlwaysSuccess/>" * n
    cases = " ".join(f'case_{i}="{i}"' for i in range(1, n + 1))
    with pytest.raises(TreeError, match=f"Switch{n}"):
        load(f'<Switch{n} variable="1" {cases}>{kids}</Switch{n}>')  # one short
    with pytest.raises(TreeError, match=f"Switch{n}"):
        load(f'<Switch{n} variable="1" {cases}>{kids}<AlwaysSuccess/><AlwaysSuccess/></Switch{n}>')
    root = load(f'<Switch{n} variable="{n}" {cases}>{kids}<AlwaysFailure/></Switch{n}>')
    assert tick(root) == S  # the last case matched, not the default
    assert validate_children(f"Switch{n}", {}, n) == (
        f"Switch{n} takes exactly {n + 1} children, got {n}"
    )


# ------------------------------------------------------------------------------------------
# ParallelAll (tests/gtest_parallel.cpp)

PARALLEL_ALL = """
<ParallelAll max_failures="{m}">
  <Scripted name="first" script="RF"/>
  <Scripted name="second" script="RRRS"/>
  <Scripted name="third" script="RRRS"/>
</ParallelAll>"""


def test_parallel_parallel_all_max_failures_1(load):
    root = load(PARALLEL_ALL.format(m=1))
    assert tick_while_running(root) == F
    # every child ran to its end, and none was ticked again once it had finished
    ticks = [node(root, n).ticks for n in ("first", "second", "third")]
    assert ticks == [2, 4, 4]
    assert [node(root, n).halts for n in ("first", "second", "third")] == [0, 0, 0]


def test_parallel_parallel_all_max_failures_2(load):
    root = load(PARALLEL_ALL.format(m=2))
    assert tick_while_running(root) == S
    assert [node(root, n).ticks for n in ("first", "second", "third")] == [2, 4, 4]


def test_parallel_all_negative_max_failures_counts_from_the_end(load):
    root = load(PARALLEL_ALL.format(m=-1))  # -1: all three must fail
    assert tick_while_running(root) == S
    root = load(PARALLEL_ALL.format(m=-3))  # -3: 3 + 1 - 3 = 1
    assert tick_while_running(root) == F


def test_parallel_all_zero_max_failures_always_fails(load):
    # BT.CPP fails when failures >= threshold, so 0 fails even with no failure
    root = load('<ParallelAll max_failures="0"><AlwaysSuccess/></ParallelAll>')
    assert tick(root) == F


def test_parallel_all_threshold_above_children_is_a_load_error(load):
    with pytest.raises(TreeError, match="max_failures=4 is more than its 3 children"):
        load(PARALLEL_ALL.format(m=4))
    assert validate_children("ParallelAll", {"max_failures": 3}, 3) is None


def test_parallel_all_threshold_from_the_blackboard_is_checked_at_the_tick(load):
    root = load(PARALLEL_ALL.format(m="{m}"))
    py_trees.blackboard.Blackboard.set("m", 5)
    with pytest.raises(PortError, match="could never fail"):
        tick(root)


def test_parallel_all_restarts_every_child_after_finishing_and_halt_resets(load):
    root = load(PARALLEL_ALL.format(m=1))
    assert tick(root) == R
    halt(root)
    assert [node(root, n).halts for n in ("first", "second", "third")] == [1, 1, 1]
    assert tick(root) == R
    assert [node(root, n).ticks for n in ("first", "second", "third")] == [2, 2, 2]


def test_parallel_all_skipped_children(load):
    root = load(
        "<ParallelAll>"
        '<SkipUnlessUpdated entry="nothing"><Scripted name="a"/></SkipUnlessUpdated>'
        '<SkipUnlessUpdated entry="nothing"><Scripted name="b"/></SkipUnlessUpdated>'
        "</ParallelAll>"
    )
    assert tick(root) == S and was_skipped(root)
    root = load(
        "<ParallelAll>"
        '<SkipUnlessUpdated entry="nothing"><Scripted name="a"/></SkipUnlessUpdated>'
        '<Scripted name="b" script="RS"/>'
        "</ParallelAll>"
    )
    assert tick(root) == R
    assert tick(root) == S and not was_skipped(root)


def test_parallel_all_needs_a_child(load):
    with pytest.raises(TreeError, match="ParallelAll needs at least 1 child"):
        load('<ParallelAll max_failures="0"></ParallelAll>')


# ------------------------------------------------------------------------------------------
# TryCatch (tests/gtest_try_catch.cpp; TestA/TestB/TestC count their ticks and succeed)


def try_catch(load, *children: str, attrs: str = "") -> Behaviour:
    return load(f"<TryCatch {attrs}>{''.join(children)}</TryCatch>")


def leaf(name: str, script: str = "S") -> str:
    return f'<Scripted name="{name}" script="{script}"/>'


def ticks(root: Behaviour, *names: str) -> list[int]:
    return [node(root, n).ticks for n in names]


def test_try_catch_test_all_try_children_succeed(load):
    root = try_catch(load, leaf("TestA"), leaf("TestB"), leaf("TestC"))
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB", "TestC") == [1, 1, 0]


def test_try_catch_test_first_child_fails_catch_executed(load):
    root = try_catch(load, "<AlwaysFailure/>", leaf("TestA"), leaf("TestB"))
    assert tick_while_running(root) == F
    assert ticks(root, "TestA", "TestB") == [0, 1]


def test_try_catch_test_second_child_fails_catch_executed(load):
    root = try_catch(load, leaf("TestA"), "<AlwaysFailure/>", leaf("TestB"))
    assert tick_while_running(root) == F
    assert ticks(root, "TestA", "TestB") == [1, 1]


def test_try_catch_test_catch_returns_failure_node_still_returns_failure(load):
    root = try_catch(load, "<AlwaysFailure/>", "<AlwaysFailure/>")
    assert tick_while_running(root) == F


def test_try_catch_test_catch_returns_success_node_still_returns_failure(load):
    root = try_catch(load, "<AlwaysFailure/>", "<AlwaysSuccess/>")
    assert tick_while_running(root) == F


def test_try_catch_test_try_child_running(load):
    root = try_catch(load, leaf("RunningThenSuccess", "RS"), leaf("TestA"))
    assert tick(root) == R
    assert tick_while_running(root) == S
    assert ticks(root, "TestA") == [0]


def test_try_catch_test_catch_child_running(load):
    root = try_catch(load, "<AlwaysFailure/>", leaf("RunningThenFailure", "RF"))
    assert tick(root) == R
    assert tick_while_running(root) == F


def test_try_catch_test_minimum_two_children_parse_time_validation(load):
    with pytest.raises(TreeError, match="TryCatch needs at least 2 children"):
        try_catch(load, "<AlwaysSuccess/>")


def test_try_catch_test_re_execute_after_success(load):
    root = try_catch(load, leaf("TestA"), leaf("TestB"))
    assert tick_while_running(root) == S and ticks(root, "TestA") == [1]
    halt(root)
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [2, 0]


def test_try_catch_test_re_execute_after_failure(load):
    root = try_catch(load, leaf("FailThenSucceed", "FS"), leaf("TestA"))
    assert tick_while_running(root) == F and ticks(root, "TestA") == [1]
    halt(root)
    assert tick_while_running(root) == S and ticks(root, "TestA") == [1]


def test_try_catch_test_catch_on_halt_disabled(load):
    root = try_catch(load, leaf("AlwaysRunning", "R"), leaf("CountCatch"))
    assert tick(root) == R
    halt(root)
    assert ticks(root, "CountCatch") == [0]
    assert node(root, "AlwaysRunning").halts == 1


def test_try_catch_test_catch_on_halt_enabled(load):
    root = try_catch(
        load, leaf("AlwaysRunning", "R"), leaf("CountCatch"), attrs='catch_on_halt="true"'
    )
    assert tick(root) == R
    halt(root)
    assert ticks(root, "CountCatch") == [1]
    assert node(root, "AlwaysRunning").halts == 1 and root.status == INVALID


def test_try_catch_catch_on_halt_halts_a_catch_that_is_still_running(load):
    root = try_catch(load, leaf("Try", "R"), leaf("Catch", "R"), attrs='catch_on_halt="true"')
    assert tick(root) == R
    halt(root)
    assert ticks(root, "Catch") == [1] and node(root, "Catch").halts == 1


def test_try_catch_test_catch_on_halt_not_triggered_when_already_in_catch(load):
    root = try_catch(
        load, "<AlwaysFailure/>", leaf("RunningCatch", "R"), attrs='catch_on_halt="true"'
    )
    assert tick(root) == R and ticks(root, "RunningCatch") == [1]
    halt(root)
    assert ticks(root, "RunningCatch") == [1] and node(root, "RunningCatch").halts == 1


def test_try_catch_test_async_catch_completes_inside_sequence(load):
    root = load(
        "<Sequence><TryCatch><AlwaysFailure/>"
        + leaf("AsyncCleanup", "RRRRRS")
        + "</TryCatch>"
        + leaf("TestA")
        + "</Sequence>"
    )
    for i in range(5):
        assert tick(root) == R
        assert ticks(root, "AsyncCleanup") == [i + 1]
    assert tick(root) == F
    assert ticks(root, "AsyncCleanup", "TestA") == [6, 0]


def test_try_catch_test_single_try_child_success(load):
    root = try_catch(load, leaf("TestA"), leaf("TestB"))
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [1, 0]


def test_try_catch_test_many_try_children_third_fails(load):
    root = try_catch(load, leaf("TestA"), leaf("TestB"), "<AlwaysFailure/>", leaf("TestC"))
    assert tick_while_running(root) == F
    assert ticks(root, "TestA", "TestB", "TestC") == [1, 1, 1]


def test_try_catch_skipped_try_children(load):
    skip = '<SkipUnlessUpdated entry="nothing"><AlwaysFailure/></SkipUnlessUpdated>'
    root = try_catch(load, skip, leaf("Catch"))
    assert tick(root) == S and was_skipped(root) and ticks(root, "Catch") == [0]
    root = try_catch(load, skip, leaf("TestA"), leaf("Catch"))
    assert tick(root) == S and not was_skipped(root)


# ------------------------------------------------------------------------------------------
# LoopInt, LoopDouble, LoopString, LoopBool (tests/gtest_loop.cpp, gtest_ports.cpp)


def test_loop_node_static_int_queue(load):
    root = load('<LoopInt queue="1;2;3;4;5" value="{val}"><Record value="{val}"/></LoopInt>')
    assert tick_while_running(root) == S
    assert RECORDED == [1, 2, 3, 4, 5]


def test_loop_node_static_double_queue(load):
    root = load(
        '<LoopDouble queue="1.5;2.5;3.5" value="{val}"><Record value="{val}"/></LoopDouble>'
    )
    assert tick_while_running(root) == S
    assert RECORDED == [1.5, 2.5, 3.5]


def test_loop_node_static_string_queue(load):
    root = load(
        '<LoopString queue="hello;world;test" value="{val}"><Record value="{val}"/></LoopString>'
    )
    assert tick_while_running(root) == S
    assert RECORDED == ["hello", "world", "test"]


@pytest.mark.parametrize(("if_empty", "status"), [("SUCCESS", S), ("FAILURE", F), ("SKIPPED", S)])
def test_loop_node_empty_queue_returns(load, if_empty, status):
    # EmptyQueue_ReturnsSuccess, EmptyQueue_ReturnsFailure, EmptyQueue_ReturnsSkipped
    root = load(
        f'<LoopInt queue="" if_empty="{if_empty}" value="{{val}}">'
        '<Scripted name="CountTicks"/></LoopInt>'
    )
    assert tick_while_running(root) == status
    assert was_skipped(root) == (if_empty == "SKIPPED")
    assert ticks(root, "CountTicks") == [0]


def test_loop_node_child_failure_stops_loop(load):
    root = load(
        '<LoopInt queue="1;2;3;4;5" value="{val}"><Scripted name="F" script="SSF"/></LoopInt>'
    )
    assert tick_while_running(root) == F
    assert ticks(root, "F") == [3]


def test_loop_node_dynamic_queue_from_blackboard(load):
    root = load('<LoopInt queue="{my_queue}" value="{val}"><Record value="{val}"/></LoopInt>')
    queue = deque([10, 20, 30])
    py_trees.blackboard.Blackboard.set("my_queue", queue)
    assert tick_while_running(root) == S
    assert RECORDED == [10, 20, 30]
    assert not queue  # a shared queue: popped in place


def test_loop_shared_queue_is_re_read_before_each_pop(load):
    root = load('<LoopInt queue="{q}" value="{val}"><Record value="{val}"/></LoopInt>')
    queue = deque([1])
    py_trees.blackboard.Blackboard.set("q", queue)
    assert tick(root) == R and RECORDED == [1]
    queue.append(2)  # another node pushes more while the loop runs
    assert tick(root) == R and RECORDED == [1, 2]
    assert tick(root) == S


def test_loop_node_vector_input_issue969(load):
    root = load('<LoopInt queue="{my_vector}" value="{val}"><Record value="{val}"/></LoopInt>')
    vector = [100, 200, 300]
    py_trees.blackboard.Blackboard.set("my_vector", vector)
    assert tick_while_running(root) == S
    assert RECORDED == [100, 200, 300]
    assert vector == [100, 200, 300]  # a vector is copied, not popped


def test_loop_node_bool_queue(load):
    root = load(
        '<LoopBool queue="true;false;true" value="{val}"><Record value="{val}"/></LoopBool>'
    )
    assert tick_while_running(root) == S
    assert RECORDED == [True, False, True]


def test_loop_node_restart_after_completion(load):
    root = load('<LoopInt queue="1;2;3" value="{val}"><Scripted name="CountTicks"/></LoopInt>')
    assert tick_while_running(root) == S and ticks(root, "CountTicks") == [3]
    halt(root)
    assert tick_while_running(root) == S and ticks(root, "CountTicks") == [6]


def test_loop_node_restart_after_completion_vector_from_blackboard(load):
    root = load(
        '<LoopInt queue="{my_vector}" value="{val}"><Scripted name="CountTicks"/></LoopInt>'
    )
    py_trees.blackboard.Blackboard.set("my_vector", [1, 2, 3])
    assert tick_while_running(root) == S and ticks(root, "CountTicks") == [3]
    halt(root)
    py_trees.blackboard.Blackboard.set("my_vector", [1, 2, 3])
    assert tick_while_running(root) == S and ticks(root, "CountTicks") == [6]


def test_port_test_loop_node_accepts_vector_issue969(load):
    root = load(
        '<Sequence><SetBlackboard value="{nums}" output_key="copy"/>'
        '<LoopDouble queue="{copy}" value="{val}"><Record value="{val}"/></LoopDouble></Sequence>'
    )
    py_trees.blackboard.Blackboard.set("nums", [10.0, 20, "30.5"])
    assert tick_while_running(root) == S
    assert RECORDED == [10.0, 20.0, 30.5]


def test_port_test_subtree_string_literal_to_loop_double_issue1065(load):
    root = load(
        '<SubTree ID="LoopSubTree" queue="1;2;3"/>',
        extra='<BehaviorTree ID="LoopSubTree"><LoopDouble queue="{queue}" value="{number}">'
        '<Record value="{number}"/></LoopDouble></BehaviorTree>',
    )
    assert tick_while_running(root) == S
    assert RECORDED == [1.0, 2.0, 3.0]


def test_loop_string_from_the_blackboard_and_running_child(load):
    root = load(
        '<LoopString queue="{q}" value="{v}"><Scripted name="Slow" script="RS"/></LoopString>'
    )
    py_trees.blackboard.Blackboard.set("q", "a;b")
    statuses_ = [tick(root) for _ in range(4)]
    # a: the child runs, is resumed without a pop, succeeds (the loop stays RUNNING); b: the
    # child (whose script is used up) succeeds at once; then the queue is empty
    assert statuses_ == [R, R, R, S]
    assert ticks(root, "Slow") == [3]
    assert py_trees.blackboard.Blackboard.get("v") == "b"


def test_loop_halt_halts_the_child_and_takes_the_queue_afresh(load):
    root = load('<LoopInt queue="1;2" value="{v}"><Scripted name="Slow" script="R"/></LoopInt>')
    assert tick(root) == R and py_trees.blackboard.Blackboard.get("v") == 1
    halt(root)
    assert node(root, "Slow").halts == 1
    assert tick(root) == R and py_trees.blackboard.Blackboard.get("v") == 1


def test_loop_bad_items(load):
    with pytest.raises(TreeError, match="queue item"):
        load('<LoopInt queue="1;x" value="{v}"><AlwaysSuccess/></LoopInt>')
    root = load('<LoopInt queue="{q}" value="{v}"><AlwaysSuccess/></LoopInt>')
    with pytest.raises(PortError, match="not on the blackboard"):
        tick(root)
    py_trees.blackboard.Blackboard.set("q", {"not": "a queue"})
    with pytest.raises(PortError, match="must hold a deque"):
        tick(root)
    py_trees.blackboard.Blackboard.set("q", [True])
    with pytest.raises(PortError, match="is not int"):
        tick(root)


@pytest.mark.parametrize("loop", ["LoopInt", "LoopDouble", "LoopString", "LoopBool"])
def test_loops_take_exactly_one_child(load, loop):
    with pytest.raises(TreeError, match=f"{loop} needs exactly 1 child, has 0"):
        load(f'<{loop} queue="" value="{{v}}"></{loop}>')
    with pytest.raises(TreeError, match=f"{loop} needs exactly 1 child, has 2"):
        load(f'<{loop} queue="" value="{{v}}"><AlwaysSuccess/><AlwaysSuccess/></{loop}>')


# ------------------------------------------------------------------------------------------
# WasEntryUpdated, SkipUnlessUpdated, WaitValueUpdate (tests/gtest_updates.cpp)

CHECK = """
<BehaviorTree ID="Check">
  <Sequence>
    <Fallback>
      <WasEntryUpdated entry="A"/>
      <Scripted name="TestA"/>
    </Fallback>
    <SkipUnlessUpdated entry="A">
      <Scripted name="TestB"/>
    </SkipUnlessUpdated>
  </Sequence>
</BehaviorTree>"""


def test_entry_updates_no_entry(load):
    root = load('<Sequence><SubTree ID="Check" _autoremap="true"/></Sequence>', extra=CHECK)
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [1, 0]


def test_entry_updates_initialized(load):
    root = load(
        '<Sequence><SetBlackboard value="1" output_key="A"/>'
        '<SetBlackboard value="1" output_key="B"/>'
        '<SubTree ID="Check" _autoremap="true"/></Sequence>',
        extra=CHECK,
    )
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [0, 1]


def test_entry_updates_update_once(load):
    root = load(
        '<Sequence><SetBlackboard value="1" output_key="A"/><Repeat num_cycles="2">'
        '<SubTree ID="Check" _autoremap="true"/></Repeat></Sequence>',
        extra=CHECK,
    )
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [1, 1]


def test_entry_updates_update_twice(load):
    root = load(
        '<Repeat num_cycles="2"><Sequence><SetBlackboard value="1" output_key="A"/>'
        '<SubTree ID="Check" _autoremap="true"/></Sequence></Repeat>',
        extra=CHECK,
    )
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB") == [0, 2]  # the same value written again counts


def test_was_entry_updated_sees_every_writer_and_unset(load):
    root = load('<WasEntryUpdated entry="{A}"/>')
    assert tick(root) == F  # no entry
    writer = Writer("writer", "A", 1)
    writer.tick_once()  # a user's behaviour, through its own py_trees client
    assert tick(root) == S and tick(root) == F
    Blackboard.set("A", 1)  # py_trees' static setter (what scripts use)
    assert tick(root) == S
    Blackboard.unset("A")
    assert tick(root) == F
    writer.tick_once()
    assert tick(root) == S


def test_skip_unless_updated_resumes_a_running_child_without_looking(load):
    root = load(
        '<SkipUnlessUpdated entry="A"><Scripted name="Slow" script="RRS"/></SkipUnlessUpdated>'
    )
    assert tick(root) == S and was_skipped(root)
    Blackboard.set("A", 1)
    assert tick(root) == R and tick(root) == R  # not written again, but the child runs on
    assert tick(root) == S and not was_skipped(root) and ticks(root, "Slow") == [3]
    assert tick(root) == S and was_skipped(root) and ticks(root, "Slow") == [3]


def test_skip_unless_updated_halt_halts_the_child(load):
    root = load(
        '<SkipUnlessUpdated entry="A"><Scripted name="Slow" script="R"/></SkipUnlessUpdated>'
    )
    Blackboard.set("A", 1)
    assert tick(root) == R
    halt(root)
    assert node(root, "Slow").halts == 1
    assert tick(root) == S and was_skipped(root)  # halted: it looks again, nothing new


def test_skip_unless_updated_passes_a_skipped_child_on(load):
    root = load(
        '<SkipUnlessUpdated entry="A"><SkipUnlessUpdated entry="B"><AlwaysFailure/>'
        "</SkipUnlessUpdated></SkipUnlessUpdated>"
    )
    Blackboard.set("A", 1)
    assert tick(root) == S and was_skipped(root)


def test_wait_value_update_runs_until_the_entry_is_written(load):
    root = load('<WaitValueUpdate entry="A"><Scripted name="Then" script="F"/></WaitValueUpdate>')
    assert tick(root) == R and tick(root) == R and ticks(root, "Then") == [0]
    Blackboard.set("A", 0)
    assert tick(root) == F and ticks(root, "Then") == [1]
    assert tick(root) == R


def test_entry_update_nodes_in_a_subtree_use_its_keys(load):
    root = load(
        '<Sequence><SetBlackboard value="1" output_key="outer"/>'
        '<SubTree ID="Inner" value="{outer}"/></Sequence>',
        extra='<BehaviorTree ID="Inner"><WasEntryUpdated entry="{value}"/></BehaviorTree>',
    )
    assert tick(root) == S


def test_entry_update_nodes_with_a_bare_name_in_a_subtree_use_its_private_entry(load):
    root = load(
        '<Sequence><SetBlackboard value="1" output_key="A"/><SubTree ID="Inner"/></Sequence>',
        extra='<BehaviorTree ID="Inner"><WasEntryUpdated name="was" entry="A"/></BehaviorTree>',
    )
    assert node(root, "was").watch.key != "A"  # the SubTree's own A, not the main tree's


def test_entry_update_nodes_take_no_other_children(load):
    with pytest.raises(TreeError, match="WasEntryUpdated is a leaf"):
        load('<WasEntryUpdated entry="A"><AlwaysSuccess/></WasEntryUpdated>')
    for name in ("SkipUnlessUpdated", "WaitValueUpdate"):
        with pytest.raises(TreeError, match=f"{name} needs exactly 1 child, has 2"):
            load(f'<{name} entry="A"><AlwaysSuccess/><AlwaysSuccess/></{name}>')
    with pytest.raises(TreeError, match="missing required port 'entry'"):
        load("<WasEntryUpdated/>")


def test_write_stamps_cost_nothing_until_an_entry_update_node_is_built(load):
    saved = Blackboard.storage
    Blackboard.storage = dict(saved)  # as a process that never built one
    try:
        root = load(
            '<Sequence><SetBlackboard value="1" output_key="A"/><AlwaysSuccess/></Sequence>'
        )
        assert tick(root) == S and type(Blackboard.storage) is dict
        load('<WasEntryUpdated entry="A"/>')
        assert isinstance(Blackboard.storage, write_stamps.StampedStorage)
        assert Blackboard.storage["/A"] == "1"  # the contents are kept
        Blackboard.clear()  # what tests and runs do: the stamping storage stays
        assert isinstance(Blackboard.storage, write_stamps.StampedStorage)
    finally:
        Blackboard.storage = saved


def test_write_stamps_reinstall_if_the_storage_is_swapped_back(load):
    root = load('<WasEntryUpdated entry="A"/>')
    Blackboard.set("A", 1)
    assert tick(root) == S
    Blackboard.storage = dict(Blackboard.storage)
    assert tick(root) == S  # a fresh stamp: counted as written once more
    assert isinstance(Blackboard.storage, write_stamps.StampedStorage)
    assert tick(root) == F


def test_stamped_storage_stamps_every_way_of_writing():
    storage = write_stamps.StampedStorage({"/a": 1})
    first = storage.stamps["/a"]
    storage["/a"] = 1
    assert storage.stamps["/a"] > first
    storage.update({"/b": 2}, c=3)
    storage |= {"/d": 4}
    storage.setdefault("/e", 5)
    assert set(storage.stamps) == {"/a", "/b", "c", "/d", "/e"}
    del storage["/a"]
    storage.pop("/b")
    storage.popitem()
    assert set(storage.stamps) == set(storage)
    storage.clear()
    assert not storage.stamps


# ------------------------------------------------------------------------------------------
# AsyncSequence, AsyncFallback (tests/gtest_reactive.cpp)


def test_reactive_running_children(load):
    root = load(
        "<ReactiveSequence>"
        '<Sequence name="first">' + leaf("TestA") + leaf("TestB") + leaf("TestC") + "</Sequence>"
        '<AsyncSequence name="second">'
        + leaf("TestD")
        + leaf("TestE")
        + leaf("TestF")
        + "</AsyncSequence></ReactiveSequence>"
    )
    assert tick_while_running(root) == S
    assert ticks(root, "TestA", "TestB", "TestC") == [3, 3, 3]
    assert ticks(root, "TestD", "TestE", "TestF") == [1, 1, 1]


def test_async_sequence_yields_after_each_child_that_finished_at_once(load):
    root = load("<AsyncSequence>" + leaf("a", "RS") + leaf("b") + leaf("c") + "</AsyncSequence>")
    # a was RUNNING, then succeeds: b is ticked in the same tick (no yield), then yields
    assert [tick(root) for _ in range(3)] == [R, R, S]
    assert ticks(root, "a", "b", "c") == [2, 1, 1]


def test_async_sequence_failure_restarts_and_halt_resets(load):
    root = load("<AsyncSequence>" + leaf("a") + leaf("b", "F") + "</AsyncSequence>")
    assert [tick(root) for _ in range(3)] == [R, F, R]
    assert ticks(root, "a", "b") == [2, 1]
    root = load("<AsyncSequence>" + leaf("a") + leaf("b", "R") + "</AsyncSequence>")
    assert [tick(root) for _ in range(2)] == [R, R]
    halt(root)
    assert node(root, "b").halts == 1
    assert tick(root) == R and ticks(root, "a", "b") == [2, 1]


def test_async_fallback_yields_after_each_child_that_failed_at_once(load):
    root = load(
        "<AsyncFallback>" + leaf("a", "F") + leaf("b", "F") + leaf("c") + "</AsyncFallback>"
    )
    assert [tick(root) for _ in range(3)] == [R, R, S]
    root = load("<AsyncFallback>" + leaf("a", "F") + leaf("b", "F") + "</AsyncFallback>")
    assert [tick(root) for _ in range(2)] == [R, F]


def test_async_controls_pass_skipped_children_within_the_tick(load):
    skip = '<SkipUnlessUpdated entry="nothing"><AlwaysFailure/></SkipUnlessUpdated>'
    for control in ("AsyncSequence", "AsyncFallback"):
        root = load(f"<{control}>{skip}{skip}</{control}>")
        assert tick(root) == S and was_skipped(root), control
    root = load(f"<AsyncFallback>{skip}<AlwaysFailure/></AsyncFallback>")
    assert tick(root) == F


# ------------------------------------------------------------------------------------------
# The palette against BT.CPP 4.10's list

#: Built-ins bt_probe does not register (yet). The test asserts this set exactly, so it fails
#: both when one of these gets registered and when another goes missing: update it then. It
#: held the scripting nodes (Script, ScriptCondition, Precondition) until
#: bt_probe.bt.builtins.scripting registered them.
EXPECTED_MISSING: set[str] = set()
#: Registered with ports that differ from BT.CPP's, and why. The test fails if this list is
#: not exactly what differs, so a fix (or a new difference) has to update it.
KNOWN_PORT_DIFFERENCES = {
    # BT.CPP: a BidirectionalPort; bt_probe ports take a literal only on inputs, and
    # output_key is a bare entry name.
    ("SetBlackboard", "output_key"): "direction inout != input",
    # BT.CPP: an untyped BidirectionalPort("queue"), to accept "1;2;3" and shared queues;
    # bt_probe: an input (literals are refused on inout ports).
    **{
        (f"Loop{t}", "queue"): "direction inout != input"
        for t in ("Int", "Double", "String", "Bool")
    },
    # BT.CPP: InputPort<NodeStatus>; bt_probe has no NodeStatus port type: a string with
    # the allowed names as choices.
    **{
        (f"Loop{t}", "if_empty"): "type BT::NodeStatus != std::string"
        for t in ("Int", "Double", "String", "Bool")
    },
    ("Precondition", "else"): "type BT::NodeStatus != std::string",
}
#: Handled by the loader itself, not a registered node.
LOADER_NODES = {"SubTree"}
#: BT.CPP port types that take any value: any bt_probe type matches them.
UNTYPED = {"BT::AnyTypeAllowed", "BT::Any"}


def btcpp_builtins() -> list[dict[str, Any]]:
    data = json.loads(DATA.read_text())
    assert data["btcpp_version"] == "4.10.0" and len(data["commit"]) == 40
    return [n for n in data["nodes"] if "only_if" not in n]


@pytest.fixture(scope="module")
def palette() -> dict[str, ET.Element]:
    """The TreeNodesModel `bt-probe nodes` prints, by node ID."""
    out = subprocess.run(
        [sys.executable, "-m", "bt_probe", "nodes"], check=True, capture_output=True, text=True
    ).stdout
    model = ET.fromstring(out).find("TreeNodesModel")
    assert model is not None
    return {el.get("ID", ""): el for el in model}


def _type_matches(btcpp: str, ours: str) -> bool:
    if btcpp in UNTYPED:
        return True
    kinds = {type_name(k): k for k in (str, int, float, bool)}
    return ours in kinds and btcpp in type_aliases(kinds[ours])


def _defaults_match(btcpp: str | None, ours: str | None, ours_type: str) -> bool:
    if btcpp is None or ours is None:
        return btcpp is ours
    kinds = {type_name(k): k for k in (str, int, float, bool)}
    port = Port("p", type=kinds.get(ours_type, str))
    try:
        return port.parse_literal(btcpp) == port.parse_literal(ours)
    except PortError:
        return btcpp == ours


def port_differences(node_: dict[str, Any], el: ET.Element) -> dict[tuple[str, str], str]:
    name = node_["name"]
    ours = {p.get("name"): p for p in el}
    out: dict[tuple[str, str], str] = {}
    for port in node_["ports"]:
        mine = ours.pop(port["name"], None)
        if mine is None:
            out[(name, port["name"])] = "missing"
            continue
        direction = mine.tag.removesuffix("_port")
        if direction != port["direction"]:
            out[(name, port["name"])] = f"direction {port['direction']} != {direction}"
        elif not _type_matches(port["type"], mine.get("type", "")):
            out[(name, port["name"])] = f"type {port['type']} != {mine.get('type')}"
        elif not _defaults_match(port.get("default"), mine.get("default"), mine.get("type", "")):
            out[(name, port["name"])] = f"default {port.get('default')} != {mine.get('default')}"
    for extra in ours:
        out[(name, str(extra))] = "not in BT.CPP"
    return out


def test_json_lists_bt_cpp_4_10_factory_builtins():
    nodes = btcpp_builtins()
    names = [n["name"] for n in nodes]
    assert len(names) == len(set(names)) == 42
    kinds = {k: sum(n["kind"] == k for n in nodes) for k in ("Action", "Condition", "Control")}
    kinds |= {k: sum(n["kind"] == k for n in nodes) for k in ("Decorator", "SubTree")}
    assert kinds == {"Action": 7, "Condition": 1, "Control": 17, "Decorator": 16, "SubTree": 1}
    assert {
        "Switch2",
        "Switch6",
        "ParallelAll",
        "TryCatch",
        "LoopString",
        "WaitValueUpdate",
    } <= set(names)


def test_palette_has_every_bt_cpp_builtin(palette):
    nodes = btcpp_builtins()
    missing = {n["name"] for n in nodes if n["name"] not in palette} - LOADER_NODES
    assert missing == EXPECTED_MISSING
    assert not LOADER_NODES & set(palette)


def test_palette_kinds_and_ports_match_bt_cpp(palette):
    differences: dict[tuple[str, str], str] = {}
    for n in btcpp_builtins():
        el = palette.get(n["name"])
        if el is None:
            continue
        assert el.tag == n["kind"], n["name"]
        differences |= port_differences(n, el)
    assert differences == KNOWN_PORT_DIFFERENCES
