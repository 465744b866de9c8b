"""The servo backend against the emulator over a real pty, with the real dynamixel_sdk.

Every test starts its own emulator process (`dxl_helpers`) and drives it through
`ServoBackend` (directly, through `runner.run`, or through the `bt-probe` command), then reads
back with a plain SDK client what the servos hold. Faults are the emulator's own (`--fault`),
injected mid-walk at `FAULT_T` seconds after the emulator started; the emulator's clock is the
servos' Realtime Tick, so a fault's onset on the backend's clock is FAULT_T less the tick at
which the backend's clock started (`clock.zero_tick`).

What the tests expect (the backend's retry policy, `backends/servo.py`): a fault that shows
in a reading (hardware error, voltage, temperature, load) is found in the first cycle after
its onset; a servo that stays silent, late, dropped or corrupt fails the group read and its
retry in that cycle and is named by the read alone, and so is one whose status packets come
after stray bytes; a frozen joint is found once its goal has moved `freeze_error` away and it
has stood still for `freeze_cycles` cycles, the goal being the one of the cycle before (the
test uses 1 cycle and 0.005 rad: within five cycles of the onset; a robot keeps the defaults).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

dxl = pytest.importorskip("dynamixel_sdk")

from dxl_helpers import IDS, Client, emulator  # noqa: E402

from bt_probe.backends.servo import ServoBackend  # noqa: E402
from bt_probe.backends.servo_bus import Reading, decode_block, indirect_addresses  # noqa: E402
from bt_probe.backends.servo_checks import (  # noqa: E402
    FreezeWatch,
    Limits,
    RetryBudget,
    TickClock,
    check_reading,
    hardware_error_text,
)
from bt_probe.cli import main as cli  # noqa: E402
from bt_probe.dxl import control_table as ct  # noqa: E402
from bt_probe.errors import RunError, Terminated  # noqa: E402
from bt_probe.robot.backend import BackendFault  # noqa: E402
from bt_probe.run import runner  # noqa: E402
from bt_probe.run.runner import RunSpec  # noqa: E402

OK = dxl.COMM_SUCCESS
PERIOD = 0.02
#: When the emulator injects a fault (s after it started): after bring-up (about 1 s).
FAULT_T = 3.0
#: Shorter than the defaults, so the many walks here stay quick.
QUICK = {"soft_start_time": 0.3, "hold_time": 0.2}
ROOT = Path(__file__).resolve().parents[1]


def walk(path: str, max_time: float = 8.0, **kwargs: Any) -> tuple[Any, dict, ServoBackend]:
    """A probe walk on the flat testbed through `runner.run` on a quick ServoBackend."""
    made: list[ServoBackend] = []

    def factory(_testbed: object) -> ServoBackend:
        made.append(ServoBackend(path, **{**QUICK, **kwargs}))
        return made[0]

    spec = RunSpec(
        backend="servo", backend_options={"port": path}, testbed="flat", max_time=max_time
    )
    result, record = runner.run(spec, progress=False, backend_factory=factory)
    return result, record, made[0]


def assert_safe(path: str, skip: set[int] = frozenset()) -> None:  # type: ignore[assignment]
    """Every servo that answers has torque off and its goal where it stands (held)."""
    client = Client(path)
    try:
        for sid in IDS:
            if sid in skip:
                continue
            torque, res, _ = client.read(sid, 64, 1)
            assert res == OK and torque == 0, f"servo {sid}: Torque Enable {torque} ({res})"
            goal, _, _ = client.read(sid, 116, 4)
            present, _, _ = client.read(sid, 132, 4)
            assert abs(goal - present) <= 2, f"servo {sid}: goal {goal}, present {present}"
    finally:
        client.close()


def assert_found_promptly(backend: ServoBackend, within: int = 2) -> float:
    """The fault was raised mid-walk, at or after its onset, in one of the first `within`
    bus cycles whose reading came at or after the onset; returns the onset (backend s)."""
    fault = backend.fault
    assert fault is not None and fault.cycle is not None, "no fault raised in the walk"
    assert backend.clock.zero_tick is not None
    onset = FAULT_T - backend.clock.zero_tick / 1000.0
    assert onset > 0.1, f"the fault came {onset:.2f} s into the walk: bring-up was too slow"
    # the stamp is the clock servo's tick (ms) plus the wall time since its reply came in,
    # so it may read early by the ms quantisation and the rest of that read: 2 ms
    assert fault.time is not None and fault.time >= onset - 0.002 - 1e-9
    after = [c for c, t, _ in backend.history if t >= onset]
    assert len(after) <= within - 1, f"found {len(after) + 1} cycles after the onset"
    return onset


# ------------------------------------------------------------------ the rules, as logic


def _reading(**kw: Any) -> Reading:
    base = dict(
        error=0,
        hardware_error=0,
        torque=True,
        watchdog=5,
        temperature=30,
        voltage=12.0,
        tick=0,
        current=0,
        velocity=0,
        position=2048,
    )
    return Reading(**{**base, **kw})


def test_reading_rules():
    lim = Limits()
    assert check_reading(_reading(), lim, True, 1.0, 8.4) is None
    assert hardware_error_text(ct.HW_OVERLOAD | ct.HW_INPUT_VOLTAGE) == "input voltage + overload"
    assert check_reading(_reading(hardware_error=0x20), lim, True, 0, 8.4) == (
        "hardware error: overload"
    )
    assert "alert bit" in check_reading(_reading(error=0x80), lim, True, 0, 8.4)
    assert "watchdog expired" in check_reading(_reading(watchdog=255), lim, True, 0, 8.4)
    assert "torque dropped" in check_reading(_reading(torque=False), lim, True, 0, 8.4)
    assert check_reading(_reading(torque=False), lim, False, 0, 8.4) is None
    assert "9.5 V" in check_reading(_reading(voltage=9.5), lim, True, 0, 8.4)
    assert "71 °C" in check_reading(_reading(temperature=71), lim, True, 0, 8.4)
    assert "9.00 N·m" in check_reading(_reading(), lim, True, -9.0, 8.4)


def test_block_layout_is_contiguous_and_decodes():
    addrs = indirect_addresses()
    assert len(addrs) == 18 <= ct.INDIRECT_COUNT
    assert addrs[:3] == [70, 64, 98] and addrs[-4:] == [132, 133, 134, 135]
    data = bytes([0x20, 1, 5, 31, 121, 0, 0x10, 0x27, 0xFF, 0xFF, 1, 0, 0, 0, 0, 8, 0, 0])
    r = decode_block(data, 0x80)
    assert (r.hardware_error, r.torque, r.watchdog, r.temperature) == (0x20, True, 5, 31)
    assert (r.voltage, r.tick, r.current, r.velocity, r.position) == (12.1, 10000, -1, 1, 2048)


def test_freeze_watch_retry_budget_and_tick_clock():
    watch = FreezeWatch(cycles=3, error=20)
    counts = [watch.update(1, 2100, 2000) for _ in range(4)]
    assert counts == [0, 1, 2, 3] and watch.frozen(1)
    assert watch.update(1, 2100, 2010) == 0  # it moved
    assert [watch.update(2, 2100, 2000, loaded=True) for _ in range(5)][-1] == 0  # stalled
    assert [watch.update(3, 2010, 2000) for _ in range(5)][-1] == 0  # goal close
    budget = RetryBudget(window=50, max_retried=3)
    assert [budget.spend(c) for c in (1, 10, 20)] == [False, False, False]
    assert budget.spend(30) is True  # four retried cycles within 50
    assert budget.spend(100) is False and budget.recent == 1  # the old ones slid out
    clock = TickClock()
    for tick in (32700, 32750):
        clock.update(tick)
    clock.zero()
    assert clock.zero_tick == 32750 and clock.time == 0.0
    clock.update(12)  # wrapped: 32750 -> 32768 -> 12
    assert clock.time == pytest.approx(0.030)
    clock.update(12)
    assert clock.stalled == 1


# ------------------------------------------------------------------ bring-up, walk, dry run


def test_wrong_port_is_a_one_line_run_error(tmp_path):
    backend = ServoBackend(str(tmp_path / "no-such-tty"))
    with pytest.raises(RunError, match="no-such-tty: cannot open serial port: ") as exc:
        backend.start(runner.load_robot("hexapod"), None, [])  # type: ignore[arg-type]
    assert "\n" not in str(exc.value)


def test_bring_up_soft_starts_to_the_pose_then_steps_on_the_tick_clock():
    with emulator() as (_, path):
        client = Client(path)
        before = {sid: client.read(sid, 132, 4)[0] for sid in IDS}
        client.close()
        made: list[ServoBackend] = []

        def factory(_testbed: object) -> ServoBackend:
            made.append(ServoBackend(path, **QUICK))
            return made[0]

        t0 = time.perf_counter()
        walk_ = runner.prepare(RunSpec(backend="servo", testbed="flat"), None, factory)
        took = time.perf_counter() - t0
        backend = made[0]
        try:
            target = backend._targets(walk_.robot.q)
            assert sum(target[s] != before[s] for s in IDS) >= 10  # it had to move
            got = {sid: r.position for sid, r in backend._readings.items()}
            assert all(abs(got[s] - target[s]) <= 1 for s in IDS), "soft start missed the pose"
            assert all(r.torque for r in backend._readings.values())
            assert took >= QUICK["soft_start_time"] and backend.time == 0.0
            sensed = backend.sense()
            for i, leg in enumerate(walk_.robot.q):
                np.testing.assert_allclose(sensed.q[i], leg, atol=2 * 2 * np.pi / 4096)
            times = []
            for _ in range(10):
                walk_.robot.apply()
                walk_.robot.step()
                times.append(walk_.robot.time)
            assert all(b > a for a, b in zip([0.0, *times], times, strict=False))
            assert backend.cycle == 10 and backend.stats["retries"] == 0
        finally:
            backend.safe_stop()
            backend.close()
            backend.close()  # idempotent
        client = Client(path)
        try:
            for sid in IDS:
                assert client.read(sid, 64, 1)[:2] == (0, OK), sid  # torque off
                assert client.read(sid, 9, 1)[:2] == (0, OK), sid  # return delay 0
                assert client.read(sid, 98, 1)[:2] == (5, OK), sid  # watchdog 100 ms
                assert client.read(sid, 168, 2)[:2] == (70, OK), sid  # block starts with HW
        finally:
            client.close()


def test_missing_servo_at_start_is_a_fault_and_nothing_is_enabled():
    with emulator("--fault", "id=35:silent") as (_, path):
        with pytest.raises(BackendFault, match=r"^servo 35 \(BL tarsus\): no answer to PING"):
            runner.prepare(
                RunSpec(backend="servo", testbed="flat"),
                None,
                lambda _tb: ServoBackend(path, **QUICK),
            )
        assert_safe(path, skip={35})


@pytest.mark.slow
def test_short_walk_runs_the_bus_loop():
    with emulator() as (_, path):
        result, record, backend = walk(path, max_time=6.0)
        assert result.outcome == "timeout" and record["backend_fault"] is None, record["reason"]
        assert result.backend == "servo" and result.sim_time_s >= 6.0
        assert backend.cycle > 60 and record["ticks"]["period_s"] == PERIOD
        assert backend.cycle == len(record["ticks"]["statuses"])
        assert_safe(path)


def test_dry_run_reports_every_servo_and_writes_nothing():
    with emulator() as (_, path):
        proc = subprocess.run(
            [sys.executable, "-m", "bt_probe", "run", "--backend", "servo", "--port", path,
             "--dry-run"],
            capture_output=True, text=True, timeout=60, cwd=ROOT,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.strip().splitlines()
        assert lines[0].startswith(f"{path} at 1000000 baud: 30 of 30 servos answered")
        assert len(lines) == 32 and all(": ok: model 321" in line for line in lines[1:31])
        assert lines[-1] == "dry run: all 30 servos ready; nothing was written"
        client = Client(path)
        try:
            for sid in IDS:
                assert client.read(sid, 9, 1)[0] == 250  # return delay untouched
                assert client.read(sid, 168, 2)[0] == 224  # indirect address 1 untouched
                assert client.read(sid, 64, 1)[0] == 0
        finally:
            client.close()


def test_dry_run_names_the_servos_with_problems():
    with emulator("--fault", "id=12:silent", "--fault", "id=25:hw=voltage") as (_, path):
        ready, text = runner.dry_run(RunSpec(backend="servo", backend_options={"port": path}))
        assert not ready
        assert "servo 12 (FL roll): PROBLEM: no answer to PING" in text
        assert "servo 25 (ML tarsus): PROBLEM: hardware error: input voltage" in text
        assert text.endswith("dry run: 2 of 30 servos have problems; fix them first")


# ------------------------------------------------------------------ faults mid-walk


FAULTS = [
    # (fault spec, servo, what the reason says, servos that cannot be read back)
    ("id=23:silent", 23, "no answer", {23}),
    ("id=23:hw=overload", 23, "hardware error: overload", set()),
    ("id=42:hw=overheating", 42, "hardware error: overheating", set()),
    ("id=53:hw=voltage", 53, "hardware error: input voltage", set()),
    ("id=31:crc", 31, "corrupt status packet", {31}),
    ("id=45:drop", 45, "no answer", {45}),
    ("id=23:late=50", 23, "late answer", {23}),
    ("id=23:stray", 23, "stray byte", set()),
    ("id=15:load=6000", 15, "torque 9.60 N·m over the joint's effort 8.4 N·m", set()),
]


@pytest.mark.slow
@pytest.mark.parametrize(("spec", "sid", "words", "unreadable"), FAULTS, ids=[f[0] for f in FAULTS])
def test_fault_mid_walk_is_found_within_two_cycles_and_left_safe(spec, sid, words, unreadable):
    with emulator("--fault", f"{spec}@t={FAULT_T}") as (_, path):
        result, record, backend = walk(path)
        assert result.outcome == "fault", record["reason"]
        assert record["reason"].startswith(f"servo {sid} (") and words in record["reason"]
        assert record["backend_fault"]["servo_id"] == sid
        assert [a.kind for a in result.alerts][-1] == "fault"
        assert_found_promptly(backend)
        assert_safe(path, skip=unreadable)


@pytest.mark.slow
def test_fast_sync_read_walks_and_names_a_missing_block():
    # FAST_SYNC_READ: one status packet for all; a silent servo's block is just absent
    with emulator("--fault", f"id=52:silent@t={FAULT_T}") as (_, path):
        result, record, backend = walk(path, fast_read=True)
        assert result.outcome == "fault", record["reason"]
        assert record["reason"].startswith("servo 52 (MR roll): no answer")
        assert len(backend.history) > 10  # it walked on fast reads first
        assert_found_promptly(backend)
        assert_safe(path, skip={52})


@pytest.mark.slow
def test_frozen_joints_are_found_within_five_cycles():
    # every joint freezes mid-walk; a freeze shows once a goal moves away from the frozen
    # reading, and the walk always moves some joint (posing alone turns joints at 0.1 rad/s
    # or more, 2 mrad a cycle), so with a 0.005 rad threshold and one still cycle it is found
    # within five cycles: a cycle's reading is held against the goals of the cycle before,
    # which the servo had a whole period to follow (held against the goals just sent, a
    # joint at rest whose goal had just moved read as frozen 20 ms into a walk), so one cycle
    # later than the goals just sent would show it (the onset falls wherever the walk is
    # when the emulator's clock reaches it; found 2 or 3 cycles after it in four walks). The
    # emulator's joints never stick; on a robot keep the defaults (0.1 rad, 5 cycles), or
    # stiction under load reads as a freeze (measured here with 2 cycles: 4 cycles from the
    # onset).
    freeze = {"freeze_error": 0.005, "freeze_cycles": 1}
    with emulator("--fault", f"freeze@t={FAULT_T}") as (_, path):
        result, record, backend = walk(path, **freeze)
        assert result.outcome == "fault", record["reason"]
        assert re.match(r"servo \d+ \(\w+ \w+\): position frozen at [+-]\d", record["reason"])
        assert "for 1 cycle while the goal is" in record["reason"]
        assert_found_promptly(backend, within=5)
        assert_safe(path)


@pytest.mark.slow
def test_lost_port_emulator_killed_mid_walk():
    with emulator() as (proc, path):
        made: list[ServoBackend] = []
        dead: list[float] = []

        def factory(_testbed: object) -> ServoBackend:
            made.append(ServoBackend(path, **QUICK))
            return made[0]

        def killer() -> None:
            deadline = time.monotonic() + 30
            while (not made or made[0].cycle < 10) and time.monotonic() < deadline:
                time.sleep(0.005)
            proc.kill()
            proc.wait()
            dead.append(time.perf_counter())

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        spec = RunSpec(
            backend="servo", backend_options={"port": path}, testbed="flat", max_time=30.0
        )
        result, record = runner.run(spec, progress=False, backend_factory=factory)
        thread.join(5)
        backend = made[0]
        assert result.outcome == "fault"
        assert record["reason"].startswith("servo bus: port lost: "), record["reason"]
        assert record["backend_fault"]["servo_id"] is None and backend.cycle >= 10
        # within two cycles of the death: at most one cycle finished after it
        assert sum(1 for _, _, wall in backend.history if wall > dead[0]) <= 1


@pytest.mark.slow
@pytest.mark.parametrize(
    ("stop", "reason"),
    [(KeyboardInterrupt, "interrupted (Ctrl-C)"), (Terminated, "terminated (SIGTERM)")],
)
def test_ctrl_c_stops_safely_and_keeps_the_record(stop: type[BaseException], reason: str):
    with emulator() as (_, path):
        made: list[ServoBackend] = []
        ticks = []

        def factory(_testbed: object) -> ServoBackend:
            made.append(ServoBackend(path, **QUICK))
            return made[0]

        def interrupt(_walk: object) -> None:
            ticks.append(1)
            if len(ticks) == 15:
                raise stop

        spec = RunSpec(
            backend="servo", backend_options={"port": path}, testbed="flat", max_time=30.0
        )
        result, record = runner.run(
            spec, progress=False, on_tick=interrupt, backend_factory=factory
        )
        assert (result.outcome, record["reason"]) == ("fault", reason)
        assert record["backend_fault"]["fault"] == reason
        assert_safe(path)


# ------------------------------------------------------------------ the command line


def test_a_bring_up_packet_that_goes_unanswered_is_sent_again():
    """Bring-up writes are idempotent: one lost status on a busy bus is sent again, up to
    CONFIGURE_TRIES in all, and only then a fault that names the servo; any other problem is
    a fault at once. (The bus itself is the test's: no emulator drops one status on cue.)"""
    from bt_probe.backends.servo import CONFIGURE_TRIES
    from bt_probe.backends.servo_joint import servo_joints
    from bt_probe.model.robot_description import load_robot

    backend = ServoBackend("/dev/unused")  # the port is opened by start(), not here
    joint = servo_joints(load_robot("hexapod"))[0]
    for answers, sends, fault in [
        (["no answer", None], 2, None),
        (["no answer"] * CONFIGURE_TRIES, CONFIGURE_TRIES, "torque off: no answer"),
        (["result fail"], 1, "torque off: result fail"),
    ]:
        replies, sent = iter(answers), []

        def send(*args: Any, replies=replies, sent=sent) -> str | None:
            sent.append(args)
            return next(replies)

        if fault is None:
            backend._must(joint, "torque off", send, joint.servo_id, "torque_enable", 0)
        else:
            with pytest.raises(BackendFault, match=f"servo {joint.servo_id} .*{fault}"):
                backend._must(joint, "torque off", send, joint.servo_id, "torque_enable", 0)
        assert sent == [(joint.servo_id, "torque_enable", 0)] * sends


def test_cli_servo_needs_a_port_and_an_openable_one(capsys, tmp_path):
    assert cli.main(["run", "--backend", "servo", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--backend servo needs --port" in err
    bad = str(tmp_path / "ttyNONE")
    args = ["run", "--backend", "servo", "--port", bad, "--testbed", "flat"]
    assert cli.main([*args, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}: cannot open serial port" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_cli_fault_exits_non_zero_with_one_line_and_writes_the_run(tmp_path):
    out = tmp_path / "run"
    # The fault clock is the emulator's wall clock: the fault must come after this new
    # process's bring-up (imports and the SVM take 3.5 s here), so well after it.
    with emulator("--fault", "id=23:hw=overload@t=10") as (_, path):
        proc = subprocess.run(
            [sys.executable, "-m", "bt_probe", "run", "--backend", "servo", "--port", path,
             "--testbed", "flat", "--max-time", "20", "--out", str(out)],
            capture_output=True, text=True, timeout=120, cwd=ROOT,
        )  # fmt: skip
        assert_safe(path)
    assert proc.returncode == 5, proc.stderr  # exit status 5: fault
    assert proc.stderr == "bt-probe: fault: servo 23 (ML femur): hardware error: overload\n"
    result = json.loads((out / "result.json").read_text())
    assert result["outcome"] == "fault" and result["backend"] == "servo"
    assert result["alerts"][-1]["kind"] == "fault"
    record = json.loads((out / "record.json").read_text())
    assert record["backend_fault"]["servo_id"] == 23
