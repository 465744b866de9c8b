"""The dry run: what each servo on the bus is, where it stands and what is wrong with it.

`bt-probe run --backend servo --port PORT --dry-run` PINGs every servo of the robot
description and READs its control table once, up to Present Temperature; it writes nothing
and never enables torque. Each servo gets one line: "ok" or its problems (missing, wrong
model, a hardware error, voltage or temperature out of range), then what it reads (model,
firmware, joint angle and raw position, voltage, temperature, torque, return delay, mode),
then notes (a joint outside its limits: check zero and direction; torque already on; not in
position mode, which a run sets).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bt_probe.backends.servo_bus import BLOCK, Bus, Reading, decode_block, latency_timer
from bt_probe.backends.servo_checks import Limits, check_reading
from bt_probe.backends.servo_joint import ServoJoint
from bt_probe.dxl import control_table as ct

MODEL_MX106 = ct.MODEL_NUMBER_MX106
POSITION_MODE = 3
#: Reading the whole control table up to Present Temperature.
SURVEY_LENGTH = ct.BY_NAME["present_temperature"].end
#: A joint standing this far outside its limits is noted (rad).
LIMIT_SLACK = 0.02


@dataclass
class ServoReport:
    """What a dry run found on one servo."""

    joint: ServoJoint
    model: int | None = None
    firmware: int | None = None
    reading: Reading | None = None
    return_delay_us: int | None = None
    operating_mode: int | None = None
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def line(self) -> str:
        """One line for a person: the servo, then "ok" or its problems, then the readings."""
        j = self.joint
        head = f"servo {j.servo_id} ({j.leg} {j.joint})"
        if self.reading is None:
            return f"{head}: PROBLEM: {'; '.join(self.problems)}"
        r = self.reading
        q = j.angle(r.position)
        facts = (
            f"model {self.model} fw {self.firmware}, q {q:+.3f} rad (raw {r.position}), "
            f"{r.voltage:.1f} V, {r.temperature} °C, torque {'on' if r.torque else 'off'}, "
            f"return delay {self.return_delay_us} µs, mode {self.operating_mode}"
        )
        status = f"PROBLEM: {'; '.join(self.problems)}" if self.problems else "ok"
        notes = f" (note: {'; '.join(self.notes)})" if self.notes else ""
        return f"{head}: {status}: {facts}{notes}"


@dataclass
class Survey:
    """A dry run's findings: a header line and one report per servo."""

    header: str
    reports: list[ServoReport]

    @property
    def ok(self) -> bool:
        return all(not r.problems for r in self.reports)

    def text(self) -> str:
        """The whole report, one servo per line, and a verdict."""
        bad = sum(1 for r in self.reports if r.problems)
        verdict = (
            f"dry run: all {len(self.reports)} servos ready; nothing was written"
            if not bad
            else f"dry run: {bad} of {len(self.reports)} servos have problems; fix them first"
        )
        return "\n".join([self.header, *(r.line() for r in self.reports), verdict])


def survey(bus: Bus, joints: list[ServoJoint], limits: Limits) -> Survey:
    """PING each servo and READ its control table once (nothing is written): the reports."""
    reports = [_survey_one(bus, j, limits) for j in joints]
    found = sum(1 for r in reports if r.model is not None)
    latency = latency_timer(bus.port_name)
    lat = "" if latency is None else f", FTDI latency timer {latency} ms"
    if latency is not None and latency > 1:
        lat += " (set it to 1 ms: docs/running-on-the-robot.md)"
    header = f"{bus.port_name} at {bus.baud} baud{lat}: {found} of {len(joints)} servos answered"
    return Survey(header, reports)


def _survey_one(bus: Bus, j: ServoJoint, limits: Limits) -> ServoReport:
    report = ServoReport(j)
    model, firmware, problem = bus.ping(j.servo_id)
    if problem is not None:
        report.problems.append(f"{problem} to PING (missing, unpowered, wrong ID or baud)")
        return report
    report.model, report.firmware = model, firmware
    if model != MODEL_MX106:
        report.problems.append(f"model number {model}, expected {MODEL_MX106} (MX-106(2.0))")
    data, error, problem = bus.read(j.servo_id, 0, SURVEY_LENGTH)
    if data is None or problem is not None:
        report.problems.append(f"reading the control table: {problem}")
        return report
    mem = bytearray(ct.TABLE_SIZE)
    mem[: len(data)] = data
    block = b"".join(bytes(mem[ct.BY_NAME[n].address : ct.BY_NAME[n].end]) for n in BLOCK)
    r = report.reading = decode_block(block, error)
    report.return_delay_us = 2 * ct.get(mem, "return_delay_time")
    report.operating_mode = ct.get(mem, "operating_mode")
    problem = check_reading(r, limits, False, j.torque(r.current), j.spec.effort)
    if problem is not None:
        report.problems.append(problem)
    q = j.angle(r.position)
    if not j.spec.lower - LIMIT_SLACK <= q <= j.spec.upper + LIMIT_SLACK:
        report.notes.append(
            f"outside the joint limits {j.spec.lower:+.3f}..{j.spec.upper:+.3f} rad: "
            "check zero and direction"
        )
    if r.torque:
        report.notes.append("torque is on")
    if report.operating_mode != POSITION_MODE:
        report.notes.append("not in position mode (a run sets mode 3)")
    return report
