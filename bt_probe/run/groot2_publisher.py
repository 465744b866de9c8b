"""Live monitoring in Groot2: the running tree served with BT.CPP's Groot2 protocol over ZeroMQ.

As BT.CPP's Groot2Publisher (src/loggers/groot2_publisher.cpp, and the message layout in
include/behaviortree_cpp/loggers/groot2_protocol.h): a REP socket on PORT (1667 by default)
answers multipart requests whose first part is 6 bytes, protocol (uint8, 2), request type
(one character) and a request id (uint32, little-endian). Every reply starts with 22 bytes:
the request's protocol, type and id, then this server's 16-byte tree id. Answered here:

- `T`, the tree: its XML with `_uid` on every node (as FileLogger2 writes it, `bt.btlog`);
- `S`, the statuses: 3 bytes per node in uid order, the uid (uint16) and the status (uint8;
  IDLE after a status s is sent as 10 + s, as BT.CPP does);
- `B`, blackboards: the request's second part names SubTree instances (`;`-separated: the
  main tree by its ID, others by their `_fullpath`); the reply is MessagePack of
  {name: {key: value}}.

Anything else gets BT.CPP's error reply, the two parts "error" and a message. The socket on
PORT + 1 (BT.CPP's publisher, for breakpoints) is bound too, and sends nothing: breakpoints
and hooks, which would stop the control loop, are not offered.

The server runs in its own thread. The control loop never waits for it: after each tick it
swaps in a new status buffer (one reference assignment) and, only when a blackboard request
is pending, copies the blackboard for the server to send. A slow, absent or vanished client
delays nothing but its own replies.
"""

from __future__ import annotations

import os
import struct
import threading
from collections.abc import Sequence
from typing import Any

import py_trees

from bt_probe.bt.btlog import TreeLog
from bt_probe.bt.registry import Registry
from bt_probe.bt.tick_statuses import BtcppStatuses, parents
from bt_probe.errors import BtProbeError

DEFAULT_PORT = 1667
PROTOCOL = 2
_HEADER = struct.Struct("<BBI")  # protocol, request type, request id
_CODE = {"-": 0, "R": 1, "S": 2, "F": 3}
#: How long a blackboard request waits for the control loop's next tick (s).
BLACKBOARD_WAIT = 1.0
_POLL_MS = 50


def _jsonable(value: Any, depth: int = 0) -> Any:
    """A blackboard value as JSON data: numbers, text and lists as they are; a record by its
    `to_json()`, a ledger by its summary; anything else by its text."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if depth > 4:
        return str(value)
    if isinstance(value, list | tuple):
        return [_jsonable(v, depth + 1) for v in value[:1000]]
    if isinstance(value, dict):
        return {str(k): _jsonable(v, depth + 1) for k, v in list(value.items())[:1000]}
    to_json = getattr(value, "to_json", None)
    if callable(to_json):
        return _jsonable(to_json(), depth + 1)
    summary = getattr(value, "summary", None)
    if callable(summary):
        return _jsonable(list(summary()), depth + 1)
    return str(value)


class Groot2Publisher:
    """Serves one loaded tree to Groot2 while the runner ticks it (`update` after each tick)."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        registry: Registry,
        port: int = DEFAULT_PORT,
        tree_id: bytes | None = None,
    ) -> None:
        import zmq

        self.port = port
        log = TreeLog(root, registry)
        self.xml = log.xml().encode("utf-8")
        self._order = list(root.iterate())
        uid_of = {id(n.behaviour): n.uid for n in log.nodes}
        self._uid_at = [uid_of.get(id(b)) for b in self._order]
        self._quiet: tuple[str, str] | None = None
        self._tracker = BtcppStatuses(parents(self._order), [bool(b.children) for b in self._order])
        self._buffer = bytearray()
        self._where: dict[int, int] = {}
        for n in log.nodes:  # uid order
            self._where[n.uid] = len(self._buffer) + 2
            self._buffer += struct.pack("<HB", n.uid, 0)
        self.status = bytes(self._buffer)
        self._scopes = self._blackboard_scopes(log)
        self._tree_id = tree_id or os.urandom(16)
        self._context = zmq.Context()
        self._server = self._context.socket(zmq.REP)
        self._publisher = self._context.socket(zmq.PUB)
        for sock in (self._server, self._publisher):
            sock.setsockopt(zmq.LINGER, 0)
        try:
            self._server.bind(f"tcp://*:{port}")
            self._publisher.bind(f"tcp://*:{port + 1}")
        except zmq.ZMQError as e:
            self._context.destroy(linger=0)
            raise BtProbeError(
                f"--groot2 {port}: cannot listen on ports {port}, {port + 1} ({e})"
            ) from None
        self._stop = threading.Event()
        self._bb_wanted = threading.Event()
        self._bb_ready = threading.Event()
        self._bb_copy: dict[str, Any] = {}
        self.requests = 0
        self._thread = threading.Thread(target=self._serve, name="groot2-publisher", daemon=True)
        self._thread.start()

    @staticmethod
    def _blackboard_scopes(log: TreeLog) -> dict[str, str]:
        """Request name -> the prefix of that SubTree instance's private keys ("" for the
        main tree, named by its ID as BT.CPP names it when its path is empty)."""
        scopes: dict[str, str] = {}
        for inst in log.instances:
            body = inst.body
            holder = body.parent.behaviour if body is not None and body.parent else None
            prefix = getattr(holder, "key_prefix", "") if holder is not None else ""
            scopes[inst.path or inst.tree_id] = prefix
        return scopes

    # -- the control loop's side ----------------------------------------------------------

    def update(self, statuses: str, ticked: str) -> None:
        """After a tick: the new statuses (ticks.json's row and ticked row). Never waits."""
        rows = (statuses, ticked)
        # the same rows from a state they did not change leave it unchanged again
        changes = [] if rows == self._quiet else self._tracker.step(statuses, ticked)
        self._quiet = None if changes else rows
        if changes:
            buf = self._buffer
            for i, letter in changes:
                uid = self._uid_at[i]
                if uid is None:
                    continue
                at = self._where[uid]
                code = _CODE[letter]
                buf[at] = 10 + buf[at] if code == 0 and buf[at] < 10 and buf[at] else code
            self.status = bytes(buf)  # one reference swap: the server reads either whole
        if self._bb_wanted.is_set() and not self._bb_ready.is_set():
            self._bb_copy = {
                k: _jsonable(v) for k, v in py_trees.blackboard.Blackboard.storage.items()
            }
            self._bb_ready.set()

    # -- the server's side ---------------------------------------------------------------

    def _serve(self) -> None:
        import zmq

        poller = zmq.Poller()
        poller.register(self._server, zmq.POLLIN)
        while not self._stop.is_set():
            try:
                if not dict(poller.poll(_POLL_MS)):
                    continue
                parts = self._server.recv_multipart()
                self._server.send_multipart(self._reply(parts))
                self.requests += 1
            except zmq.ZMQError:
                if self._stop.is_set():
                    break

    def _reply(self, parts: Sequence[bytes]) -> list[bytes]:
        if not parts or len(parts[0]) != _HEADER.size:
            return [b"error", b"wrong request header"]
        _, kind, request_id = _HEADER.unpack(parts[0])
        head = _HEADER.pack(PROTOCOL, kind, request_id) + self._tree_id
        what = chr(kind)
        if what == "T":
            return [head, self.xml]
        if what == "S":
            return [head, self.status]
        if what == "B":
            if len(parts) != 2:
                return [b"error", b"must be 2 parts message"]
            return [head, self._blackboards(parts[1].decode("utf-8", "replace"))]
        return [b"error", f"request {what!r} is not served by bt-probe".encode()]

    def _blackboards(self, names: str) -> bytes:
        import msgpack

        self._bb_ready.clear()
        self._bb_wanted.set()
        got = self._bb_ready.wait(BLACKBOARD_WAIT)  # the next tick copies it
        self._bb_wanted.clear()
        storage = self._bb_copy if got else {}
        prefixes = [p for p in self._scopes.values() if p]
        out: dict[str, Any] = {}
        for name in filter(None, names.split(";")):
            prefix = self._scopes.get(name)
            if prefix is None:
                continue
            keys: dict[str, Any] = {}
            for key, value in storage.items():
                bare = key.lstrip("/")
                if prefix:
                    if bare.startswith(prefix):
                        keys[bare[len(prefix) :]] = value
                elif not any(bare.startswith(p) for p in prefixes):
                    keys[bare] = value
            out[name] = keys
        return bytes(msgpack.packb(out))

    def close(self) -> None:
        """Stop serving and release both ports."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._context.destroy(linger=0)
