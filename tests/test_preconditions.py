"""BT.CPP's scripting in trees: Script, ScriptCondition, Precondition, the pre- and
post-condition attributes, and SKIPPED as BT.CPP's controls and decorators treat it.

Each tree is BT.CPP v4 XML loaded by the real loader and ticked as a py_trees tree; the
expected results are BT.CPP's (tree_node.cpp executeTick, the controls' SKIPPED cases, and
tests/gtest_preconditions.cpp / gtest_skipping.cpp where a case comes from there).
"""

from __future__ import annotations

from pathlib import Path

import py_trees
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import was_skipped
from bt_probe.bt.loader import TreeError, load_tree
from bt_probe.errors import RunError

BB = py_trees.blackboard.Blackboard


@pytest.fixture(autouse=True)
def _clean_blackboard() -> None:
    BB.storage.clear()


def tree_of(tmp_path: Path, body: str, *, extra: str = "") -> py_trees.trees.BehaviourTree:
    path = tmp_path / "t.xml"
    path.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="Main">'
        f'<BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>'
    )
    tree = py_trees.trees.BehaviourTree(load_tree(path).root)
    tree.setup(clock=lambda: 0.0)
    return tree


def tick(tree: py_trees.trees.BehaviourTree) -> str:
    """One tick; BT.CPP's name for the root's result."""
    tree.tick()
    return "SKIPPED" if was_skipped(tree.root) else tree.root.status.name


def test_script_assigns_and_script_condition_reads(tmp_path: Path) -> None:
    tree = tree_of(
        tmp_path,
        "<Sequence><Script code=\"a := 3; b := a * 2 + 1; msg := 'n=' .. b\"/>"
        '<ScriptCondition code="b == 7 &amp;&amp; a &lt; b"/></Sequence>',
    )
    assert tick(tree) == "SUCCESS"
    # BT.CPP's arithmetic is in doubles, and `..` writes a double as std::to_string does
    assert (BB.get("a"), BB.get("b"), BB.get("msg")) == (3, 7.0, "n=7.000000")


def test_a_false_script_condition_fails(tmp_path: Path) -> None:
    tree = tree_of(
        tmp_path, '<Sequence><Script code="x := 1"/><ScriptCondition code="x > 1"/></Sequence>'
    )
    assert tick(tree) == "FAILURE"


def test_skip_if_skips_the_node_and_a_sequence_of_skips_is_skipped(tmp_path: Path) -> None:
    tree = tree_of(
        tmp_path,
        '<Sequence><Script code="go := false"/>'
        '<Sequence><AlwaysFailure _skipIf="!go"/><AlwaysFailure _skipIf="!go"/></Sequence>'
        "</Sequence>",
    )
    assert tick(tree) == "SUCCESS"  # the inner sequence is skipped; the outer one succeeds
    inner = tree.root.children[1]
    assert was_skipped(inner) and all(was_skipped(c) for c in inner.children)


def test_failure_if_and_success_if_replace_the_tick(tmp_path: Path) -> None:
    tree = tree_of(
        tmp_path,
        '<Sequence><Script code="n := 5"/><AlwaysFailure _successIf="n == 5"/>'
        '<AlwaysSuccess _failureIf="n &gt; 4"/></Sequence>',
    )
    assert tick(tree) == "FAILURE"


def test_a_skipped_child_is_passed_over_by_a_fallback(tmp_path: Path) -> None:
    """BT.CPP's Fallback moves past a SKIPPED child (py_trees would stop at its SUCCESS)."""
    tree = tree_of(
        tmp_path,
        '<Fallback><AlwaysSuccess _skipIf="true"/><AlwaysFailure/></Fallback>',
    )
    assert tick(tree) == "FAILURE"
    all_skipped = tree_of(tmp_path, '<Fallback><AlwaysSuccess _skipIf="true"/></Fallback>')
    assert tick(all_skipped) == "SKIPPED"


@pytest.mark.parametrize(
    ("decorator", "expected"),
    [("Inverter", "SKIPPED"), ("ForceSuccess", "SKIPPED"), ("ForceFailure", "SKIPPED"),
     ("KeepRunningUntilFailure", "RUNNING")],
)  # fmt: skip
def test_decorators_pass_a_skip_as_bt_cpp_does(
    tmp_path: Path, decorator: str, expected: str
) -> None:
    tree = tree_of(tmp_path, f'<{decorator}><AlwaysFailure _skipIf="true"/></{decorator}>')
    assert tick(tree) == expected


def test_on_success_on_failure_and_post_run_after_the_node(tmp_path: Path) -> None:
    tree = tree_of(
        tmp_path,
        '<Sequence><Script code="s := 0; f := 0; p := 0"/>'
        '<ForceSuccess><AlwaysFailure _onFailure="f += 1" _post="p += 1"/></ForceSuccess>'
        '<AlwaysSuccess _onSuccess="s += 10" _post="p += 1"/>'
        '<AlwaysSuccess _skipIf="true" _post="p += 100"/></Sequence>',
    )
    assert tick(tree) == "SUCCESS"
    assert (BB.get("s"), BB.get("f"), BB.get("p")) == (10, 1, 2)  # a skip runs no post


class Counter(py_trees.behaviour.Behaviour):
    """RUNNING for `n` ticks, then SUCCESS; counts its ticks and halts."""

    def __init__(self, name: str, n: int) -> None:
        super().__init__(name)
        self.n, self.ticks, self.halts = n, 0, 0

    def initialise(self) -> None:
        self.left = self.n

    def update(self) -> Status:
        self.ticks += 1
        self.left -= 1
        return Status.RUNNING if self.left > 0 else Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.halts += 1


def test_while_halts_a_running_node_when_it_turns_false(tmp_path: Path) -> None:
    """`_while` is checked every tick, also while the node runs (gtest_preconditions.cpp,
    WhileCallsOnHalt): false halts the node, runs `_onHalted`, and skips it."""
    tree = tree_of(
        tmp_path,
        '<Sequence><Script code="go := true; halted := 0"/>'
        '<Sleep msec="1000" _while="go" _onHalted="halted := halted + 1"/></Sequence>',
    )
    assert tick(tree) == "RUNNING"
    BB.set("go", False)
    assert tick(tree) == "SUCCESS"  # the Sleep is skipped: the Sequence goes on and ends
    assert BB.get("halted") == 1
    sleep = tree.root.children[1]
    assert sleep.status == Status.INVALID or was_skipped(sleep)


def test_pre_conditions_are_not_checked_while_the_node_runs(tmp_path: Path) -> None:
    tree = tree_of(tmp_path, '<Sleep msec="1000" _skipIf="stop"/>')
    BB.set("stop", False)
    assert tick(tree) == "RUNNING"
    BB.set("stop", True)
    assert tick(tree) == "RUNNING"  # _skipIf is only for a node that is not running


def test_precondition_decorator(tmp_path: Path) -> None:
    body = (
        '<Sequence><Script code="a := 1"/>'
        '<Precondition if="a == 1" else="FAILURE"><AlwaysSuccess/></Precondition>'
        '<Precondition if="a == 2" else="SKIPPED"><AlwaysFailure/></Precondition>'
        "</Sequence>"
    )
    assert tick(tree_of(tmp_path, body)) == "SUCCESS"
    failing = '<Precondition if="false"><AlwaysSuccess/></Precondition>'
    assert tick(tree_of(tmp_path, failing)) == "FAILURE"


def test_root_keys_and_subtree_scoping(tmp_path: Path) -> None:
    """A script inside a SubTree writes the SubTree's own keys, a remapped port writes the
    parent's, and `@key` always means the main tree's."""
    extra = (
        '<BehaviorTree ID="Inner"><Script code="local := 1; out := 2; @top := 3"/></BehaviorTree>'
    )
    tree = tree_of(tmp_path, '<SubTree ID="Inner" out="{result}"/>', extra=extra)
    assert tick(tree) == "SUCCESS"
    assert BB.get("result") == 2 and BB.get("top") == 3
    assert not BB.exists("local") and not BB.exists("out")


def test_enums_registered_by_name(tmp_path: Path) -> None:
    from bt_probe.bt.plugins import default_registry

    registry = default_registry()
    registry.register_enum("BLUE", 2)
    path = tmp_path / "e.xml"
    path.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="M">'
        '<Sequence><Script code="colour := BLUE"/><ScriptCondition code="colour == 2"/></Sequence>'
        "</BehaviorTree></root>"
    )
    tree = py_trees.trees.BehaviourTree(load_tree(path, registry).root)
    assert tick(tree) == "SUCCESS" and BB.get("colour") == 2


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('<Script code="a := (1 + "/>', "Script port 'code': column"),
        ('<AlwaysSuccess _skipIf="1 +* 2"/>', "_skipIf: column"),
        ('<SubTree ID="X" _post="x := "/>', "_post: column"),
    ],
)
def test_a_bad_script_is_a_load_error_with_line_and_column(
    tmp_path: Path, body: str, message: str
) -> None:
    path = tmp_path / "bad.xml"
    path.write_text(
        f'<root BTCPP_format="4" main_tree_to_execute="M">\n<BehaviorTree ID="M">\n{body}\n'
        '</BehaviorTree>\n<BehaviorTree ID="X"><AlwaysSuccess/></BehaviorTree></root>'
    )
    with pytest.raises(TreeError) as err:
        load_tree(path)
    text = str(err.value)
    assert text.startswith(f"{path}:3: ") and message in text, text


def test_a_script_error_at_run_time_names_the_node(tmp_path: Path) -> None:
    tree = tree_of(tmp_path, '<Script code="y = missing + 1"/>')
    with pytest.raises(RunError, match="Script 'Script'"):
        tree.tick()


def test_the_worked_example_counts_the_probing_steps_and_walks_as_probe_walk(
    tmp_path: Path,
) -> None:
    """docs/examples/counted_probe_walk.xml (docs/xml-trees.md): the scripts count, and the
    walk is probe_walk's, step for step."""
    import json

    from bt_probe.run.runner import run_walk

    example = Path(__file__).resolve().parents[1] / "docs" / "examples" / "counted_probe_walk.xml"
    counted = run_walk(str(example), "experiment-a", out=tmp_path / "counted")
    count = BB.get("probed_steps")
    plain = run_walk("probe_walk", "experiment-a", out=tmp_path / "plain")
    footholds = json.loads((tmp_path / "counted" / "record.json").read_text())["footholds"]
    held = [f for f in footholds if f["state"] == "tested" and f["probed_by"] in ("FL", "FR")]
    assert count == len(held) > 0
    a, b = counted.result, plain.result
    assert (a.outcome, a.steps, a.probes, a.sim_time_s) == (
        b.outcome, b.steps, b.probes, b.sim_time_s
    )  # fmt: skip


_SCRIPT_ALPHABET = "abxy@_019.'\" ;:=+-*/<>!&|^~?()e"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=st.text(alphabet=_SCRIPT_ALPHABET, max_size=120))
def test_any_condition_script_is_loaded_or_refused_with_a_tree_error(text: str) -> None:
    """Random and hostile text in a pre-condition: the loader refuses it with its own error
    (file:line: _skipIf: column N: ...) or loads it, and a loaded one ticks or stops the
    tree with a one-line RunError; nothing else escapes."""
    import tempfile
    from xml.sax.saxutils import quoteattr

    BB.storage.clear()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.xml"
        path.write_text(
            '<root BTCPP_format="4"><BehaviorTree ID="M">'
            f"<AlwaysSuccess _skipIf={quoteattr(text)}/></BehaviorTree></root>"
        )
        try:
            root = load_tree(path).root
        except TreeError as e:
            assert str(e).startswith(f"{path}:1: _skipIf: column ") and "\n" not in str(e)
            return
    tree = py_trees.trees.BehaviourTree(root)
    try:
        tree.tick()
    except RunError as e:
        assert "\n" not in str(e)


def test_views_show_a_skipped_node_idle_as_bt_cpp_does(tmp_path: Path) -> None:
    """ticks.json's letters, the drawn statuses and the .btlog/Groot2 transitions leave a
    skipped node IDLE (BT.CPP's executeTick keeps its status when a pre-condition skips it);
    a node skipped while running is halted to IDLE."""
    from bt_probe.bt.tick_statuses import (
        BtcppStatuses,
        TickedVisitor,
        displayed,
        parents,
        status_letters,
    )

    tree = tree_of(
        tmp_path,
        '<Sequence><Script name="set" code="go := true"/>'
        '<Sleep name="nap" msec="1000" _while="go"/>'
        '<Sequence name="inner" _skipIf="true"><AlwaysFailure name="never"/></Sequence>'
        "</Sequence>",
    )
    visitor = TickedVisitor()
    tree.visitors.append(visitor)
    nodes = list(tree.root.iterate())
    index = {n.name: i for i, n in enumerate(nodes)}
    parent = parents(nodes)
    logged = BtcppStatuses(parent, [bool(n.children) for n in nodes])
    rows, hits, changes = [], [], []
    for go in (True, False):
        BB.set("go", go)
        tree.tick()
        rows.append(status_letters(nodes))
        hits.append(visitor.row(nodes))
        changes.append({nodes[i].name: letter for i, letter in logged.step(rows[-1], hits[-1])})
    assert tree.root.status == Status.SUCCESS
    # tick 1: the Sleep runs; tick 2: its _while is false, so it is halted and skipped, and
    # the inner Sequence is skipped by its _skipIf: the outer Sequence succeeds.
    assert rows[0][index["nap"]] == "R" and rows[1][index["nap"]] == "-"
    assert rows[1][index["inner"]] == "-" and hits[1][index["inner"]] == "x"
    assert hits[1][index["never"]] == "."
    shown = displayed(rows, hits, parent)
    assert shown[1][index["nap"]] == "-" and shown[1][index["inner"]] == "-"
    assert changes[0]["nap"] == "R" and changes[1]["nap"] == "-"  # halted: RUNNING -> IDLE
    assert "inner" not in changes[0] and "inner" not in changes[1]  # never leaves IDLE
    assert changes[1]["Sequence"] == "S"


def test_a_skipped_child_keeps_the_delay_and_the_timeout_running(tmp_path: Path) -> None:
    """BT.CPP's Delay and Timeout keep their timer across a SKIPPED child (delay_node.cpp,
    timeout_node.cpp: only a result or a halt ends it): re-ticked by a Parallel, which halts no
    skipped child, the Delay ticks its child at once instead of delaying again, and the Timeout
    keeps its first deadline."""
    now = [0.0]
    path = tmp_path / "t.xml"
    path.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Main">'
        '<Parallel success_count="-1" failure_count="1">'
        '<Delay delay_msec="500"><AlwaysSuccess name="late" _skipIf="skip"/></Delay>'
        '<Timeout msec="1000"><Sleep name="nap" msec="5000" _skipIf="skip"/></Timeout>'
        '<Sleep name="wait" msec="10000"/>'
        "</Parallel></BehaviorTree></root>"
    )
    tree = py_trees.trees.BehaviourTree(load_tree(path).root)
    tree.setup(clock=lambda: now[0])
    delay, timeout = tree.root.children[:2]
    BB.set("skip", True)
    for t, expected in ((0.0, "RUNNING"), (0.6, "RUNNING"), (0.7, "RUNNING")):  # "wait" runs
        now[0] = t
        assert tick(tree) == expected
    assert was_skipped(delay) and was_skipped(timeout)
    BB.set("skip", False)
    now[0] = 0.8
    assert tick(tree) == "RUNNING"
    assert delay.status == Status.SUCCESS and not was_skipped(delay)  # no second delay
    assert timeout.status == Status.RUNNING  # "nap" runs now, under the timer set at 0.0
    now[0] = 1.65
    assert tick(tree) == "FAILURE"  # past the first deadline; one set again at 0.8 is 1.8 s
    assert timeout.status == Status.FAILURE
