"""Shared by the servo tests: the emulator as a subprocess, and a plain dynamixel_sdk client.

The emulator runs in its own process (`python -m bt_probe.dxl.emulator`): the SDK busy-waits
and would fight an in-process emulator thread for the GIL. The client uses only the SDK (and
pyserial through it), so what it reads back is what the servos hold, seen as a user would.
"""

from __future__ import annotations

import contextlib
import select
import subprocess
import sys
from collections.abc import Iterator

import dynamixel_sdk as dxl
import pytest

IDS = [10 * leg + j for leg in range(1, 7) for j in range(1, 6)]
"""The hexapod's servo IDs: 10 * leg number + joint number."""


def signed(value: int, size: int) -> int:
    """An unsigned `size`-byte value as the signed integer it encodes."""
    bits = 8 * size
    return value - (1 << bits) if value >> (bits - 1) else value


def start_emulator(*args: str, timeout: float = 60.0) -> tuple[subprocess.Popen, str]:
    """Start the emulator for the hexapod with `args`; (process, pty path).

    `timeout`: how long it may take to print the path (physics mode builds a simulation
    first).
    """
    cmd = [sys.executable, "-m", "bt_probe", "emulate", "--robot", "hexapod", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    if not ready:
        proc.kill()
        pytest.fail("emulator did not print its pty path")
    path = proc.stdout.readline().strip()
    if not path.startswith("/dev/"):
        proc.kill()
        pytest.fail(f"emulator said {path!r}: {proc.stderr.read()}")
    return proc, path


def stop_emulator(proc: subprocess.Popen) -> int:
    """SIGTERM, then SIGKILL after 5 s; the exit code (-9 when it had to be killed)."""
    if proc.poll() is not None:
        return proc.returncode
    proc.terminate()
    try:
        return proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -9


@contextlib.contextmanager
def emulator(*args: str) -> Iterator[tuple[subprocess.Popen, str]]:
    """An emulator for the duration of a `with` block: (process, pty path)."""
    proc, path = start_emulator(*args)
    try:
        yield proc, path
    finally:
        stop_emulator(proc)


class _SlackPort(dxl.PortHandler):
    """The SDK's port with `slack_ms` added to every packet timeout it sets itself."""

    def __init__(self, path: str, slack_ms: float) -> None:
        super().__init__(path)
        self.slack_ms = slack_ms

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 - the SDK's name
        super().setPacketTimeout(packet_length)
        self.packet_timeout += self.slack_ms


class Client:
    """An SDK port and packet handler on one emulator.

    `slack_ms`: added to the SDK's packet timeouts, for an emulator that answers slowly
    (physics mode steps its simulation before it answers).
    """

    def __init__(self, path: str, slack_ms: float = 0.0) -> None:
        self.port = _SlackPort(path, slack_ms) if slack_ms else dxl.PortHandler(path)
        assert self.port.openPort() and self.port.setBaudRate(1_000_000)
        self.ph = dxl.PacketHandler(2.0)

    def read(self, sid: int, addr: int, size: int):
        fn = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx, 4: self.ph.read4ByteTxRx}
        return fn[size](self.port, sid, addr)

    def write(self, sid: int, addr: int, size: int, value: int):
        fn = {1: self.ph.write1ByteTxRx, 2: self.ph.write2ByteTxRx, 4: self.ph.write4ByteTxRx}
        return fn[size](self.port, sid, addr, value & ((1 << (8 * size)) - 1))

    def close(self) -> None:
        self.port.closePort()
