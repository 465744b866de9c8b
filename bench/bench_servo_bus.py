"""Time the servo backend's bus cycle against the wire time of the same packets.

Run ``python bench/bench_servo_bus.py [--cycles 300]`` from the repository root. For each baud
rate (1 Mbps and 4 Mbps) it starts the emulator with ``--wire-timing --baud B`` (each answer
is delayed by its bytes at the baud rate plus Return Delay Time, as on a real bus), brings a
`ServoBackend` up on it (30 servos, return delay 0) and measures, for SYNC_READ and for
FAST_SYNC_READ (``fast_read=True``):

- (a) the backend's cycle, `step()` unpaced (`pace=False`): one SYNC_WRITE of 30 goal
  positions and one group read of the 18-byte data block of 30 servos, with every check: its
  mean wall time (`last_bus_s`: write + read) and its CPU time (``time.process_time`` around
  `step()`, this process only; the emulator runs in its own);
- (b) a baseline: the same exchange with the SDK's own GroupSyncWrite + GroupSyncRead
  (``txRxPacket``, or ``fastSyncRead``) on the same port, which busy-waits with its own
  timeouts, the way the SDK's examples drive a bus;
- (the backend runs with a 50 ms timeout margin, `MARGIN_S`: the emulator sleeps for every
  answer, and on a loaded machine each sleep can overshoot; a bench measures, it must not
  stop on a timeout);
- the theoretical bus time of the same packets: every byte on the wire, stuffing included,
  built with `bt_probe.dxl.protocol` from the values actually sent and read (10 bits per
  byte), plus the servos' return delays (0 here); and the ratios (a) / theoretical and
  (a) / (b) for CPU.

The emulator answers in Python, so the ratio over the wire time includes its processing and
the pty; on a real bus with a 1 ms FTDI latency timer the excess is USB latency instead. It
writes ``bench/results/servo_bus.json`` and prints a table. A bench never asserts times;
compare figures only between runs on the same machine, and mind the load averages recorded.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import dynamixel_sdk as dxl
from bench_common import machine, write_result

from bt_probe.backends.servo import ServoBackend
from bt_probe.backends.servo_bus import BITS_PER_BYTE, BLOCK, BLOCK_ADDRESS, BLOCK_SIZE, Reading
from bt_probe.dxl import control_table as ct
from bt_probe.dxl import protocol as p
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import load_robot
from bt_probe.model.testbed import load_testbed
from bt_probe.robot.facade import Robot
from bt_probe.walk.gait import initial_stance

ROOT = Path(__file__).resolve().parents[1]
BAUDS = (1_000_000, 4_000_000)
#: The backend's timeout margin here: an emulator that sleeps per answer on a loaded machine
#: can be late by more than the default 10 ms, and a bench measures, it does not fault.
MARGIN_S = 0.05


def start_emulator(baud: int) -> tuple[subprocess.Popen, str]:
    cmd = [sys.executable, "-m", "bt_probe", "emulate", "--robot", "hexapod"]
    cmd += ["--wire-timing", "--baud", str(baud)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    path = proc.stdout.readline().strip()
    if not path.startswith("/dev/"):
        proc.kill()
        raise SystemExit(f"emulator did not start: {path!r}")
    return proc, path


def block_bytes(r: Reading) -> bytes:
    """The data block as the servo sent it (for the wire-time count)."""
    values = {
        "hardware_error_status": r.hardware_error,
        "torque_enable": int(r.torque),
        "bus_watchdog": r.watchdog,
        "present_temperature": r.temperature,
        "present_input_voltage": round(r.voltage * 10),
        "realtime_tick": r.tick,
        "present_current": r.current,
        "present_velocity": r.velocity,
        "present_position": r.position,
    }
    out = b""
    for name in BLOCK:
        it = ct.BY_NAME[name]
        out += int(values[name]).to_bytes(it.size, "little", signed=it.signed)
    return out


def wire_bytes(goals: dict[int, int], readings: dict[int, Reading], fast: bool) -> int:
    """Bytes on the wire of one cycle: the goal SYNC_WRITE, the read and its answers."""
    ids = list(goals)
    write = b"".join(bytes([s]) + goals[s].to_bytes(4, "little", signed=True) for s in ids)
    head = BLOCK_ADDRESS.to_bytes(2, "little") + BLOCK_SIZE.to_bytes(2, "little")
    n = len(p.instruction_packet(p.BROADCAST_ID, p.SYNC_WRITE, _goal_head() + write))
    inst = p.FAST_SYNC_READ if fast else p.SYNC_READ
    n += len(p.instruction_packet(p.BROADCAST_ID, inst, head + bytes(ids)))
    if fast:  # one status packet: ERR ID DATA CRC per servo, the last CRC the packet's
        body = b"".join(
            bytes([0, s]) + block_bytes(readings[s]) + (b"\0\0" if k < len(ids) - 1 else b"")
            for k, s in enumerate(ids)
        )
        n += len(p.frame(p.BROADCAST_ID, p.STATUS, body))
    else:
        n += sum(len(p.status_packet(s, 0, block_bytes(readings[s]))) for s in ids)
    return n


def _goal_head() -> bytes:
    return (116).to_bytes(2, "little") + (4).to_bytes(2, "little")


def standing_backend(path: str, baud: int, fast: bool) -> tuple[ServoBackend, Robot]:
    """A backend brought up on the emulator, in the flat testbed's start pose."""
    desc = load_robot("hexapod")
    testbed = load_testbed("flat")
    body = Pose(testbed.start_x, testbed.start_y, desc.stance.body_height, testbed.start_yaw)
    feet = initial_stance(desc, body.xy, body.yaw, desc.gait.default, desc.gait.stance)
    backend = ServoBackend(
        path,
        baud=baud,
        fast_read=fast,
        pace=False,
        soft_start_time=0.2,
        hold_time=0.05,
        timeout_margin=MARGIN_S,
    )
    robot = Robot(desc, backend)
    robot.start(body, feet)
    return backend, robot


def time_backend(backend: ServoBackend, robot: Robot, cycles: int, fast: bool) -> dict[str, Any]:
    robot.apply()
    wall, cpu, wire = [], [], []
    for _ in range(cycles):
        c0 = time.process_time()
        backend.step()
        cpu.append(time.process_time() - c0)
        wall.append(backend.last_bus_s)
        wire.append(wire_bytes(backend._goals, backend._readings, fast))
    return {
        "cycle_ms_mean": 1000 * statistics.fmean(wall),
        "cycle_ms_median": 1000 * statistics.median(wall),
        "cycle_ms_max": 1000 * max(wall),
        "cpu_ms_per_cycle": 1000 * statistics.fmean(cpu),
        "wire_bytes_per_cycle": statistics.fmean(wire),
        "retries": backend.stats["retries"],
    }


def time_sdk(backend: ServoBackend, cycles: int, fast: bool) -> dict[str, Any]:
    """The SDK's own GroupSyncWrite + GroupSyncRead on the backend's port (busy-waits)."""
    port, ph = backend.bus.port, backend.bus.ph
    goals = dict(backend._goals)
    sw = dxl.GroupSyncWrite(port, ph, 116, 4)
    for sid, raw in goals.items():
        sw.addParam(sid, list(raw.to_bytes(4, "little", signed=True)))
    sr = dxl.GroupSyncRead(port, ph, BLOCK_ADDRESS, BLOCK_SIZE)
    for sid in goals:
        sr.addParam(sid)
    wall, cpu, failed = [], [], 0
    for _ in range(cycles):
        c0, t0 = time.process_time(), time.perf_counter()
        sw.txPacket()
        try:
            result = sr.fastSyncRead() if fast else sr.txRxPacket()
        except IndexError:  # the SDK's fast parser on a short packet
            result = -1
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        failed += result != dxl.COMM_SUCCESS
    return {
        "cycle_ms_mean": 1000 * statistics.fmean(wall),
        "cpu_ms_per_cycle": 1000 * statistics.fmean(cpu),
        "failed": failed,
    }


def measure(baud: int, fast: bool, cycles: int) -> dict[str, Any]:
    proc, path = start_emulator(baud)
    try:
        backend, robot = standing_backend(path, baud, fast)
        try:
            ours = time_backend(backend, robot, cycles, fast)
            sdk = time_sdk(backend, cycles, fast)
            backend.step()  # the watchdog is fed again after the SDK loop
        finally:
            backend.close()
    finally:
        proc.terminate()
        proc.wait(5)
    theory_ms = 1000 * ours["wire_bytes_per_cycle"] * BITS_PER_BYTE / baud
    return {
        "baud": baud,
        "read": "fast_sync_read" if fast else "sync_read",
        "servos": 30,
        "cycles": cycles,
        "theoretical_bus_ms": theory_ms,
        "backend": ours,
        "sdk_baseline": sdk,
        "ratio_backend_over_theory": ours["cycle_ms_mean"] / theory_ms,
        "ratio_sdk_over_theory": sdk["cycle_ms_mean"] / theory_ms,
        "ratio_cpu_backend_over_sdk": ours["cpu_ms_per_cycle"] / sdk["cpu_ms_per_cycle"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=300, help="bus cycles per measurement")
    args = ap.parse_args()
    load_before = os.getloadavg()
    rows = [measure(baud, fast, args.cycles) for baud in BAUDS for fast in (False, True)]
    result = {
        "bench": "servo_bus",
        "rows": rows,
        "machine": machine(load_before, dynamixel_sdk=_version("dynamixel-sdk")),
    }
    out = write_result("servo_bus", _rounded(result))
    print(f"{'baud':>8} {'read':>15} {'wire ms':>8} {'cycle ms':>9} {'ratio':>6} "
          f"{'cpu ms':>7} {'sdk ms':>7} {'sdk cpu':>8}")  # fmt: skip
    for r in rows:
        b, s = r["backend"], r["sdk_baseline"]
        print(
            f"{r['baud']:>8} {r['read']:>15} {r['theoretical_bus_ms']:>8.2f} "
            f"{b['cycle_ms_mean']:>9.2f} {r['ratio_backend_over_theory']:>6.2f} "
            f"{b['cpu_ms_per_cycle']:>7.2f} {s['cycle_ms_mean']:>7.2f} "
            f"{s['cpu_ms_per_cycle']:>8.2f}"
        )
    print(f"wrote {out}")


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def _rounded(x: Any) -> Any:
    if isinstance(x, float):
        return round(x, 4)
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    return x


if __name__ == "__main__":
    main()
