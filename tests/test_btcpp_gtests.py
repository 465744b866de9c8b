"""BT.CPP 4.10's own gtest suite, transcribed as data (tests/btcpp/cases/*.toml) and run on
bt_probe: one pytest case per `[[case]]`, with id `<file stem>::<case name>`.

A case with `skip` is reported as skipped with its reason. The format and the harness are
described in tests/btcpp/harness.py; the test nodes in tests/btcpp/nodes.py.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from btcpp import harness

FILES = harness.case_files()
#: TEST(Suite, Name), TEST_F(...), TEST_P(...) in a gtest source, over several lines too.
_TEST = re.compile(r"^\s*TEST(?:_F|_P)?\(\s*(\w+)\s*,\s*(\w+)\s*\)", re.MULTILINE)
CASES = [case for f in FILES for case in f.cases]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_gtest_case(case: harness.Case, tmp_path: Path) -> None:
    if case.skip is not None:
        pytest.skip(case.skip)
    harness.run_case(case, tmp_path)


def test_case_files_name_btcpp_sources(capsys: pytest.CaptureFixture[str]) -> None:
    """Every case file names a BT.CPP 4.10 test file (checked in the mirror when it is here)
    that holds every TEST it names; prints the totals."""
    assert FILES, f"no case files in {harness.CASES_DIR}"
    mirror = harness.MIRROR.exists()
    if mirror:
        listed = subprocess.run(
            ["git", "-C", str(harness.MIRROR), "ls-tree", "--name-only", harness.COMMIT, "tests/"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        assert {p for p in listed if p.endswith(".cpp")} == harness.GTEST_FILES
    for f in FILES:
        assert f.source in harness.GTEST_FILES
        if not mirror:
            continue
        text = subprocess.run(
            ["git", "-C", str(harness.MIRROR), "show", f"{harness.COMMIT}:{f.source}"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        declared = {f"{a}.{b}" for a, b in _TEST.findall(text)}
        for case in f.cases:
            name = case.name.split("#")[0]
            assert name in declared, f"{case.id}: no TEST/TEST_F/TEST_P {name} in {f.source}"
    skipped = sum(c.skip is not None for c in CASES)
    with capsys.disabled():
        print(f"\nBT.CPP gtest cases: {len(CASES)} in {len(FILES)} files, {skipped} skipped")
        for f in FILES:
            n_skip = sum(c.skip is not None for c in f.cases)
            print(f"  {f.path.stem}: {len(f.cases)} cases, {n_skip} skipped ({f.source})")
    assert len(CASES) == len({c.id for c in CASES})


def test_format_errors_are_loud(tmp_path: Path) -> None:
    """A typo in a case file is an error, never a case that checks nothing."""
    good = """source = "tests/gtest_sequence.cpp"
[[case]]
name = "A.B"
xml = "<root/>"
[[case.tick]]
status = "SUCCESS"
"""
    path = tmp_path / "x.toml"
    path.write_text(good)
    harness.read_case_file(path)
    for bad in (
        good.replace('status = "SUCCESS"', 'stauts = "SUCCESS"'),
        good.replace('"SUCCESS"', '"SUCCES"'),
        good.replace('status = "SUCCESS"', 'status = "SUCCESS"\nnodes = { a = "DONE" }'),
        good.replace('name = "A.B"', 'name = "A.B"\nskipp = "x"'),
        good.replace("tests/gtest_sequence.cpp", "tests/gtest_nothing.cpp"),
        good.replace("[[case.tick]]\n", "").replace('status = "SUCCESS"\n', ""),
        good.replace('status = "SUCCESS"', 'status = "SUCCESS"\ncounts = { a = -1 }'),
        good + '[[case]]\nname = "A.B"\nskip = "twice"\n',
    ):
        path.write_text(bad)
        with pytest.raises(harness.CaseFormatError):
            harness.read_case_file(path)


#: What BT.CPP's sources (not its gtests) say of a skipped child, SetBlackboard's type lock
#: and SubTree literals read by scripts (xml_parsing.cpp stores "42" as an int), as cases.
OFF_SUITE = """source = "tests/gtest_skipping.cpp"

[[case]]
name = "IfThenElse.SkippedBranch"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <IfThenElse><AlwaysSuccess/><AlwaysSuccess _skipIf="true"/></IfThenElse>
</BehaviorTree></root>'''
[[case.tick]]
status = "SKIPPED"

[[case]]
name = "IfThenElse.SkippedCondition"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <IfThenElse><AlwaysSuccess _skipIf="true"/><AlwaysSuccess/></IfThenElse>
</BehaviorTree></root>'''
[[case.tick]]
error = "its condition (first child) was skipped"

[[case]]
name = "WhileDoElse.SkippedBranch"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <WhileDoElse><AlwaysFailure/><AlwaysSuccess/><AlwaysSuccess _skipIf="true"/></WhileDoElse>
</BehaviorTree></root>'''
[[case.tick]]
status = "SKIPPED"

[[case]]
name = "WhileDoElse.SkippedCondition"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <WhileDoElse><AlwaysSuccess _skipIf="true"/><AlwaysSuccess/></WhileDoElse>
</BehaviorTree></root>'''
[[case.tick]]
error = "its condition (first child) was skipped"

[[case]]
name = "RunOnce.SkippedChildHasNotRun"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <RunOnce><TestAction name="A" _skipIf="s"/></RunOnce>
</BehaviorTree></root>'''
blackboard = { s = true }
[[case.tick]]
status = "SKIPPED"
counts = { A = 0 }
[[case.tick]]
write = { s = false }
status = "SUCCESS"
counts = { A = 1 }
[[case.tick]]
status = "SKIPPED"
counts = { A = 1 }

[[case]]
name = "Precondition.SkippedChildIsStillLetRun"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <Precondition if="go" else="FAILURE"><TestAction name="A" _skipIf="s"/></Precondition>
</BehaviorTree></root>'''
blackboard = { go = true, s = true }
[[case.tick]]
status = "SKIPPED"
[[case.tick]]
write = { go = false, s = false }
status = "SUCCESS"
counts = { A = 1 }

[[case]]
name = "SetBlackboard.KeepsTheEntryType"
xml = '''<root BTCPP_format="4"><BehaviorTree ID="Main">
  <Sequence>
    <SetBlackboard value="{half}" output_key="n"/>
    <SetBlackboard value="{s}" output_key="n"/>
  </Sequence>
</BehaviorTree></root>'''
blackboard = { n = 3, half = 4.0, s = "Hello!" }
[[case.tick]]
error = "blackboard entry 'n' has type int"

[[case]]
name = "SubTree.LiteralsReachScriptsAsNumbers"
xml = '''<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <SubTree ID="Sub" i="42" d="3.14" big="9223372036854775808" s="1;2" e="1e3"/>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence>
      <ScriptCondition code="i + 1 == 43 &amp;&amp; d &gt; 3.0 &amp;&amp; e == 1000"/>
      <Script code="@r := s .. '/' .. big"/>
    </Sequence>
  </BehaviorTree>
</root>'''
[[case.tick]]
status = "SUCCESS"
blackboard = { r = "1;2/9223372036854775808.000000" }
"""


@pytest.mark.parametrize("name", [c.name for c in harness.parse_case_text(OFF_SUITE).cases])
def test_as_btcpp_sources_say(name: str, tmp_path: Path) -> None:
    """How BT.CPP's IfThenElse, WhileDoElse (if_then_else_node.cpp, while_do_else_node.cpp),
    RunOnce (run_once_node.h) and Precondition (script_precondition.h) take a SKIPPED child,
    how SetBlackboard keeps an entry's type (set_blackboard_node.h, Blackboard::set), and how
    a SubTree's literal reads in a script: what no gtest of these files checks."""
    (case,) = [c for c in harness.parse_case_text(OFF_SUITE).cases if c.name == name]
    harness.run_case(case, tmp_path)


def test_scripts_may_assign_declared_entries() -> None:
    """`=` needs an existing entry; BT.CPP creates (empty) every entry a port of the tree
    declares, so the loader may hand the script environment those keys (`declared`)."""
    from py_trees.blackboard import Blackboard

    from bt_probe.bt.script import ScriptError, parse_script
    from bt_probe.bt.script_env import BlackboardEnvironment, literal_value

    Blackboard.clear()
    try:
        with pytest.raises(ScriptError, match="use := to create it"):
            parse_script("p = 'hello'").evaluate(BlackboardEnvironment())
        declared: set[str] = set()
        env = BlackboardEnvironment(declared=declared)
        declared.add("p")  # filled after the environment was made, as the loader goes
        parse_script("p = 'hello'").evaluate(env)
        assert Blackboard.storage["/p"] == "hello"
        with pytest.raises(ScriptError):
            parse_script("q += 1").evaluate(BlackboardEnvironment(declared={"q"}))
    finally:
        Blackboard.clear()
    assert [literal_value(t) for t in ("42", "-7", "3.14", "1e3", "inf", "1;2", "", " 4")] == [
        42,
        -7,
        3.14,
        1000.0,
        float("inf"),
        "1;2",
        "",
        " 4",
    ]
