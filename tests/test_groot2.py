"""Live monitoring in Groot2 (`bt-probe run --groot2`): a client written from BT.CPP's
protocol header (tests/groot2_client.py) polls a walk while it runs, on the kinematic robot
and on the servo backend through the emulator."""

from __future__ import annotations

import socket
import threading
import time
import xml.etree.ElementTree as ET
from typing import Any

import pytest

zmq = pytest.importorskip("zmq")
msgpack = pytest.importorskip("msgpack")

from groot2_client import Groot2Client, Reply, statuses  # noqa: E402

from bt_probe.errors import BtProbeError  # noqa: E402
from bt_probe.run import runner  # noqa: E402
from bt_probe.run.runner import RunSpec  # noqa: E402

#: BT.CPP's NodeStatus values, and IDLE-after-s sent as 10 + s.
VALID = {0, 1, 2, 3, 4, 11, 12, 13, 14}


def free_ports() -> int:
    """A port P with P and P + 1 both free now."""
    for _ in range(50):
        with socket.socket() as a:
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
        try:
            with socket.socket() as b:
                b.bind(("127.0.0.1", port + 1))
            return port
        except OSError:
            continue
    raise RuntimeError("no two free ports")


class Poller(threading.Thread):
    """Polls a publisher at `hz` while a walk runs: the tree once, then statuses, and the
    main tree's blackboard every tenth poll; `stop_after` polls, then it stops answering."""

    def __init__(self, port: int, hz: float = 10.0, stop_after: int | None = None) -> None:
        super().__init__(daemon=True)
        self.port, self.period, self.stop_after = port, 1.0 / hz, stop_after
        self.replies: list[Any] = []
        self.done = threading.Event()

    def run(self) -> None:
        client = Groot2Client(self.port, timeout_ms=3000)
        try:
            tree = None
            while tree is None and not self.done.is_set():
                try:
                    tree = client.request("T")
                except zmq.Again:  # not listening yet: a new socket, as Groot2 reconnects
                    client.close()
                    client = Groot2Client(self.port, timeout_ms=3000)
            self.replies.append(("T", tree))
            n = 0
            while not self.done.is_set():
                if self.stop_after is not None and n >= self.stop_after:
                    client.send("S")  # ... and never reads the reply, nor asks again
                    return
                reply = client.request("S")
                self.replies.append(("S", reply))
                if n % 10 == 0:
                    self.replies.append(("B", client.request("B", b"ProbeWalk;LegStep::7")))
                n += 1
                time.sleep(self.period)
        except zmq.Again:
            pass  # the walk ended and the publisher closed under a pending request
        finally:
            client.close()


def walk_with(port: int | None, poller: Poller | None, **spec: Any) -> tuple[dict, dict]:
    if poller is not None:
        poller.start()
    try:
        result, record = runner.run(RunSpec(**spec), progress=False, groot2=port)
    finally:
        if poller is not None:
            poller.done.set()
            poller.join(5)
    r = result.to_dict()
    r.pop("wall_time_s")
    return r, record


def check_replies(replies: list[Any]) -> dict[str, Any]:
    """Everything the monitor would read is well formed; returns what was seen."""
    kind, tree = replies[0]
    assert kind == "T" and isinstance(tree, Reply) and tree.protocol == 2
    root = ET.fromstring(tree.body[0])
    uids = {int(e.attrib["_uid"]): e for e in root.iter() if "_uid" in e.attrib}
    assert sorted(uids) == list(range(1, len(uids) + 1))
    seen: dict[str, Any] = {"running": set(), "polls": 0, "blackboards": []}
    for kind, reply in replies[1:]:
        assert isinstance(reply, Reply), reply
        assert reply.tree_id == tree.tree_id and len(reply.tree_id) == 16
        if kind == "S":
            st = statuses(reply.body[0])
            assert set(st) == set(uids) and set(st.values()) <= VALID
            seen["polls"] += 1
            for uid, s in st.items():
                if s == 1:
                    seen["running"].add(uids[uid].attrib.get("name", uids[uid].tag))
        else:
            seen["blackboards"].append(msgpack.unpackb(reply.body[0]))
    return seen


def test_a_client_polls_a_kinematic_walk_and_changes_nothing() -> None:
    plain, plain_record = walk_with(None, None, testbed="double-collapse")
    port = free_ports()
    poller = Poller(port, hz=40.0)  # >= 10 polls even where the walk takes under 1 s
    watched, record = walk_with(port, poller, testbed="double-collapse")
    assert watched == plain
    assert record["probes"] == plain_record["probes"]
    seen = check_replies(poller.replies)
    assert seen["polls"] >= 10
    # the statuses followed the walk: its probes were seen running
    assert {"probe primary", "walk"} <= seen["running"]
    bb = seen["blackboards"][0]
    assert set(bb) == {"ProbeWalk", "LegStep::7"}
    main = bb["ProbeWalk"]
    assert main["goal_x"] == pytest.approx(0.95) and "footholds" in main and "probes" in main
    assert all(isinstance(f, dict) and "state" in f for f in main["footholds"])


def test_a_client_that_stops_answering_mid_walk_changes_nothing() -> None:
    plain, _ = walk_with(None, None, testbed="double-collapse")
    port = free_ports()
    poller = Poller(port, hz=20.0, stop_after=5)
    t0 = time.perf_counter()
    watched, _ = walk_with(port, poller, testbed="double-collapse")
    assert watched == plain
    assert len([r for k, r in poller.replies if k == "S"]) == 5
    assert time.perf_counter() - t0 < 120


def test_bad_requests_get_bt_cpp_error_replies() -> None:
    port = free_ports()
    replies: dict[str, Any] = {}

    def probe(walk: Any) -> None:
        if replies:
            return
        client = Groot2Client(port)
        try:
            client.socket.send_multipart([b"xx"])
            replies["short"] = client.socket.recv_multipart()
            replies["hook"] = client.request("I", b"{}")
            replies["bb"] = client.request("B")
        finally:
            client.close()

    runner.run(RunSpec(testbed="flat", max_time=1.0), progress=False, on_tick=probe, groot2=port)
    assert replies["short"] == [b"error", b"wrong request header"]
    assert replies["hook"][0] == "error" and "not served" in replies["hook"][1]
    assert replies["bb"] == ("error", "must be 2 parts message")


def test_a_port_in_use_is_one_line() -> None:
    port = free_ports()
    with socket.socket() as s:
        s.bind(("0.0.0.0", port))
        s.listen()
        with pytest.raises(BtProbeError, match=f"--groot2 {port}: cannot listen"):
            runner.run(RunSpec(testbed="flat", max_time=0.5), progress=False, groot2=port)


def test_a_client_polls_a_walk_on_the_servo_backend() -> None:
    pytest.importorskip("dynamixel_sdk")
    from dxl_helpers import emulator
    from test_servo_backend import QUICK

    from bt_probe.backends.servo import ServoBackend

    with emulator() as (_, path):
        made: list[ServoBackend] = []

        # the bus margin for a busy machine (the CLI's advice against the emulator): this
        # test is about the Groot2 server beside a servo walk, not the bus's timing, and with
        # the 10 ms default a loaded machine let a group read time out twice
        def factory(_testbed: object) -> ServoBackend:
            made.append(ServoBackend(path, timeout_margin=0.05, **QUICK))
            return made[0]

        port = free_ports()
        poller = Poller(port, hz=10.0)
        poller.start()
        spec = RunSpec(
            backend="servo", backend_options={"port": path}, testbed="flat", max_time=5.0
        )
        try:
            result, record = runner.run(spec, progress=False, backend_factory=factory, groot2=port)
        finally:
            poller.done.set()
            poller.join(5)
        assert result.outcome == "timeout" and record["backend_fault"] is None, record["reason"]
        seen = check_replies(poller.replies)
        assert seen["polls"] >= 10 and "walk" in seen["running"]
        assert made[0].cycle == len(record["ticks"]["statuses"])
