"""Groot2 replay files: every shipped tree and a real run, read back by an independent reader
(tests/btlog_reader.py) and checked against the tree and the run's ticks.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from btlog_reader import STATUSES, read_btlog

from bt_probe.bt.btlog import TreeLog, btlog_bytes
from bt_probe.bt.loader import load_tree
from bt_probe.bt.plugins import default_registry
from bt_probe.files.resources import shipped_names
from bt_probe.run.btlog_export import export_btlog
from bt_probe.run.runner import run_walk

TREES = shipped_names("trees")


def _meta_preorder(node) -> list:
    """The loader's nodes depth first, a SubTree's body right after the SubTree node."""
    out = [node] if getattr(node, "bt_meta", None) is not None else []
    for child in node.children:
        out += _meta_preorder(child)
    return out


@pytest.mark.parametrize("tree", TREES)
def test_every_shipped_tree_reads_back_with_bt_cpp_numbering(tree: str, tmp_path: Path) -> None:
    loaded = load_tree(tree)
    log = TreeLog(loaded.root, default_registry())
    path = tmp_path / "tree.btlog"
    path.write_bytes(btlog_bytes(log.xml(), 1_700_000_000_000_000, []))
    got = read_btlog(path)
    assert got.protocol == 1 and got.first_timestamp_us == 1_700_000_000_000_000
    assert got.transitions == []
    root = got.root()
    assert root.tag == "root" and root.attrib["BTCPP_format"] == "4"
    trees = root.findall("BehaviorTree")
    assert trees[0].attrib["ID"] == loaded.main_id and trees[0].attrib["_fullpath"] == ""
    paths = [t.attrib["_fullpath"] for t in trees]
    assert len(set(paths)) == len(paths)
    # one <BehaviorTree> per SubTree instance; each instance's path names its SubTree node
    subtree_nodes = [el for t in trees for el in t.iter("SubTree")]
    assert len(trees) == 1 + len(subtree_nodes)
    # uids 1..N in the order BT.CPP creates nodes, each the right node type and name
    uids = got.uids()
    nodes = _meta_preorder(loaded.root)
    assert sorted(uids) == list(range(1, len(nodes) + 1))
    for uid, b in enumerate(nodes, start=1):
        el = uids[uid]
        assert el.tag == b.bt_meta.type, uid
        if el.tag != "SubTree":
            assert el.attrib["name"] == b.name
    # every node type used has a model, with its ports
    models = {m.attrib["ID"]: m for m in root.find("TreeNodesModel")}
    used = {b.bt_meta.type for b in nodes} - {"SubTree"}
    assert used <= set(models)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("btlog") / "run"
    run_walk("probe_walk", "double-collapse", out=out)
    return out


def test_a_real_run_reads_back_and_matches_its_ticks(run_dir: Path) -> None:
    path, n = export_btlog(run_dir)
    got = read_btlog(path)
    ticks = json.loads((run_dir / "ticks.json").read_text())
    assert len(got.transitions) == n > 100
    # the walk's wall-clock start: when its result was written, less its wall time
    result = json.loads((run_dir / "result.json").read_text())
    written_us = (run_dir / "result.json").stat().st_mtime_ns // 1000
    assert got.first_timestamp_us == pytest.approx(written_us - 1e6 * result["wall_time_s"], abs=2)
    uids = got.uids()
    times = [t for t, _, _ in got.transitions]
    assert times == sorted(times), "timestamps decrease"
    for _, uid, status in got.transitions:
        assert uid in uids and status in STATUSES
    last_tick_us = 1e6 * ticks["period_s"] * (len(ticks["statuses"]) - 1)
    assert max(times) == pytest.approx(last_tick_us, abs=2)

    # replay the log tick by tick against ticks.json. ticks.json has one letter per node in
    # py_trees' iterate() order (children, then the node); the tree loaded again gives that
    # order, and its loader-made nodes in depth-first order are uids 1..N.
    root = load_tree(json.loads((run_dir / "record.json").read_text())["tree_file"]).root
    order = list(root.iterate())
    assert [b.name for b in order] == ticks["nodes"]
    nodes = _meta_preorder(root)
    column = {uid: order.index(b) for uid, b in enumerate(nodes, start=1)}
    parent: dict[int, int | None] = {}
    uid_of = {id(b): uid for uid, b in enumerate(nodes, start=1)}
    for uid, b in enumerate(nodes, start=1):
        p = b.parent
        while p is not None and id(p) not in uid_of:
            p = p.parent
        parent[uid] = None if p is None else uid_of[id(p)]
    letter = {"-": 0, "R": 1, "S": 2, "F": 3}
    period_us = 1e6 * ticks["period_s"]
    state = dict.fromkeys(column, 0)
    i = 0
    seen_status = set()
    for k, row in enumerate(ticks["statuses"]):
        while i < len(got.transitions) and got.transitions[i][0] <= k * period_us + 1:
            _, uid, status = got.transitions[i]
            state[uid] = status
            seen_status.add(status)
            i += 1
        for uid in sorted(column):  # parents have smaller uids than their children
            own = letter[row[column[uid]]]
            p = parent[uid]
            running_parent = p is None or (letter[row[column[p]]] == 1 and state[p] == 1)
            want = own if running_parent else 0
            assert state[uid] == want, (k, uid, nodes[uid - 1].name, row[column[uid]])
    assert i == len(got.transitions)
    assert seen_status == {0, 1, 2, 3}


def test_export_btlog_cli_and_its_errors(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "walk.btlog"
    cmd = [sys.executable, "-m", "bt_probe", "export-btlog", str(run_dir), "-o", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "transitions ->" in done.stdout and out.read_bytes().startswith(b"BTCPP4-FileLogger2")
    bad = [*cmd[:4], str(run_dir), "-o", str(tmp_path / "x.log")]
    done = subprocess.run(bad, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "must end in .btlog" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "x.log").exists()
    missing = [sys.executable, "-m", "bt_probe", "export-btlog", str(tmp_path)]
    done = subprocess.run(missing, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "not a run directory" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
