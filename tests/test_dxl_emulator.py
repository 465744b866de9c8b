"""The Protocol 2.0 servo emulator, driven by the real dynamixel_sdk alone; protocol unit tests.

Each bus runs as its own process (`python -m bt_probe.dxl.emulator`, started by
`dxl_helpers`), one per fixture scope: the SDK busy-waits and would fight an in-process
emulator thread for the GIL. The client side of the conformance tests uses only dynamixel_sdk
(and pyserial through it).
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

dxl = pytest.importorskip("dynamixel_sdk")

from dxl_helpers import Client  # noqa: E402
from dxl_helpers import signed as _signed  # noqa: E402
from dxl_helpers import start_emulator as _start  # noqa: E402
from dxl_helpers import stop_emulator as _stop  # noqa: E402

from bt_probe.dxl import control_table as ct  # noqa: E402
from bt_probe.dxl import protocol as p  # noqa: E402
from bt_probe.dxl.emulator import Fault, FaultSpecError, ServoBus  # noqa: E402

IDS = [10 * leg + j for leg in range(1, 7) for j in range(1, 6)]
OK = dxl.COMM_SUCCESS


# ------------------------------------------------------------------ protocol unit tests


def test_crc_known_vectors_from_the_emanual():
    # PING to ID 1, and ID 1's answer (model 1030, firmware 0x26), from the Protocol 2.0 page
    assert p.instruction_packet(1, p.PING) == bytes.fromhex("FFFFFD0001030001194E")
    assert p.status_packet(1, 0, bytes([0x06, 0x04, 0x26])) == bytes.fromhex(
        "FFFFFD0001070055000604 26655D".replace(" ", "")
    )
    assert p.crc16(b"") == 0


@given(st.binary(max_size=300))
def test_crc_matches_the_sdk(data):
    assert p.crc16(data) == dxl.Protocol2PacketHandler().updateCRC(0, list(data), len(data))


def test_stuffing_example():
    assert p.stuff(b"\xff\xff\xfd") == b"\xff\xff\xfd\xfd"
    assert p.stuff(b"\xff\xff\xff\xfd\x00") == b"\xff\xff\xff\xfd\xfd\x00"
    assert p.stuff(b"\xff\xfd\xff\xff") == b"\xff\xfd\xff\xff"


_STUFFY = st.lists(st.sampled_from([0xFF, 0xFD, 0x00, 0x55]), max_size=60).map(bytes)


@given(st.one_of(_STUFFY, st.binary(max_size=200)))
def test_stuffing_round_trips_and_hides_the_header(data):
    stuffed = p.stuff(data)
    assert p.unstuff(stuffed) == data
    # every FF FF FD on the wire is followed by the stuffing FD: no header inside a payload
    at = stuffed.find(b"\xff\xff\xfd")
    while at >= 0:
        assert stuffed[at + 3 : at + 4] == b"\xfd"
        at = stuffed.find(b"\xff\xff\xfd", at + 4)


@given(st.integers(0, 252), st.sampled_from([p.WRITE, p.SYNC_WRITE]), _STUFFY)
def test_framing_matches_the_sdk(pid, inst, params):
    """Our framed packet equals what the SDK's txPacket would put on the wire."""
    n = len(params)
    pkt = [0xFF, 0xFF, 0xFD, 0x00, pid, (n + 3) & 0xFF, (n + 3) >> 8, inst, *params, 0, 0]
    ph = dxl.Protocol2PacketHandler()
    pkt = ph.addStuffing(pkt)
    total = (pkt[5] | pkt[6] << 8) + 7
    crc = ph.updateCRC(0, pkt, total - 2)
    pkt[total - 2 : total] = [crc & 0xFF, crc >> 8]
    assert p.instruction_packet(pid, inst, params) == bytes(pkt[:total])
    assert p.parse_one(bytes(pkt[:total])) == p.Packet(pid, inst, params)


@given(st.lists(st.tuples(st.integers(0, 253), _STUFFY), max_size=5), st.binary(max_size=20))
def test_parser_resynchronises_and_waits_for_partial_packets(packets, noise):
    noise = noise.replace(b"\xff", b"\x00")  # noise that cannot open a header by itself
    stream = b""
    for pid, params in packets:
        stream += noise + p.instruction_packet(pid, p.WRITE, params)
    bad = bytearray(p.instruction_packet(7, p.PING))
    bad[-1] ^= 0xFF
    stream += bytes(bad) + p.instruction_packet(9, p.PING)
    parser = p.PacketParser()
    got = []
    for k in range(0, len(stream), 3):
        got += parser.feed(stream[k : k + 3])
    want = [p.Packet(pid, p.WRITE, params) for pid, params in packets]
    assert got == [*want, p.CrcMismatch(7, p.PING), p.Packet(9, p.PING, b"")]
    assert parser.pending == 0


def test_fault_grammar():
    f = Fault.parse("id=12:silent@t=3")
    assert (f.kind, f.ids, f.t, f.p) == ("silent", frozenset({12}), 3.0, 1.0)
    f = Fault.parse("id=5,6:hw=overload+voltage@t=2")
    assert f.value == ct.HW_OVERLOAD | ct.HW_INPUT_VOLTAGE and f.ids == frozenset({5, 6})
    f = Fault.parse("crc@p=0.1")
    assert f.ids is None and f.p == 0.1 and f.hits(None) and f.hits(40)
    f = Fault.parse("late=20@p=0.5,t=1,until=4")
    assert (f.value, f.p, f.t, f.until) == (20.0, 0.5, 1.0, 4.0)
    assert f.active(2.0) and not f.active(0.5) and not f.active(4.0)
    for bad in (
        "id=x:silent",
        "boom",
        "hw",
        "hw=melted",
        "late",
        "silent=3",
        "silent@p=0.5",
        "crc@p=2",
        "crc@q=1",
        "crc@t",
        "ID=3:silent",
    ):
        with pytest.raises(FaultSpecError, match="fault"):
            Fault.parse(bad)


def test_control_table_layout():
    assert ct.BY_NAME["model_number"].address == 0 and ct.default_table()[0:2] == b"\x41\x01"
    assert ct.BY_NAME["goal_position"].address == 116 and ct.BY_NAME["goal_position"].size == 4
    assert ct.BY_NAME["present_position"].address == 132
    assert ct.BY_NAME["present_temperature"].address == 146
    assert ct.BY_NAME["indirect_address_28"].address == 222
    assert ct.BY_NAME["indirect_data_28"].address == 251
    mem = ct.default_table()
    assert ct.check_write(mem, 132, b"\x00\x00\x00\x00") == p.ERR_ACCESS
    assert ct.check_write(mem, 64, b"\x02") == p.ERR_DATA_RANGE
    assert ct.check_write(mem, 7, b"\x05") == 0
    mem[64] = 1
    assert ct.check_write(mem, 7, b"\x05") == p.ERR_ACCESS


def test_bus_in_process_reboot_and_fast_sync_read():
    bus = ServoBus([1, 2, 3], ["id=2:hw=overload"])
    out = bus.feed(p.instruction_packet(2, p.PING))
    assert p.parse_one(out[0][1]).params[0] & p.ERR_ALERT
    out = bus.feed(p.instruction_packet(2, p.REBOOT))
    assert p.parse_one(out[0][1]).params[0] & p.ERR_ALERT  # answered before the restart
    out = bus.feed(p.instruction_packet(2, p.PING))
    assert p.parse_one(out[0][1]).params[0] == 0
    fast = bus.feed(
        p.instruction_packet(p.BROADCAST_ID, p.FAST_SYNC_READ, b"\x00\x00\x02\x00\x01\x03")
    )
    ((sid, raw),) = fast
    pkt = p.parse_one(raw)
    assert sid is None and pkt.id == p.BROADCAST_ID
    assert pkt.params[:4] == bytes([0, 1, 0x41, 0x01]) and pkt.params[6:10] == bytes(
        [0, 3, 0x41, 1]
    )


# ------------------------------------------------------------------ the emulator process


@pytest.fixture(scope="module")
def bus():
    proc, path = _start()
    client = Client(path)
    yield client
    client.port.closePort()
    assert _stop(proc) == 0  # SIGTERM ends it cleanly


FAULTS = [
    "id=12:silent",
    "id=13:hw=overload",
    "id=14:crc",
    "id=15:freeze",
    "id=21:load=336",
    "id=22:stray",
    "id=23:late=60",
    "id=24:drop",
    "id=25:hw=voltage",
    "id=31:drop@p=0.5",
    "id=32:silent@t=1.5",
]


@pytest.fixture(scope="module")
def faulty():
    args = [a for spec in FAULTS for a in ("--fault", spec)]
    proc, path = _start(*args, "--load", "0", "--seed", "3")
    client = Client(path)
    yield client
    client.port.closePort()
    assert _stop(proc) == 0


def test_ping_every_servo_model_321(bus):
    for sid in IDS:
        model, res, err = bus.ph.ping(bus.port, sid)
        assert (model, res, err) == (321, OK, 0), sid
    assert bus.ph.ping(bus.port, 99)[1] == dxl.COMM_RX_TIMEOUT


def test_broadcast_ping_finds_30_servos(bus):
    found, res = bus.ph.broadcastPing(bus.port)
    assert res == OK and sorted(found) == IDS and all(v[0] == 321 for v in found.values())


def test_read_write_1_2_4_bytes(bus):
    assert bus.read(11, 0, 2) == (321, OK, 0)
    assert bus.read(11, 9, 1) == (250, OK, 0)  # return delay default
    assert bus.write(11, 65, 1, 1) == (OK, 0)
    assert bus.read(11, 65, 1) == (1, OK, 0)
    assert bus.write(11, 102, 2, -100) == (OK, 0)
    value, res, _ = bus.read(11, 102, 2)
    assert res == OK and _signed(value, 2) == -100
    assert bus.write(11, 112, 4, 1234) == (OK, 0)
    assert bus.read(11, 112, 4) == (1234, OK, 0)
    assert bus.read(11, 144, 2) == (120, OK, 0) and bus.read(11, 146, 1)[0] == 30


def test_access_and_range_errors(bus):
    assert bus.write(12, 132, 4, 0) == (OK, p.ERR_ACCESS)  # read-only
    assert bus.write(12, 0, 2, 1) == (OK, p.ERR_ACCESS)
    assert bus.write(12, 64, 1, 2) == (OK, p.ERR_DATA_RANGE)
    assert bus.write(12, 11, 1, 2) == (OK, p.ERR_DATA_RANGE)  # no operating mode 2
    assert bus.write(12, 116, 4, 5000) == (OK, p.ERR_DATA_LIMIT)  # past max position limit
    assert bus.write(12, 9, 1, 0) == (OK, 0)  # EEPROM while torque off
    assert bus.write(12, 64, 1, 1) == (OK, 0)
    assert bus.write(12, 9, 1, 100) == (OK, p.ERR_ACCESS)  # EEPROM while torque on
    assert bus.read(12, 9, 1) == (0, OK, 0)
    assert bus.write(12, 64, 1, 0) == (OK, 0)
    _, res, err = bus.ph.readTxRx(bus.port, 12, 250, 4)  # past the table
    assert (res, err) == (OK, p.ERR_ACCESS)


def test_sync_write_and_sync_read_30_servos(bus):
    sw = dxl.GroupSyncWrite(bus.port, bus.ph, 116, 4)
    for k, sid in enumerate(IDS):
        assert sw.addParam(sid, list((1000 + 10 * k).to_bytes(4, "little")))
    assert sw.txPacket() == OK
    sr = dxl.GroupSyncRead(bus.port, bus.ph, 116, 4)
    for sid in IDS:
        sr.addParam(sid)
    assert sr.txRxPacket() == OK
    assert [sr.getData(sid, 116, 4) for sid in IDS] == [1000 + 10 * k for k in range(30)]


def test_fast_sync_read_30_servos(bus):
    sw = dxl.GroupSyncWrite(bus.port, bus.ph, 108, 8)  # profile acceleration + velocity
    for k, sid in enumerate(IDS):
        sw.addParam(sid, list(k.to_bytes(4, "little") + (100 + k).to_bytes(4, "little")))
    assert sw.txPacket() == OK
    sr = dxl.GroupSyncRead(bus.port, bus.ph, 108, 8)
    for sid in IDS:
        sr.addParam(sid)
    assert sr.fastSyncRead() == OK
    assert [sr.getData(sid, 112, 4) for sid in IDS] == [100 + k for k in range(30)]
    assert [sr.getData(sid, 108, 4) for sid in IDS] == list(range(30))


def test_bulk_write_and_bulk_read(bus):
    bw = dxl.GroupBulkWrite(bus.port, bus.ph)
    for k, sid in enumerate(IDS):
        if k % 2:
            assert bw.addParam(sid, 65, 1, [1])
        else:
            assert bw.addParam(sid, 104, 4, list((7 * k).to_bytes(4, "little")))
    assert bw.txPacket() == OK
    br = dxl.GroupBulkRead(bus.port, bus.ph)
    for k, sid in enumerate(IDS):
        assert br.addParam(sid, 65, 1) if k % 2 else br.addParam(sid, 104, 4)
    assert br.txRxPacket() == OK
    for k, sid in enumerate(IDS):
        if k % 2:
            assert br.getData(sid, 65, 1) == 1
        else:
            assert br.getData(sid, 104, 4) == 7 * k


def test_byte_stuffing_round_trip(bus):
    value = -131073  # little-endian FF FF FD FF: both the WRITE and the status are stuffed
    assert (value & 0xFFFFFFFF).to_bytes(4, "little") == b"\xff\xff\xfd\xff"
    assert bus.write(13, 20, 4, value) == (OK, 0)  # Homing Offset, signed, EEPROM
    raw, res, err = bus.read(13, 20, 4)
    assert (res, err) == (OK, 0) and _signed(raw, 4) == value
    sr = dxl.GroupSyncRead(bus.port, bus.ph, 20, 4)
    sr.addParam(13)
    sr.addParam(11)
    assert sr.txRxPacket() == OK and _signed(sr.getData(13, 20, 4), 4) == value


def test_bad_crc_is_answered_with_crc_error(bus):
    bad = bytearray(p.instruction_packet(14, p.PING))
    bad[-1] ^= 0x5A
    bus.port.clearPort()
    bus.port.writePort(bytes(bad))
    bus.port.setPacketTimeout(14)
    rx, res = bus.ph.rxPacket(bus.port, False)
    assert res == OK and rx[4] == 14 and rx[8] & 0x7F == p.ERR_CRC
    # a broadcast with a bad CRC gets no answer
    bad = bytearray(p.instruction_packet(p.BROADCAST_ID, p.PING))
    bad[-2] ^= 0x01
    bus.port.clearPort()
    bus.port.writePort(bytes(bad))
    bus.port.setPacketTimeout(14)
    assert bus.ph.rxPacket(bus.port, False)[1] == dxl.COMM_RX_TIMEOUT
    assert bus.ph.ping(bus.port, 14)[1:] == (OK, 0)


def test_indirect_addressing(bus):
    for k, target in enumerate([132, 133, 134, 135, 65]):
        assert bus.write(31, 168 + 2 * k, 2, target) == (OK, 0)
    assert bus.write(31, 168, 2, 10) == (OK, p.ERR_DATA_RANGE)  # below the RAM area
    position, res, _ = bus.read(31, 132, 4)
    assert res == OK and bus.read(31, 224, 4) == (position, OK, 0)
    assert bus.write(31, 228, 1, 1) == (OK, 0)  # indirect data 5 -> LED
    assert bus.read(31, 65, 1) == (1, OK, 0) and bus.read(31, 228, 1) == (1, OK, 0)
    assert bus.write(31, 224, 1, 0) == (OK, p.ERR_ACCESS)  # -> present position, read-only
    sr = dxl.GroupSyncRead(bus.port, bus.ph, 224, 5)
    sr.addParam(31)
    assert sr.txRxPacket() == OK and sr.getData(31, 224, 4) == position


def test_reg_write_then_action(bus):
    assert bus.ph.regWriteTxRx(bus.port, 32, 84, 2, [0x2C, 0x01]) == (OK, 0)  # P gain 300
    assert bus.read(32, 84, 2) == (850, OK, 0) and bus.read(32, 69, 1) == (1, OK, 0)
    assert bus.ph.action(bus.port, dxl.BROADCAST_ID) == OK
    assert bus.read(32, 84, 2) == (300, OK, 0) and bus.read(32, 69, 1) == (0, OK, 0)


def test_status_return_level(bus):
    assert bus.write(33, 68, 1, 1) == (OK, 0)
    assert bus.write(33, 65, 1, 1)[0] == dxl.COMM_RX_TIMEOUT  # no answer to a write at 1
    assert bus.read(33, 65, 1) == (1, OK, 0)  # ...but it was applied, and reads answer
    assert bus.write(33, 68, 1, 0)[0] == dxl.COMM_RX_TIMEOUT  # answered under level 1: none
    assert bus.read(33, 65, 1)[1] == dxl.COMM_RX_TIMEOUT
    assert bus.ph.ping(bus.port, 33) == (321, OK, 0)  # PING always answers
    bus.write(33, 68, 1, 2)
    assert bus.read(33, 68, 1) == (2, OK, 0)


def test_bus_watchdog_drops_torque(bus):
    assert bus.write(34, 64, 1, 1) == (OK, 0)
    assert bus.write(34, 98, 1, 3) == (OK, 0)  # 60 ms
    time.sleep(0.2)  # nothing addressed to ID 34
    assert bus.read(34, 64, 1) == (0, OK, 0)
    assert bus.read(34, 98, 1) == (255, OK, 0)
    assert bus.write(34, 116, 4, 2048) == (OK, p.ERR_RESULT_FAIL)  # goals locked
    assert bus.write(34, 98, 1, 0) == (OK, 0)  # clears the watchdog error
    assert bus.write(34, 64, 1, 1) == (OK, 0)
    time.sleep(0.1)
    assert bus.read(34, 64, 1) == (1, OK, 0)  # watchdog off: torque stays
    bus.write(34, 64, 1, 0)


def test_present_position_follows_goal_at_profile_velocity(bus):
    start, _, _ = bus.read(35, 132, 4)
    assert bus.write(35, 112, 4, 50) == (OK, 0)  # 11.45 rpm = 781.7 counts/s
    assert bus.write(35, 64, 1, 1) == (OK, 0)
    assert bus.write(35, 116, 4, start + 400) == (OK, 0)
    time.sleep(0.2)
    mid, _, _ = bus.read(35, 132, 4)
    assert bus.read(35, 122, 1) == (1, OK, 0)
    assert _signed(bus.read(35, 128, 4)[0], 4) == 50
    assert start + 80 < mid < start + 350
    time.sleep(0.5)
    assert bus.read(35, 132, 4)[0] == start + 400 and bus.read(35, 122, 1)[0] == 0
    bus.write(35, 64, 1, 0)


# ------------------------------------------------------------------ faults


def test_fault_silent_servo_fails_the_whole_group_read(faulty):
    assert faulty.ph.ping(faulty.port, 12)[1] == dxl.COMM_RX_TIMEOUT
    sr = dxl.GroupSyncRead(faulty.port, faulty.ph, 132, 4)
    for sid in (11, 12, 15):
        sr.addParam(sid)
    assert sr.txRxPacket() == dxl.COMM_RX_TIMEOUT  # SDK: one missing servo fails all
    try:  # the SDK's fast parser indexes past a short packet
        fast = sr.fastSyncRead()
    except IndexError:
        fast = "IndexError"
    assert fast != OK
    assert faulty.ph.ping(faulty.port, 11)[1:] == (OK, 0)


def test_fault_hardware_error_alert_shutdown_and_reboot(faulty):
    _, res, err = faulty.ph.ping(faulty.port, 13)
    assert res == OK and err & p.ERR_ALERT
    assert faulty.read(13, 70, 1)[0] == ct.HW_OVERLOAD
    res, err = faulty.write(13, 64, 1, 1)  # shutdown: torque refused
    assert res == OK and err == p.ERR_ALERT | p.ERR_RESULT_FAIL
    assert faulty.read(13, 64, 1)[0] == 0
    assert faulty.ph.reboot(faulty.port, 13)[0] == OK
    assert faulty.ph.ping(faulty.port, 13) == (321, OK, 0)
    assert faulty.read(13, 70, 1) == (0, OK, 0)
    assert faulty.write(13, 64, 1, 1) == (OK, 0)
    faulty.write(13, 64, 1, 0)


def test_fault_input_voltage_alerts_without_shutdown(faulty):
    _, res, err = faulty.ph.ping(faulty.port, 25)
    assert res == OK and err == p.ERR_ALERT
    assert faulty.read(25, 144, 2)[0] == 170
    assert faulty.write(25, 64, 1, 1) == (OK, p.ERR_ALERT)  # not in Shutdown: torque on
    faulty.write(25, 64, 1, 0)


def test_fault_crc_drop_late_stray(faulty):
    assert faulty.read(14, 132, 4)[1] == dxl.COMM_RX_CORRUPT
    assert faulty.read(24, 132, 4)[1] == dxl.COMM_RX_TIMEOUT
    assert faulty.read(23, 132, 4)[1] == dxl.COMM_RX_TIMEOUT  # 60 ms > the SDK's ~34 ms
    time.sleep(0.1)  # the late answer lands in the input buffer; the next exchange flushes it
    assert faulty.ph.ping(faulty.port, 11) == (321, OK, 0)
    for _ in range(10):
        assert faulty.read(22, 0, 2) == (321, OK, 0)  # garbage before each answer


def test_fault_probability_drops_some(faulty):
    results = [faulty.read(31, 0, 2)[1] for _ in range(20)]
    assert OK in results and dxl.COMM_RX_TIMEOUT in results


def test_fault_freeze_and_load(faulty):
    start = faulty.read(15, 132, 4)[0]
    faulty.write(15, 64, 1, 1)
    faulty.write(15, 116, 4, start + 300)
    time.sleep(0.15)
    assert faulty.read(15, 132, 4)[0] == start
    faulty.write(15, 64, 1, 0)
    assert faulty.read(21, 126, 2)[0] == 0  # torque off: no current
    faulty.write(21, 64, 1, 1)
    assert faulty.read(21, 126, 2)[0] == 100  # 336 mA / 3.36 mA
    faulty.write(21, 64, 1, 0)


def test_fault_silent_from_a_time(faulty):
    deadline = time.monotonic() + 6.0
    while faulty.ph.ping(faulty.port, 32)[1] == OK:
        assert time.monotonic() < deadline, "servo 32 never went silent"
        time.sleep(0.05)
    assert faulty.ph.ping(faulty.port, 32)[1] == dxl.COMM_RX_TIMEOUT


def test_cli_rejects_a_bad_fault_spec():
    proc = subprocess.run(
        [sys.executable, "-m", "bt_probe", "emulate", "--fault", "id=3:melt"],
        capture_output=True,
        text=True,
        timeout=20,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "unknown kind 'melt'" in proc.stderr


def test_fast_bulk_read(bus):
    br = dxl.GroupBulkRead(bus.port, bus.ph)
    for k, sid in enumerate(IDS[:10]):
        assert br.addParam(sid, 0, 2) if k % 2 else br.addParam(sid, 9, 1)
    assert br.fastBulkRead() == OK
    for k, sid in enumerate(IDS[:10]):
        assert br.getData(sid, 0, 2) == 321 if k % 2 else br.getData(sid, 9, 1) in (0, 250)
