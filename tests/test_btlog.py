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

    # Replay the log tick by tick against ticks.json, by BT.CPP's rules. ticks.json has one
    # letter per node in py_trees' iterate() order (children, then the node) and which nodes
    # each tick ticked; the tree loaded again gives that order, and its loader-made nodes in
    # depth-first order are uids 1..N.
    root = load_tree(json.loads((run_dir / "record.json").read_text())["tree_file"]).root
    order = list(root.iterate())
    assert [b.name for b in order] == ticks["nodes"]
    nodes = _meta_preorder(root)
    column = {uid: order.index(b) for uid, b in enumerate(nodes, start=1)}
    uid_of = {id(b): uid for uid, b in enumerate(nodes, start=1)}
    ancestors: dict[int, list[int]] = {}
    for uid, b in enumerate(nodes, start=1):
        ancestors[uid] = []
        p = b.parent
        while p is not None:
            if id(p) in uid_of:
                ancestors[uid].append(uid_of[id(p)])
            p = p.parent
    name = {"-": 0, "R": 1, "S": 2, "F": 3}
    period_us = 1e6 * ticks["period_s"]
    by_tick: dict[int, list[tuple[int, int]]] = {}
    for t, uid, status in got.transitions:
        by_tick.setdefault(round(t / period_us), []).append((uid, status))
    state = dict.fromkeys(column, 0)
    for k, (row, hit) in enumerate(zip(ticks["statuses"], ticks["ticked"], strict=True)):
        before = dict(state)
        for uid, status in by_tick.get(k, []):
            state[uid] = status
        logged_now = set(by_tick.get(k, []))
        for uid, c in column.items():
            own = name[row[c]]
            # an ancestor ticked this tick that returned SUCCESS or FAILURE resets it to IDLE
            reset = any(
                hit[column[a]] == "x" and name[row[column[a]]] in (2, 3) for a in ancestors[uid]
            )
            if hit[c] == "x":
                if reset:
                    assert state[uid] == 0, (k, uid)
                    if own in (2, 3) and before[uid] != own:
                        assert (uid, own) in logged_now, (k, uid)  # its result, then IDLE
                else:
                    assert state[uid] == own, (k, uid, nodes[uid - 1].name)
            elif reset or (own == 0 and before[uid] == 1):
                assert state[uid] == 0, (k, uid)  # reset by its parent, or halted
            else:
                assert state[uid] == before[uid], (k, uid)  # untouched: keeps what it showed
    assert sorted(by_tick) == sorted(set(by_tick)) and max(by_tick) < len(ticks["statuses"])
    assert {s for _, _, s in got.transitions} == {0, 1, 2, 3}
    # the case BT.CPP and py_trees disagree on: "probe primary" failed, and keeps FAILURE
    # while its Fallback runs the alternative (py_trees has it INVALID by then)
    primary = next(u for u, b in enumerate(nodes, start=1) if b.name == "probe primary")
    alternative = next(u for u, b in enumerate(nodes, start=1) if b.name == "probe alternative")
    state = dict.fromkeys(column, 0)
    checked = 0
    for k in range(len(ticks["statuses"])):
        for uid, status in by_tick.get(k, []):
            state[uid] = status
        if state[alternative] == 1:
            assert state[primary] == 3, k
            assert ticks["statuses"][k][column[primary]] == "-"
            checked += 1
    assert checked > 10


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


def test_a_run_as_a_chrome_trace(run_dir: Path, tmp_path: Path) -> None:
    """export-btlog --trace: Chrome trace events whose slices nest (each E closes the last
    open B of the same node), in time order, one slice per time a node ran."""
    from bt_probe.run.btlog_export import export_trace

    path, n = export_trace(run_dir, tmp_path / "walk.trace.json")
    events = json.loads(path.read_text())["traceEvents"]
    assert len(events) == n > 20
    ts = [e["ts"] for e in events]
    assert ts == sorted(ts)
    stack: list[str] = []
    for e in events:
        assert e["cat"] in {"Action", "Condition", "Control", "Decorator", "SubTree"}
        if e["ph"] == "B":
            stack.append(e["name"])
        elif e["ph"] == "E":
            assert stack and stack[-1] == e["name"], (e, stack[-3:])
            stack.pop()
        else:
            assert e["ph"] == "i"
    # the walk stopped: everything that ran has ended
    assert stack == []
    probes = [e for e in events if e["name"] == "probe primary" and e["ph"] == "B"]
    assert len(probes) == 1  # the one probe of the primary foothold
