"""The loader follows BehaviorTree.CPP 4.10's rules on names, ports and types.

Each rule names the BT.CPP source it follows (src/xml_parsing.cpp, src/basic_types.cpp,
include/behaviortree_cpp/blackboard.h at 4.10.0). Trees are written to tmp files and loaded
with the built-ins plus the small typed test nodes below.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any, ClassVar

import py_trees
import pytest
from py_trees.blackboard import Blackboard
from py_trees.common import Status

from bt_probe.bt.builtins import builtin_types
from bt_probe.bt.loader import LoadedTree, TreeError, load_tree, validate
from bt_probe.bt.ports import (
    AnyTypeAllowed,
    AnyValue,
    Port,
    PortedBehaviour,
    PortError,
    check_entry_write,
)
from bt_probe.bt.registry import Registry, from_behaviour_class
from bt_probe.errors import RunError


class IntNode(PortedBehaviour):
    """BT.CPP's NodeWithIntPorts: output = input * 2."""

    PORTS = (Port("input", type=int, default=0), Port("output", "output", type=int, default=None))

    def update(self) -> Status:
        self.set_port("output", self.port("input") * 2)
        return Status.SUCCESS


class StrNode(PortedBehaviour):
    PORTS = (Port("input", default=""), Port("output", "output", default=None))

    def update(self) -> Status:
        self.set_port("output", self.port("input"))
        return Status.SUCCESS


class FloatNode(PortedBehaviour):
    PORTS = (
        Port("input", type=float, default=0.0),
        Port("output", "output", type=float, default=None),
    )

    def update(self) -> Status:
        self.set_port("output", self.port("input"))
        return Status.SUCCESS


class AnyNode(PortedBehaviour):
    """Untyped ports (BT.CPP's InputPort<>() / OutputPort<>())."""

    PORTS = (
        Port("input", type=AnyTypeAllowed, default=""),
        Port("output", "output", type=AnyTypeAllowed, default=None),
    )

    def update(self) -> Status:
        self.set_port("output", 42)
        return Status.SUCCESS


class BtAnyNode(PortedBehaviour):
    """A BT::Any output: writes three types in turn."""

    PORTS = (Port("output", "output", type=AnyValue, default=None),)

    def update(self) -> Status:
        for value in (42, "hello", 3.14):
            self.set_port("output", value)
        return Status.SUCCESS


class WrongWriter(PortedBehaviour):
    """Writes a string into its int output: the run-time lock must refuse it."""

    PORTS = (Port("output", "output", type=int, default=None),)

    def update(self) -> Status:
        self.set_port("output", "not a number")
        return Status.SUCCESS


class DefaultRefs(PortedBehaviour):
    """Ports whose defaults are blackboard references (gtest_ports NodeWithDefaultStrings)."""

    PORTS = (
        Port("msgB", default="{msg}"),
        Port("msgC", default="{=}"),
        Port("msgD", default="plain"),
    )
    SEEN: ClassVar[list[tuple[Any, Any, Any]]] = []

    def update(self) -> Status:
        DefaultRefs.SEEN.append((self.port("msgB"), self.port("msgC"), self.port("msgD")))
        return Status.SUCCESS


TEST_NODES = (IntNode, StrNode, FloatNode, AnyNode, BtAnyNode, WrongWriter, DefaultRefs)


def registry() -> Registry:
    reg = Registry(builtin_types())
    for cls in TEST_NODES:
        reg.add(from_behaviour_class(cls, "Action", "tests"))
    return reg


@pytest.fixture(autouse=True)
def _clean_blackboard():
    Blackboard.clear()
    yield
    Blackboard.clear()


def write(tmp_path: Path, body: str, name: str = "tree.xml") -> Path:
    path = tmp_path / name
    path.write_text(body)
    return path


def load(tmp_path: Path, body: str) -> LoadedTree:
    return load_tree(write(tmp_path, body), registry=registry())


def load_error(tmp_path: Path, body: str) -> TreeError:
    with pytest.raises(TreeError) as info:
        load(tmp_path, body)
    return info.value


def tick(loaded: LoadedTree, n: int = 1) -> Status:
    tree = py_trees.trees.BehaviourTree(loaded.root)
    tree.setup(clock=lambda: 0.0)
    for _ in range(n):
        tree.tick()
    return loaded.root.status


def entry(key: str) -> Any:
    return Blackboard.storage.get("/" + key, "<absent>")


def tree(body: str, tid: str | None = "Main", extra: str = "") -> str:
    head = "<BehaviorTree>" if tid is None else f'<BehaviorTree ID="{tid}">'
    return f'<root BTCPP_format="4">\n{head}\n{body}\n</BehaviorTree>{extra}\n</root>\n'


# -- a lone <BehaviorTree> without ID (xml_parsing.cpp VerifyXML, loadDocImpl) -------------


def test_a_lone_tree_without_id_loads_as_behaviortree_0(tmp_path: Path) -> None:
    loaded = load(tmp_path, tree('<IntNode input="21" output="{x}"/>', tid=None))
    assert loaded.main_id == "BehaviorTree_0"
    assert tick(loaded) == Status.SUCCESS and entry("x") == 42


def test_a_tree_without_id_beside_another_element_is_refused(tmp_path: Path) -> None:
    body = tree("<AlwaysSuccess/>", tid=None, extra='<BehaviorTree ID="B"><AlwaysSuccess/>')
    body = body.replace("</root>", "</BehaviorTree></root>")
    err = load_error(tmp_path, body)
    assert err.line == 2 and "needs an ID" in err.message and "only element" in err.message


def test_an_included_lone_tree_without_id_is_a_subtree_by_its_generated_id(
    tmp_path: Path,
) -> None:
    write(tmp_path, tree('<IntNode input="1" output="{y}"/>', tid=None), "lib.xml")
    main = (
        '<root BTCPP_format="4" main_tree_to_execute="Main"><include path="lib.xml"/>'
        '<BehaviorTree ID="Main"><SubTree ID="BehaviorTree_0" y="{y}"/></BehaviorTree></root>'
    )
    loaded = load_tree(write(tmp_path, main), registry=registry())
    assert tick(loaded) == Status.SUCCESS and entry("y") == 2


# -- port defaults that are blackboard references (xml_parsing.cpp createNodeFromXML;
#    tree_node.cpp getRemappedKey; gtest_ports DefaultInputStrings) -----------------------


def test_port_defaults_written_as_references_read_the_blackboard(tmp_path: Path) -> None:
    DefaultRefs.SEEN.clear()
    loaded = load(tmp_path, tree("<DefaultRefs/>"))
    Blackboard.set("/msg", "ciao")
    Blackboard.set("/msgC", "hola")
    assert tick(loaded) == Status.SUCCESS
    assert DefaultRefs.SEEN == [("ciao", "hola", "plain")]


def test_reference_defaults_are_scoped_inside_a_subtree(tmp_path: Path) -> None:
    DefaultRefs.SEEN.clear()
    body = tree(
        "<Sequence><Script code=\"msg := 'outer'; msgC := 'outerC'\"/>"
        '<SubTree ID="Sub" msg="{msg}"/></Sequence>',
        extra='<BehaviorTree ID="Sub"><Sequence><Script code="msgC := \'innerC\'"/>'
        "<DefaultRefs/></Sequence></BehaviorTree>",
    )
    body = body.replace(
        '<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">'
    )
    loaded = load(tmp_path, body)
    assert tick(loaded) == Status.SUCCESS
    # msgB's default {msg} is remapped to the parent's msg; msgC's {=} stays the SubTree's own.
    assert DefaultRefs.SEEN == [("outer", "innerC", "plain")]


def test_a_port_written_as_same_name_reference_reads_its_own_name(tmp_path: Path) -> None:
    loaded = load(tmp_path, tree('<IntNode input="{=}" output="{=}"/>'))
    Blackboard.set("/input", 5)
    assert tick(loaded) == Status.SUCCESS and entry("output") == 10


def test_a_root_reference_reaches_the_main_trees_entry_from_any_subtree(tmp_path: Path) -> None:
    body = tree(
        '<Sequence><Script code="input := 3"/><SubTree ID="Outer"/></Sequence>',
        extra='<BehaviorTree ID="Outer"><SubTree ID="Inner"/></BehaviorTree>'
        '<BehaviorTree ID="Inner"><Sequence><Script code="input := 100"/>'
        '<IntNode input="{@input}" output="{@doubled}"/></Sequence></BehaviorTree>',
    ).replace('<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">')
    loaded = load(tmp_path, body)
    assert tick(loaded) == Status.SUCCESS
    # The inner Script's `input` is the SubTree's own; {@input} and {@doubled} are the root's.
    assert entry("input") == 3 and entry("doubled") == 6


@pytest.mark.parametrize("text", ["{@}", "{@1x}", "{@ a}", "{@@a}"])
def test_a_malformed_root_reference_is_a_load_error(tmp_path: Path, text: str) -> None:
    error = load_error(tmp_path, tree(f'<IntNode input="{text}"/>'))
    assert "malformed blackboard reference" in str(error)


# -- load-time type checks across nodes (xml_parsing.cpp createNodeFromXML, "The creation
#    of the tree failed because the port ... was initially created with type") ------------


def test_int_output_into_string_input_is_a_load_error_naming_both_nodes(tmp_path: Path) -> None:
    body = tree(
        '<Sequence>\n<IntNode input="42" output="{value}"/>\n'
        '<StrNode input="{value}" output="{r}"/>\n</Sequence>'
    )
    err = load_error(tmp_path, body)
    assert err.line == 5
    assert "StrNode port 'input' (std::string) uses entry {value}" in err.message
    assert "IntNode port 'output'" in err.message and ":4 declared int" in err.message


def test_int_output_into_double_input_is_a_load_error(tmp_path: Path) -> None:
    body = tree('<Sequence><IntNode output="{v}"/><FloatNode input="{v}"/></Sequence>')
    assert "declared int" in load_error(tmp_path, body).message


def test_a_string_entry_feeds_ports_of_any_type(tmp_path: Path) -> None:
    body = tree(
        '<Sequence><StrNode input="42" output="{value}"/><IntNode input="{value}" output="{i}"/>'
        '<FloatNode input="{value}" output="{d}"/></Sequence>'
    )
    loaded = load(tmp_path, body)
    assert tick(loaded) == Status.SUCCESS
    assert entry("i") == 84 and entry("d") == 42.0


def test_untyped_ports_meet_any_type(tmp_path: Path) -> None:
    for body in (
        '<Sequence><IntNode output="{v}"/><AnyNode input="{v}"/><IntNode input="{v}"/></Sequence>',
        '<Sequence><AnyNode output="{v}"/><IntNode input="{v}" output="{r}"/></Sequence>',
        '<Sequence><BtAnyNode output="{v}"/><IntNode input="{v}"/></Sequence>',
        '<Sequence><IntNode output="{v}"/><SetBlackboard value="{v}" output_key="w"/></Sequence>',
    ):
        load(tmp_path, tree(body))


def test_type_conflicts_reach_through_subtree_remapping(tmp_path: Path) -> None:
    body = (
        '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
        '<BehaviorTree ID="Main"><Sequence><IntNode output="{v}"/>'
        '<SubTree ID="Sub" text="{v}"/></Sequence></BehaviorTree>\n'
        '<BehaviorTree ID="Sub"><StrNode input="{text}"/></BehaviorTree>\n</root>\n'
    )
    err = load_error(tmp_path, body)
    assert err.line == 3 and "uses entry {text}" in err.message and ":2 declared int" in err.message


def test_validate_reports_a_type_conflict_once_per_node(tmp_path: Path) -> None:
    body = tree('<Sequence><IntNode output="{v}"/><StrNode input="{v}"/></Sequence>')
    errors = validate(write(tmp_path, body), registry=registry())
    assert len(errors) == 1 and "declared int" in errors[0].message


# -- the entry type lock at run time (blackboard.h Blackboard::set) -----------------------


def test_writing_another_type_into_a_typed_entry_fails_at_the_tick(tmp_path: Path) -> None:
    loaded = load(tmp_path, tree('<WrongWriter output="{n}"/>'))
    with pytest.raises(PortError) as info:
        tick(loaded)
    message = str(info.value)
    assert "entry 'n' has type int" in message and "'not a number' of type std::string" in message


def test_first_write_locks_an_untyped_entry(tmp_path: Path) -> None:
    Blackboard.set("/k", 7)
    assert check_entry_write("k", 8) == 8
    assert check_entry_write("k", "9") == 9  # a string is parsed to the entry's type
    assert check_entry_write("k", 3.0) == 3  # an exact number is cast
    with pytest.raises(PortError, match="entry 'k' has type int"):
        check_entry_write("k", 3.5)
    with pytest.raises(PortError, match="entry 'k' has type int"):
        check_entry_write("k", "hello")


def test_a_string_entry_is_untyped_and_bt_any_takes_everything() -> None:
    Blackboard.set("/s", "text")
    assert check_entry_write("s", 42) == 42  # BT.CPP: a string-created entry has no type
    assert check_entry_write("x", "a", AnyValue) == "a"
    assert check_entry_write("x", 1.5, float) == 1.5
    assert (
        check_entry_write("x", 2, float) == 2.0 and type(check_entry_write("x", 2, float)) is float
    )
    with pytest.raises(PortError, match="has type std::string"):
        check_entry_write("x", 5, str)


def test_a_bt_any_output_writes_values_of_several_types(tmp_path: Path) -> None:
    loaded = load(tmp_path, tree('<BtAnyNode output="{v}"/>'))
    assert tick(loaded) == Status.SUCCESS and entry("v") == 3.14


def test_an_untyped_output_locks_its_entry_at_its_first_write(tmp_path: Path) -> None:
    loaded = load(tmp_path, tree('<AnyNode output="{v}"/>'))
    assert tick(loaded) == Status.SUCCESS and entry("v") == 42
    Blackboard.set("/v", 1)
    assert tick(loaded) == Status.SUCCESS


@pytest.mark.parametrize(
    ("script", "why"),
    [
        ("n := 1|n := 'abc'", "which holds an integer"),
        ("n := 1|n := 2.5", "which holds an integer"),
        ("s := 'text'|s := 5", "which holds a string"),
        ("b := true|b := 'maybe'", "which holds a boolean"),
    ],
)
def test_a_script_cannot_change_the_type_of_an_entry(tmp_path: Path, script: str, why: str) -> None:
    """Two Script nodes: the second finds the entry the first wrote, typed, on the blackboard."""
    first, second = script.split("|")
    body = f'<Sequence><Script code="{first}"/><Script code="{second}"/></Sequence>'
    loaded = load(tmp_path, tree(body))
    with pytest.raises(RunError, match="can't assign") as info:
        tick(loaded)
    assert why in str(info.value) and "\n" not in str(info.value)


def test_a_script_converts_what_the_entry_type_allows(tmp_path: Path) -> None:
    first = "n := 1; f := 1.5; s := 'a'; m := 4"
    second = "n := '7'; f := 2; s := 'b'; m = 6.0"
    body = f'<Sequence><Script code="{first}"/><Script code="{second}"/></Sequence>'
    loaded = load(tmp_path, tree(body))
    assert tick(loaded) == Status.SUCCESS
    assert (entry("n"), entry("f"), entry("s"), entry("m")) == (7, 2.0, "b", 6)
    assert type(entry("f")) is float and type(entry("m")) is int


def test_a_script_parses_text_for_an_empty_entry_a_typed_port_declares(tmp_path: Path) -> None:
    loaded = load(
        tmp_path, tree('<Sequence><Script code="k := \'21\'"/><IntNode input="{k}"/></Sequence>')
    )
    assert tick(loaded) == Status.SUCCESS and entry("k") == 21


def test_a_script_refuses_text_an_empty_typed_entry_cannot_parse(tmp_path: Path) -> None:
    body = '<Sequence><Script code="k := \'many\'"/><IntNode input="{k}"/></Sequence>'
    loaded = load(tmp_path, tree(body))
    with pytest.raises(RunError, match=r"cannot assign to 'k'.*type int"):
        tick(loaded)


# -- names BT.CPP refuses (xml_parsing.cpp validateModelName, VerifyXML; basic_types.cpp
#    findForbiddenChar, IsAllowedPortName) ---------------------------------------------------


@pytest.mark.parametrize(
    ("tid", "why"),
    [
        ("Root", "is reserved"),
        ("root", "is reserved"),
        ("Main Tree", "contains a space"),
        ("Main.Tree", "contains '.'"),
        ("a/b", "contains '/'"),
        ("a:b", "contains ':'"),
        ("a*b", "contains '*'"),
    ],
)
def test_tree_ids_bt_cpp_refuses(tmp_path: Path, tid: str, why: str) -> None:
    err = load_error(tmp_path, tree("<AlwaysSuccess/>", tid=tid))
    assert err.line == 2 and why in err.message
    assert "holds no space" in err.message  # says what is allowed


@pytest.mark.parametrize("tid", ["My_Main_Tree", "kebab-case", "检查门", "Türöffner"])
def test_tree_ids_bt_cpp_allows(tmp_path: Path, tid: str) -> None:
    load(tmp_path, tree("<AlwaysSuccess/>", tid=tid))


def test_a_tree_id_may_not_be_a_registered_node_name(tmp_path: Path) -> None:
    body = tree(
        '<Sequence><IntNode/><SubTree ID="IntNode"/></Sequence>',
        extra='<BehaviorTree ID="IntNode"><AlwaysSuccess/></BehaviorTree>',
    )
    body = body.replace(
        '<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">'
    )
    errors = validate(write(tmp_path, body), registry=registry())
    messages = [e.message for e in errors]
    assert any(
        "BehaviorTree ID 'IntNode' is the name of a registered node type" in m for m in messages
    )
    assert any("SubTree ID 'IntNode' is the name of a registered node type" in m for m in messages)


def test_a_subtree_id_with_a_space_is_refused(tmp_path: Path) -> None:
    body = tree('<SubTree ID="Sub Tree"/>')
    assert "SubTree ID 'Sub Tree' contains a space" in load_error(tmp_path, body).message


@pytest.mark.parametrize(
    ("port", "why"),
    [("input value", "contains a space"), ("ID", "reserved"), ("1port", "digit")],
)
def test_subtree_model_port_names_bt_cpp_refuses(tmp_path: Path, port: str, why: str) -> None:
    body = tree(
        '<SubTree ID="Sub" x="{x}"/>',
        extra='<BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree>'
        f'<TreeNodesModel><SubTree ID="Sub"><input_port name="{port}"/></SubTree>'
        "</TreeNodesModel>",
    )
    body = body.replace(
        '<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">'
    )
    err = load_error(tmp_path, body)
    assert why in err.message and "a port name starts with a letter" in err.message


def test_port_declarations_refuse_reserved_and_forbidden_names() -> None:
    for name in ("name", "ID", "_skipIf", "_private", "1port", "port name", "port.name"):
        with pytest.raises(PortError):
            Port(name)
    Port("input")
    Port("Port_With_Underscore")


def test_two_subtrees_with_the_same_name_in_one_tree_are_refused(tmp_path: Path) -> None:
    body = tree(
        '<Sequence>\n<SubTree ID="Task" name="my_task"/>\n<SubTree ID="Task" name="my_task"/>\n'
        "</Sequence>",
        extra='<BehaviorTree ID="Task"><AlwaysSuccess/></BehaviorTree>',
    )
    body = body.replace(
        '<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">'
    )
    err = load_error(tmp_path, body)
    assert err.line == 5 and "Duplicate SubTree path 'my_task'" in err.message
    assert "line 4" in err.message and "unique name" in err.message


def test_subtrees_without_names_or_with_distinct_names_are_fine(tmp_path: Path) -> None:
    for names in (("", ""), (' name="w1"', ' name="w2"')):
        body = tree(
            f'<Sequence><SubTree ID="W"{names[0]}/><SubTree ID="W"{names[1]}/></Sequence>',
            extra='<BehaviorTree ID="W"><AlwaysSuccess/></BehaviorTree>',
        )
        body = body.replace(
            '<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">'
        )
        assert tick(load(tmp_path, body)) == Status.SUCCESS


def test_the_same_name_in_different_subtree_instances_is_fine(tmp_path: Path) -> None:
    body = (
        '<root BTCPP_format="4" main_tree_to_execute="Main">'
        '<BehaviorTree ID="Main"><Sequence><SubTree ID="Mid" name="a"/><SubTree ID="Mid" name="b"/>'
        "</Sequence></BehaviorTree>"
        '<BehaviorTree ID="Mid"><SubTree ID="Leaf" name="x"/></BehaviorTree>'
        '<BehaviorTree ID="Leaf"><AlwaysSuccess/></BehaviorTree></root>'
    )
    assert tick(load(tmp_path, body)) == Status.SUCCESS


# -- SubTree remapping of keys nothing inside uses (BT.CPP allows it) ---------------------


def test_a_subtree_may_remap_a_key_no_port_inside_uses(tmp_path: Path) -> None:
    body = (
        '<root BTCPP_format="4" main_tree_to_execute="Main">'
        '<BehaviorTree ID="Main"><SubTree ID="Sub" unused="{x}" also_unused="literal"/>'
        '</BehaviorTree><BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree></root>'
    )
    assert tick(load(tmp_path, body)) == Status.SUCCESS


# -- deliberate strictness kept: raw < in an attribute says how to write it ---------------


def test_raw_less_than_in_an_attribute_says_to_write_lt(tmp_path: Path) -> None:
    body = tree('<ScriptCondition code="1 < 2"/>')
    err = load_error(tmp_path, body)
    assert "XML syntax error" in err.message


# -- the transcribed gtest cases that need tests/btcpp/port_nodes.py ----------------------

_TESTS = Path(__file__).parent
sys.path.insert(0, str(_TESTS))  # as pytest's rootdir conftest does for `btcpp`
from btcpp import harness, port_nodes  # noqa: E402

_MINE = (
    "gtest_subtree",
    "gtest_ports",
    "gtest_port_type_rules",
    "gtest_blackboard",
    "gtest_name_validation",
    "gtest_factory",
    "gtest_enums",
    "gtest_xml_null_subtree_id",
    "gtest_substitution",
)
_NEEDING = [
    case
    for f in harness.case_files()
    if f.path.stem in _MINE
    for case in f.cases
    if case.skip is not None and case.skip.startswith(port_nodes.NEEDS)
]


@pytest.mark.parametrize("case", _NEEDING, ids=[c.id for c in _NEEDING])
def test_gtest_case_with_port_nodes(
    case: harness.Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Run the case with port_nodes registered, as the harness will once it registers them."""
    plain = harness.nodes.registry

    def with_port_nodes(enums: dict[str, int] | None = None) -> Registry:
        reg = plain(enums)
        for node_type in port_nodes.node_types():
            reg.add(node_type)
        return reg

    monkeypatch.setattr(harness.nodes, "registry", with_port_nodes)
    port_nodes.CONSOLE.clear()
    harness.run_case(dataclasses.replace(case, skip=None), tmp_path)
