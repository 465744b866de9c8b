"""DYNAMIXEL Protocol 2.0 framing: CRC-16, byte stuffing, instruction parsing, status packets.

A packet on the wire is::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM ... | CRC_L CRC_H

LEN counts INST, the (stuffed) parameters and the two CRC bytes. The CRC (CRC-16/BUYPASS:
polynomial 0x8005, initial value 0, no reflection, no final xor) covers every byte from the
first header byte to the last parameter byte, as sent, i.e. after stuffing. Stuffing keeps the
header unique: wherever FF FF FD appears from INST onwards, an extra FD is sent after it. A
status packet carries INST 0x55 and an error byte before its parameters: bit 7 is the alert bit
(the servo has a hardware error, see Hardware Error Status), bits 0..6 an error number.
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
MAX_PACKET_LENGTH = 1024
"""Largest LEN this parser accepts (the ROBOTIS SDK's buffer size); longer is treated as noise."""

# Instructions
PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
FACTORY_RESET = 0x06
REBOOT = 0x08
CLEAR = 0x10
STATUS = 0x55
SYNC_READ = 0x82
SYNC_WRITE = 0x83
FAST_SYNC_READ = 0x8A
BULK_READ = 0x92
BULK_WRITE = 0x93
FAST_BULK_READ = 0x9A

INSTRUCTION_NAMES = {
    PING: "PING",
    READ: "READ",
    WRITE: "WRITE",
    REG_WRITE: "REG_WRITE",
    ACTION: "ACTION",
    FACTORY_RESET: "FACTORY_RESET",
    REBOOT: "REBOOT",
    CLEAR: "CLEAR",
    STATUS: "STATUS",
    SYNC_READ: "SYNC_READ",
    SYNC_WRITE: "SYNC_WRITE",
    FAST_SYNC_READ: "FAST_SYNC_READ",
    BULK_READ: "BULK_READ",
    BULK_WRITE: "BULK_WRITE",
    FAST_BULK_READ: "FAST_BULK_READ",
}

# Status packet error byte
ERR_ALERT = 0x80
ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07


def _make_crc_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _make_crc_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16 of `data` as Protocol 2.0 computes it (poly 0x8005, MSB first, init `crc`)."""
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ byte) & 0xFF]
    return crc


#: The header pattern byte stuffing escapes.
_HEADER_TAIL = b"\xff\xff\xfd"


def stuff(payload: bytes | bytearray) -> bytes:
    """Insert FD after every FF FF FD in `payload` (the bytes from INST to the last parameter).

    FF FF FD cannot overlap itself, so a plain left-to-right replace is exact."""
    return bytes(payload).replace(_HEADER_TAIL, _HEADER_TAIL + b"\xfd")


def unstuff(payload: bytes | bytearray) -> bytes:
    """Undo `stuff`: drop the FD that follows each FF FF FD."""
    return bytes(payload).replace(_HEADER_TAIL + b"\xfd", _HEADER_TAIL)


def frame(packet_id: int, instruction: int, params: bytes = b"") -> bytes:
    """A whole packet: header, ID, LEN, stuffed INST + params, CRC."""
    body = stuff(bytes([instruction]) + bytes(params))
    length = len(body) + 2
    head = HEADER + bytes([packet_id, length & 0xFF, length >> 8])
    crc = crc16(head + body)
    return head + body + bytes([crc & 0xFF, crc >> 8])


def instruction_packet(packet_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet (what a controller sends)."""
    return frame(packet_id, instruction, params)


def status_packet(packet_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet: INST 0x55, the error byte, then `params`."""
    return frame(packet_id, STATUS, bytes([error & 0xFF]) + bytes(params))


@dataclass(frozen=True)
class Packet:
    """A parsed packet: ID, instruction and unstuffed parameters (status: error first)."""

    id: int
    instruction: int
    params: bytes

    @property
    def name(self) -> str:
        """The instruction's name, e.g. "SYNC_READ"."""
        return INSTRUCTION_NAMES.get(self.instruction, f"0x{self.instruction:02X}")


@dataclass(frozen=True)
class CrcMismatch:
    """A well-framed packet whose CRC is wrong: ID and instruction as received."""

    id: int
    instruction: int


class PacketParser:
    """Incremental parser of a byte stream into packets.

    `feed(data)` returns the `Packet`s (and `CrcMismatch`es) completed by `data`. Bytes before
    a header are discarded (resynchronisation); a partial packet waits for more bytes. After a
    bad CRC only the header is skipped, so a real packet hidden inside the noise is still found
    (a stuffed payload can never contain a header).
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.discarded = 0
        """Bytes thrown away while resynchronising (for diagnostics)."""

    def reset(self) -> None:
        """Drop any partial packet."""
        self._buf.clear()

    @property
    def pending(self) -> int:
        """Bytes held waiting for the rest of a packet."""
        return len(self._buf)

    def feed(self, data: bytes | bytearray) -> list[Packet | CrcMismatch]:
        """Add bytes; return the packets they complete, in order."""
        self._buf += data
        out: list[Packet | CrcMismatch] = []
        buf = self._buf
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # keep a tail that may be the beginning of a header
                keep = 0
                for k in (3, 2, 1):
                    if len(buf) >= k and buf[-k:] == HEADER[:k]:
                        keep = k
                        break
                self.discarded += len(buf) - keep
                del buf[: len(buf) - keep]
                break
            if start:
                self.discarded += start
                del buf[:start]
            if len(buf) < 7:
                break
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > MAX_PACKET_LENGTH:
                self.discarded += 1
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                break
            crc = buf[total - 2] | (buf[total - 1] << 8)
            if crc16(memoryview(buf)[: total - 2]) != crc:
                out.append(CrcMismatch(buf[4], buf[7]))
                self.discarded += 3
                del buf[:3]
                continue
            params = unstuff(bytes(buf[8 : total - 2]))
            out.append(Packet(buf[4], buf[7], params))
            del buf[:total]
        return out


def parse_one(data: bytes) -> Packet:
    """Parse exactly one packet from `data`; ValueError when there is none or the CRC fails."""
    items = PacketParser().feed(data)
    if not items:
        raise ValueError("no complete packet")
    item = items[0]
    if isinstance(item, CrcMismatch):
        raise ValueError("CRC mismatch")
    return item


def u16(data: bytes, at: int = 0) -> int:
    """Little-endian unsigned 16-bit value at `at`."""
    return data[at] | (data[at + 1] << 8)


def le_bytes(value: int, size: int) -> bytes:
    """`value` as `size` little-endian bytes (negative values in two's complement)."""
    return (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def from_le(data: bytes, signed: bool = False) -> int:
    """Integer from little-endian bytes."""
    return int.from_bytes(data, "little", signed=signed)
