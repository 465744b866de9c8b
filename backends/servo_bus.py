"""One DYNAMIXEL Protocol 2.0 bus through the ROBOTIS SDK, with our own timeouts, per servo.

What the servo backend needs of a bus and nothing more: open the port, ping, unicast reads and
writes that return the status packet's error byte, one sync write of goal positions, and one
group read of a contiguous data block answered per servo. The SDK (dynamixel-sdk) builds and
parses every packet; this module works around its defects (DESIGN.md §6):

- Timeouts. The SDK's packet timeout (bytes x 10 bit / baud + 34 ms) ignores Return Delay Time
  and is longer than a control period. Every exchange here sets its own deadline: the wire
  time of the bytes out and back, plus the servos' return delays, plus a margin (USB latency
  and scheduling): `margin` (10 ms by default) for the cycle's group read, `unicast_margin`
  (50 ms) for the single-servo exchanges of bring-up and safe stop, where a slow answer
  costs nothing but a spurious timeout would stop the run.
- Busy waiting. The SDK spins on the port while it waits. The group read sleeps until the
  bytes of the next few status packets are in the input buffer (or the deadline passes),
  then lets the SDK parse them from the buffer while the next ones arrive, so a cycle costs
  CPU for parsing, not for waiting.
- Error bytes. GroupSyncRead drops each servo's status error byte (where the alert bit is);
  the group read here calls the SDK's `readRx` per servo, which returns it.
- One missing servo fails the SDK's whole group read. Results here are per servo. The first
  failure in bus order is the likely culprit: `readRx` searching for a missing servo's packet
  swallows the packets after it, so later servos may fail only as collateral.
- Fast sync read. The SDK's parser assumes every block is present and can raise IndexError;
  the fast option parses the blocks itself, by length and ID, and reports a missing block.
- A lost port surfaces as OSError, serial.SerialException or termios.error depending on the
  call (a pty whose other end died gives termios.error from the SDK's input flush); every one
  becomes `PortLostError`.

Units stay the control table's here (raw counts); the backend converts to SI.
"""

from __future__ import annotations

import contextlib
import termios
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import dynamixel_sdk as dxl

from bt_probe.dxl import control_table as ct
from bt_probe.dxl.units import RETURN_DELAY_UNIT_S
from bt_probe.errors import RunError

OK = dxl.COMM_SUCCESS
BITS_PER_BYTE = 10  # 8N1: a start bit, 8 data bits, a stop bit
FACTORY_RETURN_DELAY_S = 250 * RETURN_DELAY_UNIT_S
STATUS_BYTES = 11  # header 4, ID, LEN 2, INST, ERR, CRC 2 (+ data)
SYNC_READ_BYTES = 14  # header 4, ID, LEN 2, INST, address 2, length 2, CRC 2 (+ one per ID)
FAST_STATUS_BYTES = 8  # header 4, ID, LEN 2, INST (+ ERR ID data CRC per servo)
WRITE_BYTES = 12  # header 4, ID, LEN 2, INST, address 2, CRC 2 (+ data)
PKT_ID = 4  # index of the ID in a packet, as the SDK's lists hold it
PKT_ERROR = 8  # index of a status packet's error byte
#: Shortest sleep while waiting for bytes (s): below this, sleeping costs more than it saves.
MIN_SLEEP_S = 2e-4
#: How many status packets a group read waits for at once before parsing them.
WAIT_BATCH = 6
#: Longest sleep while waiting for bytes (s): an emulator without wire timing answers at
#: once, not at the baud rate's pace.
MAX_SLEEP_S = 1e-3

#: The backend's data block, in the order the indirect addresses map it. Everything a cycle
#: checks comes back in one contiguous read: status first (the checks), then the tick (the
#: clock), then current, velocity and position.
BLOCK: tuple[str, ...] = (
    "hardware_error_status",
    "torque_enable",
    "bus_watchdog",
    "present_temperature",
    "present_input_voltage",
    "realtime_tick",
    "present_current",
    "present_velocity",
    "present_position",
)
BLOCK_SIZE = sum(ct.BY_NAME[name].size for name in BLOCK)
BLOCK_ADDRESS = ct.INDIRECT_DATA_BASE


def indirect_addresses() -> list[int]:
    """The control-table address each indirect data byte of `BLOCK` maps (one per byte)."""
    out: list[int] = []
    for name in BLOCK:
        it = ct.BY_NAME[name]
        out.extend(range(it.address, it.end))
    return out


_OFFSETS: dict[str, tuple[int, int, bool]] = {}
_at = 0
for _name in BLOCK:
    _it = ct.BY_NAME[_name]
    _OFFSETS[_name] = (_at, _it.size, _it.signed)
    _at += _it.size


@dataclass(frozen=True)
class Reading:
    """One servo's data block, decoded, in control-table units.

    Attributes:
        error: the status packet's error byte (bit 7: alert, bits 0..6: error number).
        hardware_error: Hardware Error Status bits.
        torque: Torque Enable.
        watchdog: Bus Watchdog (x 20 ms; 255: the watchdog expired and dropped torque).
        temperature: Present Temperature (°C).
        voltage: Present Input Voltage (V).
        tick: Realtime Tick (ms, wraps at 32768).
        current: Present Current (signed, 3.36 mA units).
        velocity: Present Velocity (signed, 0.229 rev/min units).
        position: Present Position (signed counts, 4096 per turn).
    """

    error: int
    hardware_error: int
    torque: bool
    watchdog: int
    temperature: int
    voltage: float
    tick: int
    current: int
    velocity: int
    position: int


def decode_block(data: bytes, error: int = 0) -> Reading:
    """A `Reading` from the `BLOCK_SIZE` bytes of the data block."""

    def get(name: str) -> int:
        at, size, signed = _OFFSETS[name]
        return int.from_bytes(data[at : at + size], "little", signed=signed)

    return Reading(
        error=error,
        hardware_error=get("hardware_error_status"),
        torque=get("torque_enable") == 1,
        watchdog=get("bus_watchdog"),
        temperature=get("present_temperature"),
        voltage=get("present_input_voltage") / 10.0,
        tick=get("realtime_tick"),
        current=get("present_current"),
        velocity=get("present_velocity"),
        position=get("present_position"),
    )


@dataclass(frozen=True)
class Answer:
    """What one servo gave back: a reading, or the problem (`reading` None)."""

    servo_id: int
    reading: Reading | None = None
    problem: str | None = None

    @property
    def ok(self) -> bool:
        return self.reading is not None


class PortLostError(Exception):
    """The serial port stopped working (unplugged adapter, closed pty); the text says why."""


STATUS_ERRORS = {
    1: "result fail",
    2: "instruction error",
    3: "CRC error",
    4: "data range error",
    5: "data length error",
    6: "data limit error",
    7: "access error",
}


def status_error_text(error: int) -> str:
    """The error number (bits 0..6) of a status packet's error byte, in words."""
    number = error & 0x7F
    return STATUS_ERRORS.get(number, f"error number {number}")


def _why(exc: BaseException) -> str:
    if isinstance(exc, termios.error) and len(exc.args) == 2:
        return f"[Errno {exc.args[0]}] {exc.args[1]}"
    return str(exc) or type(exc).__name__


def latency_timer(port: str) -> int | None:
    """The FTDI latency timer (ms) of a USB serial port, None where there is none (pty, ...)."""
    name = Path(port).resolve().name
    path = Path("/sys/bus/usb-serial/devices") / name / "latency_timer"
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


T = TypeVar("T")


class CountingPortHandler(dxl.PortHandler):
    """The SDK's port, counting the bytes read from it.

    The SDK's receive skips any bytes before a packet's header without a word; counting what
    it read against the length of the packet it returned tells stray bytes on the bus."""

    bytes_in = 0

    def readPort(self, length: int) -> Any:  # noqa: N802 - the SDK's name
        data = super().readPort(length)
        self.bytes_in += len(data)
        return data


def status_length(data: bytes, length: int) -> int:
    """Bytes on the wire of a status packet carrying `data` (`length` bytes): byte stuffing
    adds one byte for every FF FF FD in the parameters."""
    return STATUS_BYTES + length + bytes(data).count(b"\xff\xff\xfd")


def stray_problem(extra: int) -> str:
    return f"{extra} stray byte{'s' if extra != 1 else ''} before its status packet"


class Bus:
    """A Protocol 2.0 bus on one serial port (opened by `open`, released by `close`)."""

    def __init__(
        self,
        port: str,
        baud: int = 1_000_000,
        margin: float = 0.010,
        unicast_margin: float = 0.050,
    ) -> None:
        self.port_name = port
        self.baud = baud
        self.margin = margin
        self.unicast_margin = unicast_margin
        #: Every servo's Return Delay Time (s), as far as we know: the factory value until
        #: the backend has set it.
        self.return_delay = FACTORY_RETURN_DELAY_S
        self.ph = dxl.PacketHandler(2.0)
        self.port: Any = None
        self.lost: str | None = None

    # -- the port ----------------------------------------------------------------------------

    def open(self) -> None:
        """Open the port at `baud`; RunError "PORT: cannot open serial port: why" if not."""
        handler = CountingPortHandler(self.port_name)
        if handler.getCFlagBaud(self.baud) <= 0:
            raise RunError(
                f"{self.port_name}: baud rate {self.baud} is not one the SDK can set "
                "(1000000, 2000000, 3000000, 4000000, ...)"
            )
        try:
            opened = handler.setBaudRate(self.baud)
        except (OSError, termios.error, ValueError) as exc:
            raise RunError(f"{self.port_name}: cannot open serial port: {_why(exc)}") from None
        if not opened:
            raise RunError(f"{self.port_name}: cannot open serial port: setup failed")
        self.port = handler

    def close(self) -> None:
        """Close the port; idempotent, and quiet about a port that is already gone."""
        port, self.port = self.port, None
        if port is not None and port.ser is not None:
            with contextlib.suppress(Exception):
                port.closePort()

    def byte_time(self, n: int) -> float:
        """Seconds `n` bytes take on the wire at the bus's baud rate."""
        return n * BITS_PER_BYTE / self.baud

    def _io(self, fn: Callable[..., T], *args: Any) -> T:
        """Call into the SDK; a failing port becomes PortLostError (and stays lost)."""
        if self.lost is not None:
            raise PortLostError(self.lost)
        if self.port is None:
            raise PortLostError("port not open")
        try:
            return fn(*args)
        except (OSError, termios.error) as exc:
            self.lost = _why(exc)
            self.port.is_using = False
            raise PortLostError(self.lost) from exc

    def reset(self) -> None:
        """Forget a half-done exchange (an interrupt inside the SDK leaves the port 'in use')."""
        if self.port is not None:
            self.port.is_using = False

    def _wait_for(self, nbytes: int, deadline: float) -> None:
        """Sleep until `nbytes` are in the input buffer or `deadline` (perf_counter) passes."""
        ser = self.port.ser
        while True:
            have = ser.in_waiting
            if have >= nbytes:
                return
            left = deadline - time.perf_counter()
            if left <= 0:
                return
            chunk = min(MAX_SLEEP_S, max(MIN_SLEEP_S, self.byte_time(nbytes - have)))
            time.sleep(min(left, chunk))

    def _arm(self, deadline: float) -> None:
        """Give the SDK's next receive the time left until `deadline`."""
        left_ms = max(0.0, (deadline - time.perf_counter()) * 1000.0)
        self.port.setPacketTimeoutMillis(left_ms)

    def _problem(self, result: int) -> str:
        if result == dxl.COMM_RX_TIMEOUT:
            return "no answer"
        if result == dxl.COMM_RX_CORRUPT:
            return "corrupt status packet (bad CRC or framing)"
        return self.ph.getTxRxResult(result).strip("[]") or f"SDK result {result}"

    def _unicast_deadline(
        self, out_bytes: int, back_bytes: int, margin: float | None = None
    ) -> float:
        wire = self.byte_time(out_bytes + back_bytes)
        margin = self.unicast_margin if margin is None else margin
        return time.perf_counter() + wire + self.return_delay + margin

    def _receive(self, servo_id: int, deadline: float) -> tuple[list[int] | None, int, int]:
        """The next status packet from `servo_id` before `deadline`: (packet, result, error)."""
        self._arm(deadline)
        while True:
            rx, result = self.ph.rxPacket(self.port, False)
            if result != OK or rx[PKT_ID] == servo_id:
                break
        if result != OK:
            return None, result, 0
        return rx, result, rx[PKT_ERROR]

    # -- unicast -----------------------------------------------------------------------------

    def ping(self, servo_id: int) -> tuple[int | None, int | None, str | None]:
        """(model number, firmware version, problem): PING with our timeout."""

        def go() -> tuple[int | None, int | None, str | None]:
            pkt = [0] * 10
            pkt[4], pkt[5], pkt[6], pkt[7] = servo_id, 3, 0, dxl.INST_PING
            result = self.ph.txPacket(self.port, pkt)
            if result != OK:
                self.port.is_using = False
                return None, None, self._problem(result)
            rx, result, error = self._receive(servo_id, self._unicast_deadline(10, 14))
            if rx is None:
                return None, None, self._problem(result)
            if error & 0x7F:
                return None, None, f"status error: {status_error_text(error)}"
            return rx[9] | rx[10] << 8, rx[11], None

        return self._io(go)

    def read(
        self,
        servo_id: int,
        address: int,
        length: int,
        patience: float = 0.0,
        margin: float | None = None,
    ) -> tuple[bytes | None, int, str | None]:
        """(data, error byte, problem) of a READ with our timeout (`margin`: None for
        `unicast_margin`).

        `patience` > 0: after a timeout, wait this long more for the answer, so a late answer
        is told from none at all (the problem then says how late it came).
        """

        def go() -> tuple[bytes | None, int, str | None]:
            sent = time.perf_counter()
            result = self.ph.readTx(self.port, servo_id, address, length)
            if result != OK:
                self.port.is_using = False
                return None, 0, self._problem(result)
            deadline = self._unicast_deadline(14, STATUS_BYTES + length, margin)
            before = self.port.bytes_in
            rx, result, error = self._receive(servo_id, deadline)
            if rx is None and result == dxl.COMM_RX_TIMEOUT and patience > 0:
                timeout_ms = (deadline - sent) * 1000.0
                rx, result, error = self._receive(servo_id, time.perf_counter() + patience)
                if rx is not None:
                    late_ms = (time.perf_counter() - sent) * 1000.0
                    why = f"{late_ms:.0f} ms after the read; timeout {timeout_ms:.1f} ms"
                    return None, error, f"late answer ({why})"
            if rx is None:
                return None, 0, self._problem(result)
            data = bytes(rx[9 : 9 + length])
            extra = self.port.bytes_in - before - status_length(data, length)
            if extra > 0:
                return None, error, stray_problem(extra)
            if error & 0x7F:
                return data, error, f"status error: {status_error_text(error)}"
            if len(data) < length:
                return None, error, f"short status packet ({len(data)} of {length} bytes)"
            return data, error, None

        return self._io(go)

    def read_item(self, servo_id: int, name: str) -> tuple[int | None, int, str | None]:
        """(value, error byte, problem) of one control-table item."""
        it = ct.BY_NAME[name]
        data, error, problem = self.read(servo_id, it.address, it.size)
        if data is None or problem is not None:
            return None, error, problem
        return int.from_bytes(data, "little", signed=it.signed), error, None

    def write(self, servo_id: int, address: int, data: bytes, answer: bool = True) -> str | None:
        """WRITE `data` at `address`; the problem (None when answered without error).

        `answer` False sends only (a broadcast, or a write that may change Status Return
        Level); the result is then unknown and None is returned.
        """

        def go() -> str | None:
            result = self.ph.writeTxOnly(self.port, servo_id, address, len(data), list(data))
            if result != OK:
                return self._problem(result)
            if not answer or servo_id == dxl.BROADCAST_ID:
                return None
            deadline = self._unicast_deadline(WRITE_BYTES + len(data), STATUS_BYTES)
            rx, result, error = self._receive(servo_id, deadline)
            if rx is None:
                return self._problem(result)
            if error & 0x7F:
                return f"status error: {status_error_text(error)}"
            return None

        return self._io(go)

    def write_item(self, servo_id: int, name: str, value: int, answer: bool = True) -> str | None:
        """WRITE one control-table item by name."""
        it = ct.BY_NAME[name]
        return self.write(servo_id, it.address, _le(value, it.size, it.signed), answer)

    # -- group -------------------------------------------------------------------------------

    def sync_write(self, name: str, values: Mapping[int, int]) -> str | None:
        """One SYNC_WRITE of item `name` for every servo in `values` (no answer comes back)."""
        it = ct.BY_NAME[name]
        param: list[int] = []
        for servo_id, value in values.items():
            param.append(servo_id)
            param.extend(_le(value, it.size, it.signed))

        def go() -> str | None:
            result = self.ph.syncWriteTxOnly(self.port, it.address, it.size, param, len(param))
            if result != OK:
                self.port.is_using = False
                return self._problem(result)
            return None

        return self._io(go)

    def group_read(
        self,
        ids: Iterable[int],
        address: int,
        length: int,
        fast: bool = False,
        margin: float | None = None,
    ) -> dict[int, Answer]:
        """One SYNC_READ (or FAST_SYNC_READ) of `length` bytes at `address`, per servo.

        `margin`: the time allowed beyond the wire time (None: `margin`)."""
        ids = list(ids)
        margin = self.margin if margin is None else margin
        read = self._fast_read if fast else self._sync_read
        return self._io(read, ids, address, length, margin)

    def _send_sync_read(
        self, ids: list[int], address: int, length: int, fast: bool, margin: float
    ) -> float | dict[int, Answer]:
        """Send a SYNC_READ (or FAST_SYNC_READ): the deadline (perf_counter) for all its
        answers, or every servo's failed Answer when it could not be sent."""
        n = len(ids)
        result = self.ph.syncReadTx(self.port, address, length, ids, n, fast)
        if result != OK:
            self.port.is_using = False
            what = "fast sync read" if fast else "sync read"
            problem = f"{what} not sent: {self._problem(result)}"
            return {sid: Answer(sid, problem=problem) for sid in ids}
        if fast:  # one status packet for all, one return delay
            back, delays = FAST_STATUS_BYTES + n * (length + 4), 1
        else:
            back, delays = n * (STATUS_BYTES + length), n
        wire = self.byte_time(SYNC_READ_BYTES + n + back)
        return time.perf_counter() + wire + delays * self.return_delay + margin

    def _sync_read(
        self, ids: list[int], address: int, length: int, margin: float
    ) -> dict[int, Answer]:
        n = len(ids)
        sent = self._send_sync_read(ids, address, length, False, margin)
        if isinstance(sent, dict):
            return sent
        deadline = sent
        out: dict[int, Answer] = {}
        per = STATUS_BYTES + length
        for k, sid in enumerate(ids):
            # when this servo's packet is not in yet, sleep until a batch of packets is (or
            # the deadline), then let the SDK parse them while the next ones arrive: the SDK
            # would spin meanwhile, and one wake-up per packet costs more than it saves
            if self.port.ser.in_waiting < per:
                self._wait_for(min(WAIT_BATCH, n - k) * per, deadline)
            self._arm(deadline)
            before = self.port.bytes_in
            data, result, error = self.ph.readRx(self.port, sid, length)
            extra = self.port.bytes_in - before - status_length(bytes(data), length)
            if result != OK:
                out[sid] = Answer(sid, problem=self._problem(result))
            elif extra > 0:
                out[sid] = Answer(sid, problem=stray_problem(extra))
            elif error & 0x7F:
                out[sid] = Answer(sid, problem=f"status error: {status_error_text(error)}")
            elif len(data) < length:
                out[sid] = Answer(sid, problem=f"short status packet ({len(data)} of {length})")
            else:
                out[sid] = Answer(sid, reading=decode_block(bytes(data), error))
        return out

    def _fast_read(
        self, ids: list[int], address: int, length: int, margin: float
    ) -> dict[int, Answer]:
        sent = self._send_sync_read(ids, address, length, True, margin)
        if isinstance(sent, dict):
            return sent
        deadline = sent
        self._wait_for(FAST_STATUS_BYTES + len(ids) * (length + 4), deadline)
        self._arm(deadline)
        while True:
            rx, result = self.ph.rxPacket(self.port, True)
            if result != OK or rx[4] == dxl.BROADCAST_ID:
                break
        if result != OK:
            problem = f"fast sync read: {self._problem(result)}"
            return {sid: Answer(sid, problem=problem) for sid in ids}
        blocks: dict[int, Answer] = {}
        try:  # blocks ERR ID DATA CRC from PKT_PARAMETER0 (8) to the packet's own CRC
            at = 8
            while at + length + 4 <= len(rx):
                error, sid = rx[at], rx[at + 1]
                data = bytes(rx[at + 2 : at + 2 + length])
                if error & 0x7F:
                    blocks[sid] = Answer(sid, problem=f"status error: {status_error_text(error)}")
                else:
                    blocks[sid] = Answer(sid, reading=decode_block(data, error))
                at += length + 4
        except IndexError:  # a malformed packet: what was parsed stands, the rest is missing
            pass
        missing = "missing from the fast sync read"
        return {sid: blocks.get(sid, Answer(sid, problem=missing)) for sid in ids}

    def keepalive(self) -> None:
        """A broadcast WRITE of LED = 0 (no answer): every servo hears an instruction, so
        its bus watchdog restarts, and nothing moves (not even a physics-coupled emulator,
        which advances on goal writes only)."""
        self.write_item(dxl.BROADCAST_ID, "led", 0, answer=False)

    def drain(
        self,
        quiet: float,
        limit: float,
        keepalive_every: float | None = None,
    ) -> None:
        """Discard input until none has arrived for `quiet` s (at most `limit` s in all).

        `keepalive_every`: send `keepalive` that often meanwhile (the input is being thrown
        away, so the flush the SDK does before sending loses nothing).
        """

        def go() -> None:
            ser = self.port.ser
            start = last = fed = time.perf_counter()
            while True:
                now = time.perf_counter()
                waiting = ser.in_waiting
                if waiting:
                    ser.read(waiting)
                    last = now
                elif now - last >= quiet or now - start >= limit:
                    return
                if keepalive_every is not None and now - fed >= keepalive_every:
                    self.keepalive()
                    fed = now
                time.sleep(MIN_SLEEP_S * 2)

        self._io(go)


def _le(value: int, size: int, signed: bool) -> bytes:
    """`value` as `size` little-endian bytes (two's complement when `signed`)."""
    return int(value).to_bytes(size, "little", signed=signed)
