"""An independent reader of BT.CPP 4 FileLogger2 files (.btlog), for the tests.

Written from the format as BT.CPP documents it in include/behaviortree_cpp/loggers/
bt_file_logger_v2.h and writes it in src/loggers/bt_file_logger_v2.cpp, not from
bt_probe's writer: the text "BTCPP4-FileLogger2", one protocol byte, the XML's size in 4
bytes, the XML, the first timestamp in 8 bytes (µs since the epoch), then transitions of
9 bytes each: a 6-byte timestamp offset (µs), a 2-byte node uid and a 1-byte NodeStatus.
Integers are little-endian (flatbuffers' WriteScalar; memcpy on x86).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

HEADER = b"BTCPP4-FileLogger2"
#: BT.CPP's NodeStatus values (basic_types.h).
STATUSES = {0: "IDLE", 1: "RUNNING", 2: "SUCCESS", 3: "FAILURE", 4: "SKIPPED"}


@dataclass
class BtLog:
    protocol: int
    xml: str
    first_timestamp_us: int
    transitions: list[tuple[int, int, int]]  # (offset µs, uid, status)

    def root(self) -> ET.Element:
        return ET.fromstring(self.xml)

    def uids(self) -> dict[int, ET.Element]:
        """Every node element with a `_uid`, by uid."""
        out: dict[int, ET.Element] = {}
        for tree in self.root().findall("BehaviorTree"):
            for el in tree.iter():
                if "_uid" in el.attrib:
                    uid = int(el.attrib["_uid"])
                    assert uid not in out, f"uid {uid} twice"
                    out[uid] = el
        return out


def read_btlog(path: Path) -> BtLog:
    data = path.read_bytes()
    if not data.startswith(HEADER):
        raise ValueError("not a FileLogger2 file")
    pos = len(HEADER)
    protocol = data[pos]
    pos += 1
    size = int.from_bytes(data[pos : pos + 4], "little", signed=True)
    pos += 4
    xml = data[pos : pos + size].decode("utf-8")
    pos += size
    first = int.from_bytes(data[pos : pos + 8], "little", signed=True)
    pos += 8
    rest = data[pos:]
    if len(rest) % 9:
        raise ValueError(f"{len(rest)} bytes of transitions: not a whole number of records")
    transitions = []
    for i in range(0, len(rest), 9):
        rec = rest[i : i + 9]
        t = int.from_bytes(rec[0:6], "little")
        uid = int.from_bytes(rec[6:8], "little")
        transitions.append((t, uid, rec[8]))
    return BtLog(protocol, xml, first, transitions)
