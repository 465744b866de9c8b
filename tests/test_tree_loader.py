"""BehaviorTree.CPP v4 XML -> py_trees: shipped trees, a Groot2-style file, SubTree scoping,
the registry, and a corpus of malformed and hostile files that must each give exit 2 and one
`file:line: message` line per problem, never a traceback."""

from __future__ import annotations

import builtins
import io
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status

from bt_probe.bt import loader as tree_loader
from bt_probe.bt import plugins as registry_default
from bt_probe.bt import xml_reader as xml_safe
from bt_probe.bt.loader import SubTreeNode, TreeError, load_tree, validate
from bt_probe.bt.ports import PortedBehaviour
from bt_probe.bt.registry import NodeMeta
from bt_probe.cli import main as cli
from bt_probe.files.resources import data_dir

DATA = Path(__file__).parent / "data" / "trees"
BAD = DATA / "bad"
SHIPPED = sorted(data_dir("trees").glob("*.xml"))
GOOD = sorted(DATA.glob("*.xml"))
CORPUS = sorted(BAD.glob("*.xml"))
EXPECT = re.compile(r'expect (?:(?P<file>\S+) )?line (?P<line>\d+) "(?P<text>(?:[^"\\]|\\.)*)"')
LINE = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<message>\S.*)$")


def meta_nodes(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """The behaviours the loader built from XML elements, depth first, parents first."""
    out = [root] if getattr(root, "bt_meta", None) is not None else []
    for child in root.children:
        out += meta_nodes(child)
    return out


def by_name(root: py_trees.behaviour.Behaviour, name: str) -> py_trees.behaviour.Behaviour:
    found = [n for n in meta_nodes(root) if n.name == name]
    assert len(found) == 1, [n.name for n in meta_nodes(root)]
    return found[0]


def expectation(path: Path) -> tuple[str, int, str]:
    """(file, line, text) from the corpus file's first-line comment."""
    first = path.read_bytes().split(b"\n", 1)[0].decode()
    m = EXPECT.search(first)
    assert m, f'{path.name}: first line must say `expect line N "text"`'
    file = os.path.normpath(str(path.parent / m["file"])) if m["file"] else str(path)
    return file, int(m["line"]), m["text"].replace('\\"', '"')


# -- shipped trees -----------------------------------------------------------------------


def _expected_from_xml(path: Path) -> list[tuple[str, str, dict[str, str]]]:
    """(type, name, attributes) in depth-first order, SubTrees inlined: what the XML says.

    Read with the stdlib ElementTree (these are our own trusted files), independently of the
    loader.
    """
    doc = ET.parse(path).getroot()
    trees = {t.get("ID"): t for t in doc.iter("BehaviorTree")}
    main = doc.get("main_tree_to_execute") or next(iter(trees))
    out: list[tuple[str, str, dict[str, str]]] = []

    def walk(el: ET.Element) -> None:
        attrs = {k: v for k, v in el.attrib.items() if k not in ("name", "ID")}
        if el.tag == "SubTree":
            out.append(("SubTree", el.get("name") or el.get("ID"), attrs))
            walk(trees[el.get("ID")][0])
            return
        out.append((el.tag, el.get("name") or el.tag, attrs))
        for child in el:
            walk(child)

    walk(trees[main][0])
    return out


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_tree_builds_what_the_xml_says(path: Path) -> None:
    loaded = load_tree(path.stem)  # by shipped name
    assert loaded.files == [path]
    assert loaded.main_id in loaded.trees
    built = [(n.bt_meta.type, n.name, n.bt_local_ports) for n in meta_nodes(loaded.root)]
    assert built == _expected_from_xml(path)
    for node in meta_nodes(loaded.root):
        meta = node.bt_meta
        assert isinstance(meta, NodeMeta)
        assert meta.file == str(path) and meta.line > 0
        if meta.kind == "SubTree":
            assert isinstance(node, SubTreeNode) and meta.subtree[-1] == node.subtree_id
        else:
            assert type(node).__name__ == meta.type  # built-ins and walk behaviours alike
        if meta.kind == "Control":
            assert isinstance(node, py_trees.composites.Composite)
        if meta.kind == "Decorator":
            assert isinstance(node, py_trees.decorators.Decorator)
        if meta.kind in ("Action", "Condition"):
            assert node.children == []


def test_plain_walk_structure() -> None:
    root = load_tree("plain_walk").root

    def shape(n):
        kids = [shape(c) for c in n.children if getattr(c, "bt_meta", None)]
        return (n.bt_meta.type, n.name, dict(n.bt_meta.ports), kids)

    leg = {"leg": "{swing_leg}"}
    assert shape(root) == (
        "Fallback",
        "walk",
        {},
        [
            (
                "KeepRunningUntilFailure",
                "until goal or stop",
                {},
                [
                    (
                        "Sequence",
                        "step",
                        {},
                        [
                            (
                                "Inverter",
                                "not at goal",
                                {},
                                [("GoalReached", "GoalReached", {}, [])],
                            ),
                            ("NextSwingLeg", "NextSwingLeg", leg, []),
                            ("NonProbeStep", "NonProbeStep", leg, []),
                        ],
                    )
                ],
            ),
            ("GoalReached", "crossed?", {}, []),
        ],
    )


@pytest.mark.parametrize(
    ("name", "spots"),
    [("probe_walk", {"spots": "region"}), ("paper_walk", {}), ("probe_all_legs", {})],
)
def test_shipped_subtrees_remap_leg_to_swing_leg(name: str, spots: dict) -> None:
    loaded = load_tree(name)
    ported = [n for n in meta_nodes(loaded.root) if isinstance(n, PortedBehaviour)]
    assert {type(n).__name__ for n in ported} >= {"ProbeStep", "CollapseFallback", "IsProbeLeg"}
    for node in ported:
        if "leg" in node.ports.bindings:
            assert node.ports.keys()["leg"] == "swing_leg", node.name
    probe = by_name(loaded.root, "probe primary")
    assert probe.bt_meta.subtree == ("LegStep", "ProbeWithFallback")
    assert probe.bt_meta.ports == {"leg": "{swing_leg}", "foothold": "primary", **spots}
    assert probe.bt_local_ports == {"leg": "{leg}", "foothold": "primary", **spots}
    assert probe.port("spots") == spots.get("spots", "point")  # the paper's by default
    assert probe.ports.bindings["foothold"].literal == "primary"
    clusters = [n for n in meta_nodes(loaded.root) if n.bt_meta.kind == "SubTree"]
    assert [n.subtree_id for n in clusters] == ["LegStep", "ProbeWithFallback"]


# -- Groot2-style files, SubTree scoping --------------------------------------------------


def test_groot2_style_file_loads_and_remaps_keys() -> None:
    loaded = load_tree(DATA / "groot2_style.xml")
    assert loaded.main_id == "Walk"
    assert [p.name for p in loaded.files] == ["groot2_style.xml", "groot2_lib.xml"]
    assert set(loaded.trees) == {"Walk", "LegStep", "Settle", "Probe"}
    root = loaded.root

    # {key} remapping: LegStep's {leg} and, two levels down, Probe's {leg} are {next_leg}
    assert by_name(root, "NextSwingLeg").ports.keys() == {"leg": "next_leg"}
    assert by_name(root, "IsProbeLeg").ports.keys() == {"leg": "next_leg"}
    probe = by_name(root, "probe")
    assert probe.ports.keys() == {"leg": "next_leg"}
    assert probe.ports.bindings["foothold"].literal == "primary"  # a literal SubTree port
    assert probe.bt_meta.subtree == ("LegStep", "Probe")
    assert probe.bt_meta.file.endswith("groot2_lib.xml") and probe.bt_meta.line == 7
    for name in ("CollapseFallback", "probe alternative", "StopOnSecondCollapse"):
        assert by_name(root, name).ports.keys() == {"leg": "next_leg"}

    # a key the SubTree does not remap is private to the instance
    scratch = by_name(root, "scratch").ports.keys()["leg"]
    assert scratch.startswith("_s") and scratch.endswith("_LegStep__scratch")

    # _autoremap: same names in the parent, except keys starting with "_"
    assert by_name(root, "again").ports.keys() == {"leg": "next_leg"}
    hidden = by_name(root, "private").ports.keys()["leg"]
    assert hidden != "_hidden" and hidden.endswith("_Settle___hidden")

    subtrees = {n.name: n for n in meta_nodes(root) if isinstance(n, SubTreeNode)}
    assert set(subtrees) == {"LegStep", "Probe", "settle"}
    assert subtrees["settle"].autoremap and subtrees["settle"].bt_meta.ports == {}
    assert subtrees["LegStep"].bt_meta.ports == {"leg": "{next_leg}"}
    assert subtrees["Probe"].bt_meta.ports == {"leg": "{next_leg}", "foothold": "primary"}
    assert all(
        n.bt_meta.kind == "SubTree" and n.bt_meta.type == "SubTree" for n in subtrees.values()
    )


def test_two_instances_literals_defaults_and_private_keys() -> None:
    loaded = load_tree(DATA / "subtree_literals.xml")
    assert loaded.main_id == "Main"  # the one tree no SubTree uses
    front, back = (n for n in meta_nodes(loaded.root) if isinstance(n, SubTreeNode))
    assert front.bt_local_ports == {"leg": "{=}", "foothold": "alternative"}
    assert front.bt_meta.ports == {"leg": "{leg}", "foothold": "alternative"}
    probes = [n for n in meta_nodes(loaded.root) if n.bt_meta.type == "ProbeStep"]
    assert probes[0].ports.keys() == {"leg": "leg"}  # leg="{=}"
    assert probes[0].ports.bindings["foothold"].literal == "alternative"
    assert probes[1].ports.keys() == {"leg": "rear_leg"}
    assert probes[1].ports.bindings["foothold"].literal == "primary"  # the model's default
    assert back.bt_local_ports == {"leg": "{rear_leg}", "foothold": "primary"}
    picked = [
        n.ports.keys()["leg"] for n in meta_nodes(loaded.root) if n.bt_meta.type == "NextSwingLeg"
    ]
    steps = [
        n.ports.keys()["leg"] for n in meta_nodes(loaded.root) if n.bt_meta.type == "NonProbeStep"
    ]
    assert picked == steps and len(set(picked)) == 2 and "picked" not in picked
    assert load_tree(DATA / "subtree_literals.xml", main="Step").main_id == "Step"


def test_subtree_scoping_at_run_time() -> None:
    py_trees.blackboard.Blackboard.clear()
    loaded = load_tree(DATA / "set_blackboard_scope.xml")
    tree = py_trees.trees.BehaviourTree(loaded.root)
    tree.setup()
    tree.tick()
    assert loaded.root.status == Status.SUCCESS
    store = py_trees.blackboard.Blackboard.storage
    assert store["/answer"] == "42" and store["/copied"] == "42"
    assert store["/scratch"] == "outer"  # the SubTree's own scratch did not leak out
    private = {k: v for k, v in store.items() if k.startswith("/_s")}
    assert sorted(private.values()) == ["hello", "inner"]
    assert "/result" not in store and "/said" not in store
    py_trees.blackboard.Blackboard.clear()


def test_v3_explicit_form() -> None:
    root = load_tree(DATA / "v3_explicit.xml").root
    types = [n.bt_meta.type for n in meta_nodes(root)]
    assert types == [
        "Sequence",
        "IsProbeLeg",
        "Inverter",
        "NonProbeStep",
        "ReactiveSequence",
        "GoalReached",
        "ProbeStep",
    ]
    assert by_name(root, "there").bt_meta.kind == "Condition"


def test_subtree_node_passes_its_childs_status_through() -> None:
    for status in (Status.SUCCESS, Status.FAILURE, Status.RUNNING):
        child = py_trees.behaviours.StatusQueue("c", queue=[status], eventually=status)
        node = SubTreeNode("sub", child, subtree_id="X")
        node.tick_once()
        assert node.status == status


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.name)
def test_good_test_files_validate_clean(path: Path) -> None:
    assert validate([path]) == []


# -- errors ---------------------------------------------------------------------------


def test_validate_collects_every_problem() -> None:
    errors = validate([BAD / "several_problems.xml", BAD / "post_condition.xml"])
    lines = [(Path(e.file).name, e.line) for e in errors]
    assert lines == [
        ("several_problems.xml", 5),
        ("several_problems.xml", 6),
        ("several_problems.xml", 7),
        ("post_condition.xml", 5),
        ("post_condition.xml", 6),
    ]
    assert "unknown node type 'Teleport'" in errors[0].message
    assert "missing required port 'leg'" in errors[1].message
    assert "'sideways' is not one of primary, alternative" in errors[2].message
    model = validate([BAD / "model_contradicts.xml"])
    assert [e.line for e in model] == [9, 10, 13, 16, 18]


def test_load_tree_raises_the_first_error_as_file_line_message() -> None:
    path = BAD / "several_problems.xml"
    with pytest.raises(TreeError) as info:
        load_tree(path)
    err = info.value
    assert (err.file, err.line) == (str(path), 5)
    assert str(err) == f"{path}:5: {err.message}"
    assert len(err.others) == 2


def test_checking_has_a_total_budget(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(tree_loader, "MAX_TOTAL_NODES", 50)
    trees = "".join(
        f'<BehaviorTree ID="U{k}"><Sequence>' + "<GoalReached/>" * 20 + "</Sequence></BehaviorTree>"
        for k in range(4)
    )
    path = tmp_path / "many.xml"
    path.write_text(f'<root BTCPP_format="4" main_tree_to_execute="U0">{trees}</root>')
    [err] = validate([path])
    assert err.line == 1 and "visits more than 50 nodes" in err.message


def test_unknown_name_is_a_tree_error() -> None:
    [err] = validate(["no_such_walk"])
    assert str(err).startswith("no_such_walk:1: no such file")


def _assert_problem_lines(stderr: str) -> list[re.Match]:
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert lines
    matches = [LINE.match(line) for line in lines]
    assert all(matches), lines
    return matches  # type: ignore[return-value]


def test_corpus_is_large_enough() -> None:
    assert len(CORPUS) >= 30


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_corpus_file_gives_exit_2_and_its_line(path: Path, capsys) -> None:
    file, line, text = expectation(path)
    assert cli.main(["validate", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    matches = _assert_problem_lines(out.err)
    assert any(
        m["file"] == file and int(m["line"]) == line and text in m["message"] for m in matches
    ), out.err


def test_corpus_through_the_command_line() -> None:
    """One `bt-probe validate` process over the whole corpus: every file's line is there."""
    proc = subprocess.run(
        [sys.executable, "-m", "bt_probe", "validate", *map(str, CORPUS)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    matches = _assert_problem_lines(proc.stderr)
    got = {(m["file"], int(m["line"])) for m in matches}
    for path in CORPUS:
        file, line, _ = expectation(path)
        assert (file, line) in got, path.name


# -- hostile files, each in its own `bt-probe validate FILE` process ------------------------


SECRET = "TOP-SECRET-6f1d"


@pytest.fixture
def hostile(tmp_path: Path) -> dict[str, Path]:
    """Hostile files in tmp_path, next to a secret.txt the entity files point at."""
    (tmp_path / "secret.txt").write_text(SECRET + "\n")
    files = {}
    for name in (
        "xxe_local_file.xml",
        "parameter_entity.xml",
        "external_dtd.xml",
        "billion_laughs.xml",
    ):
        files[name] = Path(shutil.copy(BAD / name, tmp_path / name))
    absolute = (
        (BAD / "xxe_local_file.xml")
        .read_text()
        .replace('"secret.txt"', f'"file://{tmp_path / "secret.txt"}"')
    )
    files["xxe_absolute.xml"] = tmp_path / "xxe_absolute.xml"
    files["xxe_absolute.xml"].write_text(absolute)
    big = tmp_path / "ten_megabytes.xml"
    with open(big, "wb") as f:
        f.write(b'<root BTCPP_format="4">\n<!--')
        f.write(b"x" * (10 * 1024 * 1024))
        f.write(b"-->\n</root>\n")
    files["ten_megabytes.xml"] = big
    files["empty.xml"] = tmp_path / "empty.xml"
    files["empty.xml"].write_bytes(b"")
    files["non_xml_bytes.xml"] = Path(shutil.copy(BAD / "non_xml_bytes.xml", tmp_path))
    return files


HOSTILE_EXPECT = {
    "xxe_local_file.xml": (2, "DOCTYPE declarations are refused"),
    "xxe_absolute.xml": (2, "DOCTYPE declarations are refused"),
    "parameter_entity.xml": (2, "DOCTYPE declarations are refused"),
    "external_dtd.xml": (2, "DOCTYPE declarations are refused"),
    "billion_laughs.xml": (2, "DOCTYPE declarations are refused"),
    "ten_megabytes.xml": (1, "larger than the 1000000-byte limit"),
    "empty.xml": (1, "no root element"),
    "non_xml_bytes.xml": (2, "XML syntax error"),
}


def test_hostile_files_never_read_what_they_point_at(hostile, monkeypatch) -> None:
    opened: list[str] = []
    real_open, real_io_open, real_os_open = builtins.open, io.open, os.open

    def spy(real):
        def wrapper(file, *args, **kwargs):
            opened.append(os.fspath(file) if not isinstance(file, int) else str(file))
            return real(file, *args, **kwargs)

        return wrapper

    monkeypatch.setattr(builtins, "open", spy(real_open))
    monkeypatch.setattr(io, "open", spy(real_io_open))
    monkeypatch.setattr(os, "open", spy(real_os_open))
    parsed_sizes: list[int] = []
    real_parse = xml_safe.parse_bytes
    monkeypatch.setattr(
        xml_safe,
        "parse_bytes",
        lambda data, file: parsed_sizes.append(len(data)) or real_parse(data, file),
    )
    for name, path in hostile.items():
        line, text = HOSTILE_EXPECT[name]
        errors = validate([path])
        assert [(e.line, text in e.message) for e in errors] == [(line, True)], (name, errors)
        assert SECRET not in errors[0].message and "lol" not in errors[0].message
    secret = str(hostile["xxe_local_file.xml"].parent / "secret.txt")
    assert not any(p.endswith("secret.txt") for p in opened), opened
    assert str(hostile["ten_megabytes.xml"]) not in opened  # refused on its size, unread
    assert max(parsed_sizes) < 2000  # the 10 MB file never reached the parser
    assert os.path.exists(secret)


def _atime_is_recorded(path: Path) -> bool:
    path.write_text("control\n")
    _age_atime(path)
    before = os.stat(path).st_atime_ns
    path.read_text()
    return os.stat(path).st_atime_ns != before


def _age_atime(path: Path) -> None:
    """Set atime an hour before mtime, so that any read would move it (relatime too)."""
    st = os.stat(path)
    os.utime(path, ns=(st.st_mtime_ns - 3600 * 10**9, st.st_mtime_ns))


#: The most hostile files each get their own process; one more process checks them all.
ALONE = ("xxe_local_file.xml", "billion_laughs.xml", "ten_megabytes.xml")


def test_hostile_files_through_the_command_line(hostile) -> None:
    secret = hostile["xxe_local_file.xml"].parent / "secret.txt"
    _age_atime(secret)
    before = os.stat(secret).st_atime_ns
    cmd = [sys.executable, "-m", "bt_probe", "validate"]
    runs = {name: [str(hostile[name])] for name in ALONE}
    runs["all"] = [str(p) for p in hostile.values()]
    procs = {
        name: subprocess.Popen(
            cmd + files, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for name, files in runs.items()
    }
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 2, (name, err)
        assert out == "" and SECRET not in err
        matches = _assert_problem_lines(err)
        assert not any("lol" in m["message"] for m in matches)
        got = [(m["file"], int(m["line"]), m["message"]) for m in matches]
        files = runs[name]
        assert len(got) == len(files), err  # one problem per file
        for file, (line, text) in ((f, HOSTILE_EXPECT[Path(f).name]) for f in files):
            assert any(g[:2] == (file, line) and text in g[2] for g in got), (file, err)
    assert os.stat(secret).st_atime_ns == before, "secret.txt was read"
    if not _atime_is_recorded(secret.with_name("control.txt")):
        pytest.skip("this filesystem does not record reads in atime; the in-process spy covers it")


# -- the registry ----------------------------------------------------------------------


def test_default_registry_has_builtins_and_the_walk_behaviours() -> None:
    reg = registry_default.default_registry()
    assert reg is registry_default.default_registry()  # cached
    for name in (
        "Sequence",
        "Fallback",
        "Inverter",
        "Parallel",
        "Timeout",
        "ProbeStep",
        "GoalReached",
    ):
        assert name in reg
    assert reg.get("GoalReached").kind == "Condition"
    assert reg.get("ProbeStep").origin == "bt_probe"


class _Plugin(PortedBehaviour):
    """A third-party condition."""

    KIND = "Condition"


def _ep(name: str, value: str) -> metadata.EntryPoint:
    return metadata.EntryPoint(name=name, value=value, group=registry_default.GROUP)


def test_plugin_entry_points(monkeypatch) -> None:
    builtins_ = registry_default.builtin_types()
    walk = _ep("walk", "bt_probe.behaviours:node_types")
    plugin = _ep("mine", f"{_Plugin.__module__}:_Plugin")
    reg = registry_default.build_registry(builtins_, [walk, plugin])
    assert reg.get("_Plugin").kind == "Condition"

    broken = _ep("broken", "no_such_module_xyz:node_types")
    with pytest.raises(registry_default.RegistryError) as info:
        registry_default.build_registry(builtins_, [walk, broken])
    assert "'broken = no_such_module_xyz:node_types'" in str(info.value)
    assert "failed to import" in str(info.value) and "\n" not in str(info.value)

    with pytest.raises(registry_default.RegistryError) as info:
        registry_default.build_registry(builtins_, [walk, _ep("again", walk.value)])
    assert "'again = bt_probe.behaviours:node_types'" in str(info.value)
    assert "already registered" in str(info.value)
