"""A Groot2 monitor client for the tests, written from BT.CPP's protocol header
(include/behaviortree_cpp/loggers/groot2_protocol.h), not from bt_probe's publisher.

Requests are multipart ZeroMQ REQ messages; the first part is a RequestHeader serialised as
protocol (uint8, kProtocolID = 2), type (uint8: 'T' full tree, 'S' status, 'B' blackboard)
and unique_id (uint32), little-endian. A reply's first part is that header again followed
by the 16-byte tree UUID; an error reply is the two parts "error" and a message.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass

import zmq

PROTOCOL_ID = 2


@dataclass
class Reply:
    protocol: int
    type: str
    unique_id: int
    tree_id: bytes
    body: list[bytes]


class Groot2Client:
    def __init__(self, port: int, timeout_ms: int = 2000) -> None:
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.RCVTIMEO, timeout_ms)
        self.socket.connect(f"tcp://127.0.0.1:{port}")

    def send(self, kind: str, *more: bytes) -> int:
        unique_id = struct.unpack("<I", os.urandom(4))[0]
        header = struct.pack("<B", PROTOCOL_ID) + kind.encode() + struct.pack("<I", unique_id)
        self.socket.send_multipart([header, *more])
        return unique_id

    def receive(self) -> Reply | tuple[str, str]:
        parts = self.socket.recv_multipart()
        if parts[0] == b"error":
            return ("error", parts[1].decode())
        head = parts[0]
        assert len(head) == 22, len(head)
        return Reply(
            head[0], chr(head[1]), struct.unpack("<I", head[2:6])[0], head[6:22], parts[1:]
        )

    def request(self, kind: str, *more: bytes) -> Reply | tuple[str, str]:
        unique_id = self.send(kind, *more)
        reply = self.receive()
        if isinstance(reply, Reply):
            assert reply.unique_id == unique_id and reply.type == kind
        return reply

    def close(self) -> None:
        self.context.destroy(linger=0)


def statuses(body: bytes) -> dict[int, int]:
    """A status reply's buffer: 3 bytes per node, uid (uint16) and status (uint8)."""
    assert len(body) % 3 == 0
    return {struct.unpack("<H", body[i : i + 2])[0]: body[i + 2] for i in range(0, len(body), 3)}
