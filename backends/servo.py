"""The servo backend: the walk on Dynamixel MX-106(2.0) servos over Protocol 2.0.

The same walk that runs on the kinematic robot and PyBullet drives 30 real servos (or the
emulator, `bt-probe emulate`) through `ServoBackend`. The bus I/O and its SDK
work-arounds are `servo_bus.Bus`; the safety rules are `servo_checks`. This module is the
sequence: bring-up, one bus cycle per control period, the clock, faults and the safe stop.

Bring-up (`start`): open the port (RunError "PORT: cannot open serial port: why"); PING every
servo ID of the robot description and check its model number (321, MX-106(2.0)); with torque
off, set Status Return Level 2 (every instruction answered, so each write is confirmed),
Return Delay Time 0 and position mode (EEPROM, written only where they differ), the indirect
addresses that put the data block (`servo_bus.BLOCK`: hardware error status, torque enable,
bus watchdog, temperature, input voltage, realtime tick, current, velocity, position) into
one contiguous range, and the profile (velocity from the joint's `velocity`, acceleration from
`profile_acceleration`). Then read the block and check it (no torque for a servo with a
hardware error, a bad voltage or temperature), set goal := present position, torque on, and
the soft start: the goals go from the present pose to the commanded start pose `q` along a
smoothstep over `soft_start_time`. The clock is then zeroed. The bus watchdog (`watchdog`,
default 100 ms: a servo that hears nothing for that long drops torque by itself, so a hung
or killed controller leaves no servo pushing) is on from torque on; between the bring-up
and the first walk cycle, while the runner builds the tree (which can take longer than
that), it is set to its longest, 2.54 s.

Dry run (`dry_run=True`, `bt-probe run --dry-run`): PING and one direct READ of each servo's
control table up to Present Temperature; nothing is written, torque is never enabled.
`survey` reports per servo; `start` raises on the first problem.

A bus cycle (`step`, paced to the control period in wall time: it sleeps when ahead, and
counts an overrun when a whole period behind): one SYNC_WRITE of the goal positions of all
servos, then one group read of the data block (SYNC_READ, or FAST_SYNC_READ with
`fast_read`), then the checks on every servo (`servo_checks.check_reading`: hardware error
bits, the status packet's alert bit, the watchdog, torque that dropped, voltage, temperature,
|tau| over the joint's effort; and `FreezeWatch`).

Retry policy: a failed group read is retried at once, once, with `RETRY_MARGIN` times the
margin (`timeout_margin`, 10 ms beyond the wire time). If the retry succeeds the cycle
goes on (counted in `stats["retries"]`), unless more than `RetryBudget.max_retried` of the
last `RetryBudget.window` cycles needed a retry ("unreliable bus"). If the retry fails too,
each servo that failed is read alone, in bus order, after the input has been drained; the
first that fails alone is named ("no answer", "late answer (52 ms after the read; ...)",
"corrupt status packet", ...). If every one answers alone, the first that failed in the group
read is named. A lost port is a fault at once. Stray bytes before a status packet (the SDK
skips them silently; the bus counts what it read against the packet it got, see
`servo_bus.CountingPortHandler`) fail that servo's answer like a corrupt one: noise on the
bus. So one stray, late or lost packet is recovered; a servo that stays silent, late, corrupt
or noisy is a fault in the cycle it starts. (FAST_SYNC_READ answers are not counted.)

Clock (`time`): the Realtime Tick (ms, wraps at 32768) of the first servo in the block,
unwrapped, in seconds since the end of the bring-up. On hardware that is real time; the
physics-coupled emulator advances its simulation by one period per goal SYNC_WRITE and
reports simulated time in the tick, so the walk's clock is then the simulation's. There is
no fallback to wall time: a tick that has not moved for `TICK_STALL_CYCLES` cycles is a
fault, because the tree's timeouts run on this clock and a frozen clock would wait forever.
(A fault's own time, when the clock servo did not answer in that cycle, is estimated from the
last tick plus the wall time since it; it is only recorded, never fed to the walk.)

Faults raise `bt_probe.robot.backend.BackendFault` ("servo 23 (ML femur): hardware error:
overload") with the backend clock and cycle; the runner then calls `safe_stop`: servos that
still answer hold their present position (goal := present, re-sent every period so the
watchdog stays fed) for `hold_time`, then torque goes off for all (one broadcast write, then
one confirmed write per servo). `safe_stop` never raises; a Ctrl-C during the hold cuts it
short and goes straight to torque off, and if the controller dies the watchdog relaxes
every servo within `watchdog`.

Units: `servo_joint` (joint angle <-> counts, current -> joint torque). The dry run's report
is `servo_survey`.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np

from bt_probe.backends.servo_bus import (
    BLOCK_ADDRESS,
    BLOCK_SIZE,
    Answer,
    Bus,
    PortLostError,
    Reading,
    decode_block,
    indirect_addresses,
    latency_timer,
)
from bt_probe.backends.servo_checks import (
    FreezeWatch,
    Limits,
    RetryBudget,
    TickClock,
    check_reading,
)
from bt_probe.backends.servo_joint import ServoJoint, servo_joints
from bt_probe.backends.servo_survey import MODEL_MX106, POSITION_MODE, Survey, survey
from bt_probe.dxl import control_table as ct
from bt_probe.dxl.units import (
    ACCELERATION_UNIT_RAD_S2,
    COUNTS_PER_RAD,
    COUNTS_PER_REV,
    VELOCITY_UNIT_RAD_S,
    WATCHDOG_UNIT_S,
)
from bt_probe.errors import RunError
from bt_probe.model.pose import Pose
from bt_probe.model.robot_description import RobotDescription
from bt_probe.robot.backend import BackendFault, BackendOption, Capability, Sensing

log = logging.getLogger(__name__)

STATUS_RETURN_ALL = 2
BROADCAST_ID = 0xFE
#: The bus watchdog between the end of the bring-up and the first walk cycle (s, the
#: longest there is): the runner builds the tree meanwhile, which can take longer than
#: the walk's watchdog, and a controller that dies there still leaves the servos relaxed.
BRING_UP_WATCHDOG_S = 127 * 0.020
#: Cycles in a row without the Realtime Tick advancing that make a fault.
TICK_STALL_CYCLES = 10
#: The retry waits this many times the cycle's margin: it is there to tell a slow moment
#: (a busy USB host, a descheduled emulator) from a servo that stays away.
RETRY_MARGIN = 3.0
#: How long a servo read alone may answer late and still be told apart from silent (s).
LATE_PATIENCE_S = 0.06
#: Before reading servos alone, the bus must have been quiet this long (s; late answers of
#: the failed group reads land meanwhile), waiting at most `SETTLE_LIMIT_S`.
SETTLE_QUIET_S = 0.06
SETTLE_LIMIT_S = 0.3
#: Longest gap (s) between packets every servo hears while a fault is looked into, so the
#: bus watchdog keeps torque on until the hold (at most half the watchdog).
KEEPALIVE_S = 0.04
#: Bring-up sends each configuration packet up to this many times while it goes unanswered:
#: the writes are idempotent, and one status lost on a busy bus is not a broken servo.
CONFIGURE_TRIES = 3


class ServoBackend:
    """Dynamixel MX-106(2.0) servos on one Protocol 2.0 bus (module docstring: the sequence)."""

    name = "servo"
    #: Present Current includes holding up the legs' own links.
    link_weights = True
    OPTIONS: ClassVar[tuple[BackendOption, ...]] = (
        BackendOption(
            "port", str, None, "the servo bus's serial port, e.g. /dev/ttyUSB0", required=True
        ),
        BackendOption("baud", int, 1_000_000, "the bus baud rate (bit/s)", minimum=1),
        BackendOption(
            "bus_margin_ms",
            float,
            10.0,
            "ms allowed beyond an exchange's wire time before it times out "
            "(50-100 against the physics emulator on a busy machine)",
            minimum=0.0,
        ),
        BackendOption(
            "bus_watchdog_ms",
            float,
            100.0,
            "the servos drop torque when the bus is quiet this long (ms, 20-2540)",
        ),
    )
    CAPABILITIES: ClassVar[frozenset[Capability]] = frozenset({Capability.SURVEY})

    @classmethod
    def create(
        cls,
        testbed: Any = None,
        seed: int = 0,
        port: str = "",
        baud: int = 1_000_000,
        bus_margin_ms: float = 10.0,
        bus_watchdog_ms: float = 100.0,
    ) -> ServoBackend:
        """The robot's servos on `port` (the backend table builds it this way). The testbed
        and seed mean nothing to hardware."""
        return cls(
            port,
            baud=baud,
            timeout_margin=bus_margin_ms / 1000.0,
            watchdog=bus_watchdog_ms / 1000.0,
        )

    def __init__(
        self,
        port: str,
        baud: int = 1_000_000,
        dry_run: bool = False,
        hold_time: float = 1.0,
        soft_start_time: float = 1.0,
        voltage: tuple[float, float] = (10.0, 16.0),
        max_temperature: float = 70.0,
        watchdog: float = 0.1,
        timeout_margin: float = 0.010,
        fast_read: bool = False,
        freeze_cycles: int = 5,
        freeze_error: float = 0.1,
        freeze_load: float = 0.3,
        profile_acceleration: float = 0.0,
        pace: bool = True,
    ) -> None:
        """Set up (nothing is opened until `start`).

        Args:
            port: the serial port, e.g. /dev/ttyUSB0 (or the emulator's pty).
            baud: the bus baud rate (the servos' Baud Rate must match).
            dry_run: survey only: never write, never enable torque, never walk.
            hold_time: s to hold the present pose on a fault before torque goes off.
            soft_start_time: s to move from the present pose to the start pose.
            voltage: allowed input voltage range (V).
            max_temperature: highest allowed temperature (°C).
            watchdog: the servos' bus watchdog (s, 20 ms steps, at most 2.54 s).
            timeout_margin: s added to each exchange's wire time before it times out.
            fast_read: FAST_SYNC_READ instead of SYNC_READ (one status packet for all).
            freeze_cycles: cycles a position may stand still while its goal is far (0: off).
            freeze_error: how far (rad) the goal must be for a still position to count.
            freeze_load: a still joint with |tau| over this fraction of its effort is held by
                a load (a probe pushing), not frozen.
            profile_acceleration: the servos' profile acceleration (rad/s², 0: unlimited).
            pace: sleep to the control period each cycle (False: as fast as the bus goes).
        """
        if not 0.02 <= watchdog <= 127 * WATCHDOG_UNIT_S:
            raise RunError(f"servo: watchdog must be 0.02..2.54 s, got {watchdog:g}")
        self.port = port
        self.baud = baud
        self.dry_run = dry_run
        self.hold_time = hold_time
        self.soft_start_time = soft_start_time
        self.limits = Limits(voltage[0], voltage[1], max_temperature)
        self.watchdog = watchdog
        self.fast_read = fast_read
        self.freeze_cycles = freeze_cycles
        self.freeze_error = freeze_error
        self.freeze_load = freeze_load
        self.profile_acceleration = profile_acceleration
        self.pace = pace
        self.bus = Bus(port, baud, timeout_margin)
        self.clock = TickClock()
        self.retry_budget = RetryBudget()
        self.freeze = FreezeWatch(freeze_cycles, round(freeze_error * COUNTS_PER_RAD))
        self.period = 0.02
        self.joints: list[ServoJoint] = []
        self.ids: list[int] = []
        #: Bus cycles the walk has completed (`step` calls); a fault names the failing one.
        self.cycle = 0
        #: (cycle, clock s, perf_counter s) after each completed walk cycle, the latest last.
        self.history: deque[tuple[int, float, float]] = deque(maxlen=8192)
        #: The fault this backend raised last, and the wall time (perf_counter) it did.
        self.fault: BackendFault | None = None
        self.fault_wall: float | None = None
        self.stats = {"cycles": 0, "retries": 0, "overruns": 0, "bus_s": 0.0}
        #: Seconds the last cycle's sync write + group read took.
        self.last_bus_s = 0.0
        self._desc: RobotDescription | None = None
        self._readings: dict[int, Reading] = {}
        self._goals: dict[int, int] = {}
        #: The goals of the cycle before: the ones a reading shows the servos following.
        self._held_goals: dict[int, int] = {}
        self._command: dict[int, int] = {}
        self._torque = False  # whether the servos should have torque now
        self._torque_sent = False  # whether torque on was ever sent (safe_stop relaxes then)
        self._walking = False
        self._stopped = False
        self._next: float | None = None
        self._watchdog_units = 0  # what Bus Watchdog must read (0: not armed)
        self._walk_watchdog_units = round(watchdog / WATCHDOG_UNIT_S)
        self._cycle_id = 0  # every bus cycle, bring-up included
        self._clock_wall = time.perf_counter()

    # -- the Backend protocol -----------------------------------------------------------------

    @property
    def time(self) -> float:
        """Seconds of Realtime Tick since the bring-up ended (module docstring: Clock)."""
        return self.clock.time

    def start(self, robot: RobotDescription, body: Pose, q: list[np.ndarray]) -> None:
        """Bring the servos up and move them softly to `q` (module docstring: Bring-up)."""
        self._setup(robot)
        self.bus.open()
        try:
            self._warn_latency()
            if self.dry_run:
                found = survey(self.bus, self.joints, self.limits)
                for report in found.reports:
                    if report.problems:
                        raise self._fault(report.joint, report.problems[0])
                self._readings = {r.joint.servo_id: r.reading for r in found.reports}  # type: ignore[misc]
                self._command = self._targets(q)
                return
            self._ping_all()
            self._configure()
            self._readings = self._group_read()
            self._update_clock(self._readings)
            self._check(self._readings)
            self._torque_on()
            self._set_watchdog(self.watchdog)
            self._soft_start(self._targets(q))
            # the runner builds the tree before the first step: a long watchdog meanwhile
            self._set_watchdog(BRING_UP_WATCHDOG_S)
            self.clock.zero()
            self._walking = True
        except BaseException:
            self.safe_stop()
            self.close()
            raise

    def command(self, q: list[np.ndarray], body: Pose) -> None:
        """Goal positions for the next cycle (`body` is ignored: servos follow joints)."""
        self._command = self._targets(q)

    def step(self) -> None:
        """One bus cycle: goals out, the data block back, every check (BackendFault)."""
        if self.dry_run:
            raise RunError("servo: dry run: the robot does not walk (run without --dry-run)")
        if self._stopped:
            raise RunError("servo: the backend has stopped; start a new run")
        if self._watchdog_units != self._walk_watchdog_units:
            self._set_watchdog(self.watchdog)
        self._cycle(self._command)
        self.history.append((self.cycle, self.clock.time, time.perf_counter()))
        self.cycle += 1

    def sense(self) -> Sensing:
        """Joint angles (rad) and torques (N·m) from the last reading."""
        assert self._desc is not None
        q = [np.zeros(leg.n_joints) for leg in self._desc.legs]
        tau = [np.zeros(leg.n_joints) for leg in self._desc.legs]
        for j in self.joints:
            r = self._readings.get(j.servo_id)
            if r is not None:
                q[j.leg_index][j.joint_index] = j.angle(r.position)
                tau[j.leg_index][j.joint_index] = j.torque(r.current)
        return Sensing(self.time, q, tau)

    def safe_stop(self) -> None:
        """Hold the present pose for `hold_time`, then torque off for all; never raises."""
        if self._stopped:
            return
        self._stopped = True
        self._torque = False
        if not self._torque_sent or self.bus.port is None:
            return  # torque never went on (dry run, or a fault before): nothing to relax
        try:
            self.bus.reset()
            held = self._present_positions()
            if held:
                self._hold(held)
        except KeyboardInterrupt:
            log.warning("safe stop: the hold was cut short (Ctrl-C); torque off now")
        except Exception as exc:  # a safe stop goes on whatever happens
            log.warning("safe stop: holding the pose failed: %s", exc)
        self._relax()

    def close(self) -> None:
        """Stop safely if that has not happened yet, then close the port (idempotent).

        A walk that ended normally (goal, timeout, the tree's own stop) leaves the servos
        holding its last command; closing then holds and relaxes them as `safe_stop` does,
        rather than leaving it to the bus watchdog to drop torque at once.
        """
        if self._torque and not self._stopped:
            self.safe_stop()
        self.bus.close()

    # -- dry run ------------------------------------------------------------------------------

    def survey(self, robot: RobotDescription) -> Survey:
        """Open the port and report on every servo without writing anything (dry run)."""
        self._setup(robot)
        self.bus.open()
        try:
            return survey(self.bus, self.joints, self.limits)
        finally:
            self.close()

    # -- bring-up -----------------------------------------------------------------------------

    def _setup(self, robot: RobotDescription) -> None:
        self._desc = robot
        self.period = robot.control_period
        self.joints = servo_joints(robot)
        self.ids = [j.servo_id for j in self.joints]
        self._by_id = {j.servo_id: j for j in self.joints}
        for j in self.joints:
            lo, hi = j.raw_limits
            if lo < 0 or hi >= COUNTS_PER_REV:
                raise RunError(
                    f"{robot.source}: servo {j.servo_id} ({j.leg} {j.joint}): the joint limits "
                    f"map to raw {lo}..{hi}, outside 0..4095 in position mode; check zero"
                )

    def _warn_latency(self) -> None:
        latency = latency_timer(self.port)
        if latency is not None and latency > 1:
            log.warning(
                "%s: FTDI latency timer is %d ms; set it to 1 ms for a fast bus "
                "(docs/running-on-the-robot.md)",
                self.port,
                latency,
            )

    def _ping_all(self) -> None:
        for j in self.joints:
            model, _, problem = self.bus.ping(j.servo_id)
            if problem is not None:
                raise self._fault(j, f"{problem} to PING (missing, unpowered, wrong ID or baud)")
            if model != MODEL_MX106:
                raise self._fault(j, f"model number {model}, expected {MODEL_MX106} (MX-106(2.0))")

    def _configure(self) -> None:
        """With torque off: answers, return delay, mode, the indirect block, the profile."""
        indirect = b"".join(a.to_bytes(2, "little") for a in indirect_addresses())
        speed = round(min(j.spec.velocity for j in self.joints) / VELOCITY_UNIT_RAD_S)
        accel = round(self.profile_acceleration / ACCELERATION_UNIT_RAD_S2)
        profile = accel.to_bytes(4, "little") + max(1, speed).to_bytes(4, "little")
        for j in self.joints:
            sid = j.servo_id
            # Level 2: every write answers. A servo at level 0/1 does not answer this one.
            problem = self.bus.write_item(sid, "status_return_level", STATUS_RETURN_ALL)
            if problem not in (None, "no answer"):
                raise self._fault(j, f"setting Status Return Level: {problem}")
            bus = self.bus
            self._must(j, "torque off", bus.write_item, sid, "torque_enable", 0)
            self._ensure(j, "return_delay_time", 0)
            self._ensure(j, "operating_mode", POSITION_MODE)
            self._must(j, "indirect addresses", bus.write, sid, ct.INDIRECT_ADDRESS_BASE, indirect)
            at = ct.BY_NAME["profile_acceleration"].address
            self._must(j, "profile", bus.write, sid, at, profile)
            self._must(j, "bus watchdog", bus.write_item, sid, "bus_watchdog", 0)
        self.bus.return_delay = 0.0

    def _ensure(self, j: ServoJoint, name: str, value: int) -> None:
        """Write an (EEPROM) item only where it differs, sparing the EEPROM."""
        sid = j.servo_id
        now, _, problem = self.bus.read_item(sid, name)
        for _ in range(CONFIGURE_TRIES - 1):
            if problem != "no answer":
                break
            now, _, problem = self.bus.read_item(sid, name)
        if problem is not None:
            raise self._fault(j, f"reading {name}: {problem}")
        if now != value:
            self._must(j, name, self.bus.write_item, sid, name, value)

    def _must(self, j: ServoJoint, what: str, send: Callable[..., str | None], *args: Any) -> None:
        """`send(*args)`, one bring-up packet, again while it goes unanswered
        (CONFIGURE_TRIES in all); a fault naming the servo if it still fails."""
        problem = send(*args)
        for _ in range(CONFIGURE_TRIES - 1):
            if problem != "no answer":
                break
            log.info("servo %d: %s unanswered; sending it again", j.servo_id, what)
            problem = send(*args)
        if problem is not None:
            raise self._fault(j, f"{what}: {problem}")

    def _torque_on(self) -> None:
        """Goal := present position (so torque on holds where each joint is), then torque on.

        The goals go one confirmed WRITE per servo, not a SYNC_WRITE: a refused goal is
        named, and a physics-coupled emulator, which advances one period per goal sync write,
        does not let the robot sag for a period before torque is on.
        """
        present = {sid: r.position for sid, r in self._readings.items()}
        self._goals = dict(present)
        for j in self.joints:
            sid = j.servo_id
            self._must(j, "goal := present position", self.bus.write_item, sid, "goal_position",
                       present[sid])  # fmt: skip
        self._torque_sent = True
        for j in self.joints:
            problem = self.bus.write_item(j.servo_id, "torque_enable", 1)
            if problem is not None:
                hint = ""
                if "result fail" in problem:
                    hint = " (a shutdown error is latched: fix the cause, then reboot the servo)"
                raise self._fault(j, f"torque on refused: {problem}{hint}")
        self._torque = True
        self.freeze.reset()

    def _set_watchdog(self, seconds: float) -> None:
        """Bus Watchdog to `seconds`: a servo that hears nothing for that long drops torque
        by itself. One SYNC_WRITE; every reading after it must show the value."""
        units = round(seconds / WATCHDOG_UNIT_S)
        try:
            problem = self.bus.sync_write("bus_watchdog", {sid: units for sid in self.ids})
        except PortLostError as exc:
            raise self._fault(None, f"port lost: {exc}") from None
        if problem is not None:
            raise self._fault(None, f"sync write of the bus watchdog: {problem}")
        self._watchdog_units = units

    def _soft_start(self, target: dict[int, int]) -> None:
        start = {sid: r.position for sid, r in self._readings.items()}
        n = max(1, math.ceil(self.soft_start_time / self.period))
        for k in range(1, n + 1):
            s = k / n
            s = s * s * (3.0 - 2.0 * s)  # smoothstep: no jerk at either end
            goals = {sid: round(start[sid] + s * (target[sid] - start[sid])) for sid in self.ids}
            self._cycle(goals)
        self._command = dict(target)

    def _targets(self, q: list[np.ndarray]) -> dict[int, int]:
        """Goal positions (counts) for joint angles `q`, clipped to the joint limits."""
        out = {}
        for j in self.joints:
            lo, hi = j.raw_limits
            out[j.servo_id] = min(hi, max(lo, j.raw(float(q[j.leg_index][j.joint_index]))))
        return out

    # -- the bus cycle ------------------------------------------------------------------------

    def _pace(self) -> None:
        if not self.pace:
            return
        now = time.perf_counter()
        if self._next is None:
            self._next = now
        elif now < self._next:
            time.sleep(self._next - now)
        elif now - self._next > self.period:
            self.stats["overruns"] += 1
            self._next = now
        self._next += self.period

    def _cycle(self, goals: dict[int, int]) -> None:
        self._pace()
        self._cycle_id += 1
        t0 = time.perf_counter()
        self._held_goals, self._goals = self._goals, goals
        try:
            problem = self.bus.sync_write("goal_position", goals)
            if problem is not None:
                raise self._fault(None, f"sync write of goal positions: {problem}")
            readings = self._group_read()
        except PortLostError as exc:
            raise self._fault(None, f"port lost: {exc}") from None
        self.last_bus_s = time.perf_counter() - t0
        self.stats["cycles"] += 1
        self.stats["bus_s"] += self.last_bus_s
        self._readings = readings
        self._update_clock(readings)
        self._check(readings)

    def _group_read(self) -> dict[int, Reading]:
        """The data block of every servo, with the retry policy (module docstring)."""
        first = self.bus.group_read(self.ids, BLOCK_ADDRESS, BLOCK_SIZE, self.fast_read)
        if all(a.ok for a in first.values()):
            return {sid: a.reading for sid, a in first.items()}  # type: ignore[misc]
        self._update_clock(first)  # what did answer still tells the time
        self.stats["retries"] += 1
        retry = self.bus.group_read(
            self.ids, BLOCK_ADDRESS, BLOCK_SIZE, self.fast_read, RETRY_MARGIN * self.bus.margin
        )
        if all(a.ok for a in retry.values()):
            if self.retry_budget.spend(self._cycle_id):
                sid, problem = _first_failure(first)
                raise self._fault(
                    self._by_id[sid],
                    f"unreliable bus: {self.retry_budget.recent} of the last "
                    f"{self.retry_budget.window} cycles needed a retry (this one: {problem})",
                )
            return {sid: a.reading for sid, a in retry.items()}  # type: ignore[misc]
        raise self._diagnose(first, retry)

    def _diagnose(self, first: Mapping[int, Answer], retry: Mapping[int, Answer]) -> BackendFault:
        """Read the servos that failed alone; name the first that fails alone.

        Candidates: those that failed the first read, in bus order (the first of them is the
        likely culprit: the SDK searching for its packet swallows the ones after it), then
        those that failed only the retry (a retry can fail merely on the first read's late
        packets). The bus is let settle first, and kept fed for the watchdog throughout.
        """
        failed = [sid for sid in self.ids if not first[sid].ok]
        failed += [sid for sid in self.ids if not retry[sid].ok and sid not in failed]
        keep = min(KEEPALIVE_S, self.watchdog / 2)
        self.bus.drain(SETTLE_QUIET_S, SETTLE_LIMIT_S, keepalive_every=keep)
        for sid in failed:
            j = self._by_id[sid]
            self.bus.keepalive()
            # the cycle's own margin: too late for a cycle is what is being looked for
            data, error, problem = self.bus.read(
                sid, BLOCK_ADDRESS, BLOCK_SIZE, patience=LATE_PATIENCE_S, margin=self.bus.margin
            )
            if problem is not None or data is None:
                return self._fault(j, f"{problem} (group read, retry and a read alone)")
            r = decode_block(data, error)
            found = check_reading(r, self.limits, self._torque, j.torque(r.current), j.spec.effort)
            if found is not None:
                return self._fault(j, found)
        sid = failed[0]
        problem = first[sid].problem or retry[sid].problem
        return self._fault(
            self._by_id[sid],
            f"group read failed twice ({problem}), yet the servo answers alone",
        )

    def _update_clock(self, answers: Mapping[int, Reading | Answer]) -> None:
        got = answers.get(self.ids[0])
        reading = got.reading if isinstance(got, Answer) else got
        if reading is None:
            return
        self.clock.update(reading.tick)
        self._clock_wall = time.perf_counter()
        if self._walking and self.clock.stalled >= TICK_STALL_CYCLES:
            raise self._fault(
                self._by_id[self.ids[0]],
                f"Realtime Tick stuck at {reading.tick} ms for {self.clock.stalled} cycles",
            )

    def _check(self, readings: Mapping[int, Reading]) -> None:
        for j in self.joints:
            r = readings[j.servo_id]
            tau = j.torque(r.current)
            problem = check_reading(r, self.limits, self._torque, tau, j.spec.effort)
            if problem is not None:
                raise self._fault(j, problem)
            if self._watchdog_units and r.watchdog != self._watchdog_units:
                raise self._fault(
                    j, f"Bus Watchdog reads {r.watchdog}, expected {self._watchdog_units}"
                )
            if self._torque and self.freeze.cycles:
                # a reading taken just after this cycle's goals went out cannot follow them
                # yet, only the goals the servo had the whole last period to follow
                goal = self._held_goals.get(j.servo_id, self._goals[j.servo_id])
                loaded = abs(tau) > self.freeze_load * j.spec.effort
                n = self.freeze.update(j.servo_id, goal, r.position, loaded)
                if self.freeze.frozen(j.servo_id):
                    away = abs(j.angle(goal) - j.angle(r.position))
                    raise self._fault(
                        j,
                        f"position frozen at {j.angle(r.position):+.3f} rad for {n} "
                        f"cycle{'s' if n != 1 else ''} "
                        f"while the goal is {away:.3f} rad away",
                    )

    def _fault(self, j: ServoJoint | None, text: str) -> BackendFault:
        """A BackendFault for `j` (None: the bus), stamped with the cycle and the moment it
        was found on the servo clock: the last tick read plus the wall time since, because
        a fault found after a retry or a read alone comes well after the cycle's tick."""
        t = None
        if self.clock.started:
            t = self.clock.time + max(0.0, time.perf_counter() - self._clock_wall)
        fault = BackendFault(
            text,
            servo_id=None if j is None else j.servo_id,
            leg=None if j is None else j.leg,
            joint=None if j is None else j.joint,
            time=t,
            cycle=self.cycle if self._walking else None,
        )
        self.fault, self.fault_wall = fault, time.perf_counter()
        return fault

    # -- safe stop ----------------------------------------------------------------------------

    def _present_positions(self) -> dict[int, int]:
        """Present Position of every servo that still answers (a group read, then alone)."""
        try:
            answers = self.bus.group_read(self.ids, BLOCK_ADDRESS, BLOCK_SIZE, self.fast_read)
        except PortLostError as exc:
            log.warning("safe stop: port lost (%s); the bus watchdog relaxes the servos", exc)
            return {}
        held = {sid: a.reading.position for sid, a in answers.items() if a.reading is not None}
        for sid in self.ids:
            if sid in held:
                continue
            try:
                self.bus.keepalive()
                data, error, problem = self.bus.read(sid, BLOCK_ADDRESS, BLOCK_SIZE)
            except PortLostError:
                return held
            if data is not None and problem is None:
                held[sid] = decode_block(data, error).position
            else:
                log.warning("safe stop: servo %d does not answer (%s); not held", sid, problem)
        return held

    def _hold(self, held: dict[int, int]) -> None:
        """Goal := present for `hold_time`, re-sent every period (feeds the watchdog)."""
        end = time.perf_counter() + self.hold_time
        while True:
            problem = self.bus.sync_write("goal_position", held)
            if problem is not None:
                log.warning("safe stop: holding the pose: %s", problem)
            left = end - time.perf_counter()
            if left <= 0:
                return
            time.sleep(min(self.period, left))

    def _relax(self) -> None:
        """Torque off: one broadcast write, then a confirmed write per servo."""
        try:
            self.bus.reset()
            self.bus.write_item(BROADCAST_ID, "torque_enable", 0, answer=False)
        except PortLostError as exc:
            log.warning("safe stop: port lost (%s); the bus watchdog relaxes the servos", exc)
            return
        except BaseException as exc:  # go on to the confirmed writes
            log.warning("safe stop: broadcast torque off failed: %r", exc)
        for j in self.joints:
            try:
                problem = self.bus.write_item(j.servo_id, "torque_enable", 0)
            except PortLostError as exc:
                log.warning("safe stop: port lost (%s) during torque off", exc)
                return
            except BaseException as exc:  # a Ctrl-C must not stop torque off
                self.bus.reset()
                problem = repr(exc)
            if problem is not None:
                log.warning(
                    "safe stop: servo %d (%s %s): torque off not confirmed: %s",
                    j.servo_id,
                    j.leg,
                    j.joint,
                    problem,
                )


def _first_failure(answers: Mapping[int, Answer]) -> tuple[int, str | None]:
    """The first servo in bus order whose answer failed, and why."""
    for sid, a in answers.items():
        if not a.ok:
            return sid, a.problem
    raise ValueError("no failure")
