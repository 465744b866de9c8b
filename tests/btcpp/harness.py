"""Load the case files of tests/btcpp/cases and run one case: load its XML, tick it, check it.

The case format (one file per BT.CPP gtest file, `cases/<gtest file stem>.toml`):

    source = "tests/gtest_sequence.cpp"       # the BT.CPP 4.10 file it transcribes

    [[case]]
    name = "Suite.Name"                       # TEST(Suite, Name); several: "Suite.Name#2"
    xml = '''<root BTCPP_format="4">...</root>'''
    blackboard = { a = 1 }                    # main-tree entries before the first tick
    enums = { RED = 0 }                       # scripting enums
    load_error = "..."                        # loading fails with this text (no ticks)
    skip = "..."                              # not runnable here, and why

    [[case.tick]]                             # one per tick, in order
    advance_ms = 0                            # the fake clock moves first
    write = { my_var = "42" }                 # main-tree entries written before the tick
    set = { cond = "FAILURE" }                # test nodes told another status
    status = "RUNNING"                        # the root's result (or error = "...")
    nodes = { cond = "IDLE" }                 # statuses after the tick, as BT.CPP shows them
    counts = { a1 = 1 }                       # test nodes' tick counts so far
    halts = { a1 = 0 }                        # test nodes' halts so far
    blackboard = { x = 3.0, y = "<absent>" }  # main-tree entries after the tick

    [[case.tick]]
    halt = true                               # instead of a tick: BT.CPP's tree.haltTree()
    counts = { a1 = 1 }                       # (nodes, counts, halts, blackboard: as above)

`write` and `halt` extend the shared format for what BT.CPP's tests do between ticks
(`bb->set(...)`, `tree.haltTree()`). `counts` and `halts` add up the test nodes of that name
(a SubTree used twice has two), as BT.CPP's RegisterTestTick counts per node type; `set`
tells all of them; `nodes` needs the name to be unique. Blackboard values are TOML scalars or
arrays (a Python list: BT.CPP's std::vector), or `{ deque = [1, 2] }` for a
`collections.deque` (BT.CPP's SharedQueue); numbers compare by value (BT.CPP's get<int> of a
double 42.0 is 42).

A file that breaks the format (an unknown key, an unknown status, a wrong type) is an error
(`CaseFormatError`), so a typo cannot make a case pass without checking anything.

Statuses "as BT.CPP shows them" (`BtcppView`):

- a node ticked shows what it returned;
- a control or decorator that finishes (SUCCESS or FAILURE) shows its children IDLE, as
  BT.CPP's resetChildren does (a few BT.CPP controls keep some: a SequenceWithMemory that
  fails keeps the children before the failed one, an IfThenElse of 2 whose condition fails
  keeps it; this view shows them IDLE);
- a decorator's child that finished shows IDLE after the decorator's tick, whatever the
  decorator returned (BT.CPP's DecoratorNode::executeTick);
- a halted node (RUNNING, now INVALID) shows IDLE;
- a node not ticked keeps what it showed (bt_probe's memory controls reset a child to INVALID
  when they move on, where BT.CPP keeps its result);
- a node skipped at a tick shows what it showed before (BT.CPP does not set SKIPPED on the
  node itself); "SKIPPED" is accepted there too.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.blackboard import Blackboard
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import was_skipped
from bt_probe.bt.loader import load_tree
from bt_probe.bt.tick_statuses import TickedVisitor

from . import nodes

CASES_DIR = Path(__file__).parent / "cases"
#: Where the BT.CPP 4.10.0 sources are mirrored (a bare git repository), when they are.
MIRROR = Path("/work/.mirror/BehaviorTree+BehaviorTree.CPP/repo")
COMMIT = "879522c75cce5e67f3dd7b5591bcb96eb3557a42"

#: BT.CPP 4.10.0's tests/*.cpp (git ls-tree at COMMIT): what `source` may name.
GTEST_FILES = frozenset(
    f"tests/{name}.cpp"
    for name in (
        "gtest_any",
        "gtest_async_action_node",
        "gtest_basic_types",
        "gtest_blackboard",
        "gtest_blackboard_thread_safety",
        "gtest_coroutines",
        "gtest_decorator",
        "gtest_enums",
        "gtest_exception_tracking",
        "gtest_factory",
        "gtest_fallback",
        "gtest_groot2_publisher",
        "gtest_groot2_publisher_integration",
        "gtest_groot2_publisher_thread_safety",
        "gtest_if_then_else",
        "gtest_interface",
        "gtest_json",
        "gtest_logger_zmq",
        "gtest_loggers",
        "gtest_loop",
        "gtest_match",
        "gtest_name_validation",
        "gtest_parallel",
        "gtest_plugin_issue953",
        "gtest_polymorphic_ports",
        "gtest_port_type_rules",
        "gtest_ports",
        "gtest_postconditions",
        "gtest_preconditions",
        "gtest_reactive",
        "gtest_reactive_backchaining",
        "gtest_sequence",
        "gtest_simple_string",
        "gtest_skipping",
        "gtest_substitution",
        "gtest_subtree",
        "gtest_switch",
        "gtest_tree",
        "gtest_try_catch",
        "gtest_updates",
        "gtest_wakeup",
        "gtest_while_do_else",
        "gtest_xml_null_subtree_id",
        "navigation_test",
        "script_parser_test",
    )
)

ROOT_STATUSES = frozenset({"SUCCESS", "FAILURE", "RUNNING", "SKIPPED"})
NODE_STATUSES = frozenset({"IDLE", "SUCCESS", "FAILURE", "RUNNING", "SKIPPED"})
SET_STATUSES = frozenset(nodes.SETTABLE)
ABSENT = "<absent>"

_FILE_KEYS = frozenset({"source", "case"})
_CASE_KEYS = frozenset({"name", "xml", "blackboard", "enums", "load_error", "skip", "tick"})
_TICK_KEYS = frozenset(
    {
        "advance_ms",
        "halt",
        "write",
        "set",
        "status",
        "error",
        "nodes",
        "counts",
        "halts",
        "blackboard",
    }
)


class CaseFormatError(ValueError):
    """A case file does not follow the format."""


@dataclass(frozen=True)
class Tick:
    advance_ms: float = 0.0
    halt: bool = False
    write: Mapping[str, Any] = field(default_factory=dict)
    set: Mapping[str, str] = field(default_factory=dict)
    status: str | None = None
    error: str | None = None
    nodes: Mapping[str, str] = field(default_factory=dict)
    counts: Mapping[str, int] = field(default_factory=dict)
    halts: Mapping[str, int] = field(default_factory=dict)
    blackboard: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    file: str  # the case file's stem
    name: str
    xml: str | None
    blackboard: Mapping[str, Any]
    enums: Mapping[str, int]
    load_error: str | None
    skip: str | None
    ticks: tuple[Tick, ...]

    @property
    def id(self) -> str:
        return f"{self.file}::{self.name}"


@dataclass(frozen=True)
class CaseFile:
    path: Path
    source: str
    cases: tuple[Case, ...]


# -- reading ---------------------------------------------------------------------------------


def _fail(where: str, message: str) -> CaseFormatError:
    return CaseFormatError(f"{where}: {message}")


def _keys(where: str, table: Any, allowed: frozenset[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _fail(where, f"expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown} (allowed: {sorted(allowed)})")
    return table


def _str(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(where, f"expected a non-empty string, got {value!r}")
    return value


def _value(where: str, value: Any) -> Any:
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list):
        return [_value(where, v) for v in value]
    if isinstance(value, dict) and set(value) == {"deque"} and isinstance(value["deque"], list):
        return deque(_value(where, v) for v in value["deque"])
    what = "a bool, number, string, array or { deque = [...] }"
    raise _fail(where, f"a blackboard value must be {what}: {value!r}")


def _entries(where: str, table: Any) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _fail(where, f"expected a table, got {table!r}")
    return {_str(where, k): _value(f"{where}.{k}", v) for k, v in table.items()}


def _statuses(where: str, table: Any, allowed: frozenset[str]) -> dict[str, str]:
    if not isinstance(table, dict) or not table:
        raise _fail(where, f"expected a non-empty table of statuses, got {table!r}")
    for name, status in table.items():
        if status not in allowed:
            raise _fail(f"{where}.{name}", f"{status!r} is not one of {sorted(allowed)}")
    return dict(table)


def _counts(where: str, table: Any) -> dict[str, int]:
    if not isinstance(table, dict) or not table:
        raise _fail(where, f"expected a non-empty table of counts, got {table!r}")
    for name, n in table.items():
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise _fail(f"{where}.{name}", f"expected a count (integer >= 0), got {n!r}")
    return dict(table)


def _tick(where: str, raw: Any) -> Tick:
    t = _keys(where, raw, _TICK_KEYS)
    halt = t.get("halt", False)
    if halt is not False and halt is not True:
        raise _fail(f"{where}.halt", f"expected true or false, got {halt!r}")
    if halt and ("status" in t or "error" in t):
        raise _fail(where, "a halt has no status or error")
    if not halt and ("status" in t) == ("error" in t):
        raise _fail(where, "a tick needs exactly one of status or error")
    status = t.get("status")
    if status is not None and status not in ROOT_STATUSES:
        raise _fail(f"{where}.status", f"{status!r} is not one of {sorted(ROOT_STATUSES)}")
    advance = t.get("advance_ms", 0)
    if isinstance(advance, bool) or not isinstance(advance, int | float) or advance < 0:
        raise _fail(f"{where}.advance_ms", f"expected a number >= 0, got {advance!r}")
    return Tick(
        advance_ms=float(advance),
        halt=halt,
        write=_entries(f"{where}.write", t["write"]) if "write" in t else {},
        set=_statuses(f"{where}.set", t["set"], SET_STATUSES) if "set" in t else {},
        status=status,
        error=_str(f"{where}.error", t["error"]) if "error" in t else None,
        nodes=_statuses(f"{where}.nodes", t["nodes"], NODE_STATUSES) if "nodes" in t else {},
        counts=_counts(f"{where}.counts", t["counts"]) if "counts" in t else {},
        halts=_counts(f"{where}.halts", t["halts"]) if "halts" in t else {},
        blackboard=_entries(f"{where}.blackboard", t["blackboard"]) if "blackboard" in t else {},
    )


def _case(stem: str, where: str, raw: Any) -> Case:
    c = _keys(where, raw, _CASE_KEYS)
    if "name" not in c:
        raise _fail(where, "a case needs a name")
    name = _str(f"{where}.name", c["name"])
    where = f"{where} ({name})"
    skip = _str(f"{where}.skip", c["skip"]) if "skip" in c else None
    load_error = _str(f"{where}.load_error", c["load_error"]) if "load_error" in c else None
    xml = _str(f"{where}.xml", c["xml"]) if "xml" in c else None
    if xml is None and skip is None:
        raise _fail(where, "a case needs xml (or a skip reason)")
    raw_ticks = c.get("tick", [])
    if not isinstance(raw_ticks, list):
        raise _fail(f"{where}.tick", "write ticks as [[case.tick]] tables")
    ticks = tuple(_tick(f"{where}.tick[{i}]", t) for i, t in enumerate(raw_ticks))
    if load_error is not None and ticks:
        raise _fail(where, "a case with load_error has no ticks")
    if load_error is None and skip is None and not ticks:
        raise _fail(where, "a case needs ticks, a load_error or a skip reason")
    enums = c.get("enums", {})
    if not isinstance(enums, dict) or not all(
        isinstance(v, int) and not isinstance(v, bool) for v in enums.values()
    ):
        raise _fail(f"{where}.enums", f"expected a table of integers, got {enums!r}")
    return Case(
        file=stem,
        name=name,
        xml=xml,
        blackboard=_entries(f"{where}.blackboard", c.get("blackboard", {})),
        enums=dict(enums),
        load_error=load_error,
        skip=skip,
        ticks=ticks,
    )


def read_case_file(path: Path) -> CaseFile:
    """A case file, checked against the format (CaseFormatError when it breaks it)."""
    return parse_case_text(path.read_text(), path)


def parse_case_text(text: str, path: Path = Path("cases.toml")) -> CaseFile:
    """Case-file text (named `path`), checked against the format."""
    where = path.name
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _fail(where, f"not TOML: {e}") from None
    top = _keys(where, raw, _FILE_KEYS)
    source = _str(f"{where}.source", top.get("source"))
    if source not in GTEST_FILES:
        raise _fail(f"{where}.source", f"{source!r} is not a BT.CPP 4.10 test file")
    raw_cases = top.get("case")
    if not isinstance(raw_cases, list) or not raw_cases:
        raise _fail(where, "no [[case]] tables")
    cases = tuple(_case(path.stem, f"{where} case {i}", c) for i, c in enumerate(raw_cases))
    names = [c.name for c in cases]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise _fail(where, f"case names used twice: {dupes}")
    return CaseFile(path, source, cases)


def case_files(directory: Path = CASES_DIR) -> list[CaseFile]:
    return [read_case_file(p) for p in sorted(directory.glob("*.toml"))]


# -- running ---------------------------------------------------------------------------------


class FakeClock:
    """The clock the case's tree runs on: seconds, moved only by `advance_ms`."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def advance(self, ms: float) -> None:
        self.now += ms / 1000.0


_LETTER = {
    Status.SUCCESS: "SUCCESS",
    Status.FAILURE: "FAILURE",
    Status.RUNNING: "RUNNING",
    Status.INVALID: "IDLE",
}


class BtcppView:
    """Every node's status as BT.CPP shows it after each tick (see the module docstring)."""

    def __init__(self, root: Behaviour) -> None:
        self.root = root
        self.shown: dict[int, str] = {id(b): "IDLE" for b in root.iterate()}
        self.skipped: set[int] = set()

    def step(self, ticked: set[int]) -> None:
        self.skipped = set()
        self._visit(self.root, ticked)

    def _visit(self, node: Behaviour, ticked: set[int]) -> None:
        for child in node.children:
            self._visit(child, ticked)
        key = id(node)
        if key not in ticked:
            if self.shown[key] == "RUNNING" and node.status != Status.RUNNING:
                self.shown[key] = "IDLE"  # halted
            return
        if was_skipped(node):
            self.skipped.add(key)
            return
        self.shown[key] = _LETTER[node.status]
        if node.status in (Status.SUCCESS, Status.FAILURE):
            for d in _descendants(node):
                self.shown[id(d)] = "IDLE"
        elif _kind(node) in ("Decorator", "SubTree"):
            # DecoratorNode::executeTick: a child that finished is reset at once
            for child in node.children:
                if self.shown[id(child)] in ("SUCCESS", "FAILURE"):
                    self.shown[id(child)] = "IDLE"

    def halt(self) -> None:
        """BT.CPP's haltTree: every node halted and IDLE."""
        self.skipped = set()
        for key in self.shown:
            self.shown[key] = "IDLE"

    def status(self, node: Behaviour) -> str:
        return self.shown[id(node)]

    def matches(self, node: Behaviour, expected: str) -> bool:
        shown = self.shown[id(node)]
        if expected == "SKIPPED":
            return id(node) in self.skipped and shown == "IDLE"
        return shown == expected


def _kind(node: Behaviour) -> str:
    meta = getattr(node, "bt_meta", None)
    return str(meta.kind) if meta is not None else ""


def _descendants(node: Behaviour) -> Iterator[Behaviour]:
    for child in node.children:
        yield child
        yield from _descendants(child)


def root_status(root: Behaviour) -> str:
    if was_skipped(root):
        return "SKIPPED"
    return _LETTER[root.status]


def same_value(expected: Any, actual: Any) -> bool:
    """BT.CPP's blackboard comparisons: numbers by value (an int entry equals 3.0, as
    get<double> converts), bools, strings and arrays exactly."""
    if isinstance(expected, list | deque):
        if type(expected) is deque and type(actual) is not deque:
            return False
        if not isinstance(actual, list | tuple | deque) or len(actual) != len(expected):
            return False
        return all(same_value(e, a) for e, a in zip(expected, actual, strict=True))
    if isinstance(expected, bool) or isinstance(actual, bool):
        return type(expected) is type(actual) and expected == actual
    if isinstance(expected, int | float):
        return isinstance(actual, int | float) and math.isclose(
            expected, actual, rel_tol=1e-12, abs_tol=1e-12
        )
    return type(expected) is type(actual) and expected == actual


def _main_entry(key: str) -> Any:
    return Blackboard.storage.get(Blackboard.absolute_name("/", key), ABSENT)


class _Run:
    """One case's tree, clock and BT.CPP view, ticked tick by tick."""

    def __init__(self, case: Case, root: Behaviour) -> None:
        self.case = case
        self.root = root
        self.clock = FakeClock()
        self.tree = py_trees.trees.BehaviourTree(root)
        self.ticked = TickedVisitor()
        self.tree.add_visitor(self.ticked)
        self.tree.setup(clock=self.clock)
        self.view = BtcppView(root)
        self.by_name: dict[str, list[Behaviour]] = {}
        for b in root.iterate():
            self.by_name.setdefault(b.name, []).append(b)

    def node(self, name: str, where: str) -> Behaviour:
        found = self.by_name.get(name, [])
        if len(found) != 1:
            what = "no node" if not found else f"{len(found)} nodes"
            raise CaseFormatError(f"{self.case.id} {where}: {what} named {name!r} in the tree")
        return found[0]

    def test_nodes(self, name: str, where: str) -> list[Any]:
        """The test nodes named `name` (several when a SubTree is instantiated more than
        once: they count together, as RegisterTestTick's counter per node type)."""
        found = self.by_name.get(name, [])
        if not found:
            raise CaseFormatError(f"{self.case.id} {where}: no node named {name!r} in the tree")
        if not all(hasattr(node, "tick_count") for node in found):
            raise CaseFormatError(f"{self.case.id} {where}: {name!r} is not a test node")
        return found

    def tick(self, i: int, t: Tick) -> list[str]:
        where = f"tick {i + 1}"
        self.clock.advance(t.advance_ms)
        for key, value in t.write.items():
            Blackboard.set(Blackboard.absolute_name("/", key), copy.deepcopy(value))
        for name, status in t.set.items():
            for node in self.test_nodes(name, f"{where} set"):
                node.set_expected(status)
        problems: list[str] = []
        if t.halt:
            self.root.stop(Status.INVALID)
            self.view.halt()
            return self.check(t)
        try:
            self.tree.tick()
        except Exception as e:
            if t.error is None:
                raise
            if t.error not in str(e):
                problems.append(f"raised {type(e).__name__}: {e}; expected {t.error!r}")
            return problems
        if t.error is not None:
            problems.append(
                f"expected an error containing {t.error!r}, got {root_status(self.root)}"
            )
            return problems
        self.view.step(self.ticked.ticked)
        got = root_status(self.root)
        if got != t.status:
            problems.append(f"root returned {got}, expected {t.status}")
        return problems + self.check(t)

    def check(self, t: Tick) -> list[str]:
        """What differs from `t`'s nodes, counts, halts and blackboard."""
        where = "after the tick"
        problems: list[str] = []
        for name, expected in t.nodes.items():
            node = self.node(name, f"{where} nodes")
            if not self.view.matches(node, expected):
                problems.append(f"{name} is {self.view.status(node)}, expected {expected}")
        for name, n in t.counts.items():
            got = sum(node.tick_count for node in self.test_nodes(name, f"{where} counts"))
            if got != n:
                problems.append(f"{name} ticked {got} times, expected {n}")
        for name, n in t.halts.items():
            got = sum(node.halt_count for node in self.test_nodes(name, f"{where} halts"))
            if got != n:
                problems.append(f"{name} halted {got} times, expected {n}")
        for key, expected in t.blackboard.items():
            actual = _main_entry(key)
            if expected == ABSENT or actual is ABSENT:
                ok = expected == actual
            else:
                ok = same_value(expected, actual)
            if not ok:
                problems.append(f"blackboard {key} = {actual!r}, expected {expected!r}")
        return problems


def run_case(case: Case, workdir: Path) -> None:
    """Load, tick and check `case`; AssertionError listing what differs from BT.CPP."""
    assert case.xml is not None
    Blackboard.clear()
    path = workdir / "tree.xml"
    path.write_text(case.xml)
    reg = nodes.registry(dict(case.enums))
    try:
        try:
            loaded = load_tree(path, registry=reg)
        except Exception as e:
            if case.load_error is None:
                raise
            messages = [str(e), *(str(o) for o in getattr(e, "others", []))]
            if not any(case.load_error in m for m in messages):
                raise AssertionError(
                    f"{case.id}: loading failed with {messages}, expected {case.load_error!r}"
                ) from e
            return
        if case.load_error is not None:
            raise AssertionError(f"{case.id}: loaded, expected an error {case.load_error!r}")
        for key, value in case.blackboard.items():
            Blackboard.set(Blackboard.absolute_name("/", key), copy.deepcopy(value))
        run = _Run(case, loaded.root)
        for i, t in enumerate(case.ticks):
            problems = run.tick(i, t)
            if problems:
                raise AssertionError(f"{case.id} tick {i + 1}: " + "; ".join(problems))
    finally:
        Blackboard.clear()
