"""A bus of emulated MX-106(2.0) servos answering DYNAMIXEL Protocol 2.0 on a pseudo-terminal.

`ServoBus` holds one `Servo` per bus ID (from a robot description or a list) and answers
instruction packets: PING (unicast and broadcast), READ, WRITE, REG_WRITE + ACTION, REBOOT,
CLEAR, FACTORY_RESET, SYNC_READ, SYNC_WRITE, FAST_SYNC_READ, BULK_READ, BULK_WRITE and
FAST_BULK_READ. It honours Status Return Level (0: PING only, 1: PING and reads, 2: all),
Return Delay Time (a real delay with `wire_timing=True`, which also paces every response to the
baud rate), indirect addressing (indirect data n reads and writes the byte at indirect address
n), the bus watchdog, and Shutdown (a hardware error whose bit is in Shutdown drops torque until
REBOOT; the alert bit 0x80 is set in every status packet while Hardware Error Status is not 0).
A packet with a bad CRC addressed to one servo is answered with the CRC error (error number 3,
as the e-manual's status-packet error table gives it), a broadcast one is ignored.

The joint model has no physics: with torque on, Present Position moves towards Goal Position at
Profile Velocity (Velocity Limit when 0; units 0.229 rev/min), Present Velocity is that speed,
Moving is set while the distance exceeds Moving Threshold, and Present Current is a
configurable load (mA, 3.36 mA per unit) while torque is on, 0 otherwise.

Physics mode (``--physics pybullet``): the joints are a simulated robot's instead
(`bt_probe.dxl.physics_link`, behind the `Joints` hook of `ServoBus`). Time is lock-step: each
SYNC_WRITE or BULK_WRITE that writes Goal Position (address 116, or an indirect address mapped
to it) applies every servo's goal as its joint target and advances the simulation by exactly
one control period; nothing moves before the first one. Present Position, Velocity and Current
are the simulation's, Realtime Tick is simulated time (ms), and so are the fault windows
(``t=``, ``until=``: the walk's clock); the bus watchdog stays on the wall clock. A servo with
torque off (or not in a position mode) goes limp in the simulation; freeze holds the joint and
its Present Position where they were; load=MA still overrides Present Current.

Deviation from the device, kept deliberately simple: when the bus watchdog expires (no
instruction packet for this servo within Bus Watchdog x 20 ms while torque is on) the servo
drops torque and Bus Watchdog reads 255 (the watchdog error); writing Bus Watchdog clears it.
REBOOT answers first, then clears Hardware Error Status and restores the RAM area's defaults
(torque off; Present Position is kept, Goal Position is set to it).

Faults on demand, `Fault.parse(spec)`; the grammar::

    spec   := [target ":"] kind ["=" value] ["@" cond ("," cond)*]
    target := "id=" ID ("," ID)*          servos hit (default: every servo)
    kind   := silent                      the servo answers nothing (it still hears writes)
            | hw=BITS                     set Hardware Error Status bits once, at t; BITS is
                                          "+"-joined: overload, overheating, voltage,
                                          encoder, shock
            | crc                         a response goes out with a corrupted CRC
            | drop                        a response is not sent
            | late=MS                     a response is sent MS milliseconds late
            | stray                       1-8 garbage bytes go out before a response
            | freeze                      Present Position stops following the goal
            | load=MA                     Present Current shows MA milliamperes of load
    cond   := t=SECONDS                   active from SECONDS after the bus started (default 0)
            | until=SECONDS               active until SECONDS after the start
            | p=PROB                      per response (crc, drop, late, stray), the chance

e.g. ``id=12:silent@t=3``, ``id=5:hw=overload@t=2``, ``crc@p=0.1``, ``late=20@p=0.5,t=1``.

Run it as its own process, ``bt-probe emulate`` (`bt_probe.cli.emulate`): it prints the pty
path on the first line of stdout and serves until SIGINT or SIGTERM. (The SDK busy-waits; an
emulator thread in the same process fights it for the GIL.) This module imports no simulator:
in physics mode the command line builds the backend and hands it in.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import select
import time
import tty
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from bt_probe.dxl import control_table as ct
from bt_probe.dxl import protocol as p
from bt_probe.dxl.joints import JointGoal, Joints
from bt_probe.dxl.units import (
    COUNTS_PER_REV,
    CURRENT_UNIT_MA,
    RETURN_DELAY_UNIT_S,
    VELOCITY_UNIT_RPM,
    WATCHDOG_UNIT_S,
)

if TYPE_CHECKING:
    from bt_probe.model.robot_description import RobotDescription

WATCHDOG_ERROR = 0xFF

_KINDS = ("silent", "hw", "crc", "drop", "late", "stray", "freeze", "load")
_PER_RESPONSE = ("crc", "drop", "late", "stray")


class FaultSpecError(ValueError):
    """A fault spec that does not follow the grammar; the message names the spec."""


@dataclass(frozen=True)
class Fault:
    """One fault: what, on which servos, from when, until when and how often."""

    kind: str
    ids: frozenset[int] | None = None
    value: float | int | None = None
    t: float = 0.0
    until: float | None = None
    p: float = 1.0
    spec: str = ""

    @classmethod
    def parse(cls, spec: str) -> Fault:
        """Parse a spec string (grammar in the module docstring); FaultSpecError if malformed."""
        text = spec.strip()

        def bad(why: str) -> FaultSpecError:
            return FaultSpecError(f"fault {spec!r}: {why}")

        ids: frozenset[int] | None = None
        body, _, conds = text.partition("@")
        if ":" in body:
            target, _, body = body.partition(":")
            if not target.startswith("id="):
                raise bad("the target must be id=N[,N...]")
            try:
                ids = frozenset(int(x) for x in target[3:].split(","))
            except ValueError:
                raise bad("servo IDs must be integers") from None
            if not ids or any(not 0 <= i <= p.MAX_ID for i in ids):
                raise bad(f"servo IDs must be 0..{p.MAX_ID}")
        kind, eq, raw = body.partition("=")
        kind = kind.strip()
        if kind not in _KINDS:
            raise bad(f"unknown kind {kind!r} (kinds: {', '.join(_KINDS)})")
        value: float | int | None = None
        if kind == "hw":
            if not eq or not raw:
                raise bad("hw needs bits, e.g. hw=overload+voltage")
            bits = 0
            for name in raw.split("+"):
                if name not in ct.HW_BITS:
                    raise bad(f"unknown hardware error {name!r} (known: {', '.join(ct.HW_BITS)})")
                bits |= ct.HW_BITS[name]
            value = bits
        elif kind in ("late", "load"):
            if not eq:
                raise bad(f"{kind} needs a value, e.g. {kind}=20")
            try:
                value = float(raw)
            except ValueError:
                raise bad(f"{kind} value {raw!r} is not a number") from None
            if kind == "late" and value < 0:
                raise bad("late must be >= 0 ms")
        elif eq:
            raise bad(f"{kind} takes no value")
        t, until, prob = 0.0, None, 1.0
        if conds:
            for cond in conds.split(","):
                key, eq2, val = cond.partition("=")
                try:
                    num = float(val)
                except ValueError:
                    raise bad(f"condition {cond!r} needs a number") from None
                if not eq2:
                    raise bad(f"condition {cond!r} must be key=value")
                if key == "t":
                    t = num
                elif key == "until":
                    until = num
                elif key == "p":
                    if not 0.0 <= num <= 1.0:
                        raise bad("p must be within 0..1")
                    if kind not in _PER_RESPONSE:
                        raise bad(f"p applies to {', '.join(_PER_RESPONSE)} only")
                    prob = num
                else:
                    raise bad(f"unknown condition {key!r} (t, until, p)")
        return cls(kind, ids, value, t, until, prob, text)

    def hits(self, servo_id: int | None) -> bool:
        """Whether the fault targets `servo_id` (None: a bus-level packet, hit by untargeted)."""
        if self.ids is None:
            return True
        return servo_id is not None and servo_id in self.ids

    def active(self, elapsed: float) -> bool:
        """Whether the fault's time window holds `elapsed` seconds after the start."""
        return elapsed >= self.t and (self.until is None or elapsed < self.until)


@dataclass
class Servo:
    """One emulated MX-106(2.0): its control table and a little state beside it."""

    mem: bytearray
    position: float
    load_ma: float = 0.0
    registered: tuple[int, bytes] | None = None
    watchdog_error: bool = False
    last_heard: float = 0.0
    fired: set[int] = field(default_factory=set)

    @classmethod
    def new(cls, servo_id: int, position: int = 2048, load_ma: float = 0.0) -> Servo:
        """A servo at factory defaults with `servo_id`, standing at `position`."""
        mem = ct.default_table()
        ct.put(mem, "id", servo_id)
        ct.put(mem, "present_position", position)
        ct.put(mem, "goal_position", position)
        return cls(mem, float(position), load_ma)

    @property
    def id(self) -> int:
        """Bus ID (Control table item ID)."""
        return self.mem[7]

    def get(self, name: str) -> int:
        """Value of control table item `name`."""
        return ct.get(self.mem, name)

    def put(self, name: str, value: int) -> None:
        """Set item `name` (the servo's own update, no access checks)."""
        ct.put(self.mem, name, value)

    @property
    def torque(self) -> bool:
        """Whether Torque Enable is 1."""
        return self.mem[64] == 1

    def error_byte(self, error: int = 0) -> int:
        """The status error byte: `error` plus the alert bit when a hardware error is latched."""
        return error | (p.ERR_ALERT if self.mem[70] else 0)

    # -- memory access with indirect addressing --------------------------------------------

    def _physical(self, address: int) -> int:
        """The address a byte access at `address` really touches (indirect data redirect)."""
        base, n = ct.INDIRECT_DATA_BASE, ct.INDIRECT_COUNT
        if base <= address < base + n:
            k = address - base
            return p.u16(bytes(self.mem), ct.INDIRECT_ADDRESS_BASE + 2 * k)
        return address

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """(error number, data) for a read of `length` bytes at `address`."""
        if length < 0 or address < 0 or address + length > ct.TABLE_SIZE:
            return p.ERR_ACCESS, b""
        out = bytearray()
        for a in range(address, address + length):
            phys = self._physical(a)
            out.append(self.mem[phys] if phys < ct.TABLE_SIZE else 0)
        return 0, bytes(out)

    def touches(self, address: int, length: int, name: str) -> bool:
        """Whether a write of `length` bytes at `address` reaches item `name` (via indirect too)."""
        it = ct.BY_NAME[name]
        return any(
            it.address <= self._physical(a) < it.end for a in range(address, address + length)
        )

    def write(self, address: int, data: bytes) -> int:
        """Apply a write if every byte of it is allowed; the error number (0 when done)."""
        if address < 0 or address + len(data) > ct.TABLE_SIZE or not data:
            return p.ERR_ACCESS if data else p.ERR_DATA_LENGTH
        runs: list[tuple[int, bytearray]] = []
        for i, b in enumerate(data):
            phys = self._physical(address + i)
            if phys >= ct.TABLE_SIZE:
                return p.ERR_ACCESS
            if runs and runs[-1][0] + len(runs[-1][1]) == phys:
                runs[-1][1].append(b)
            else:
                runs.append((phys, bytearray([b])))
        trial = bytearray(self.mem)
        for start, chunk in runs:
            err = ct.check_write(trial, start, bytes(chunk))
            if err:
                return err
            trial[start : start + len(chunk)] = chunk
        written = {it.name for start, chunk in runs for it in ct.items_in(start, len(chunk))}
        turning_on = "torque_enable" in written and trial[64] == 1 and not self.torque
        if turning_on and self.mem[70] & self.mem[63]:
            return p.ERR_RESULT_FAIL  # shutdown latched: torque stays off until REBOOT
        if self.watchdog_error and written & set(ct.GOAL_ITEMS):
            return p.ERR_RESULT_FAIL  # goal values are locked while the watchdog error holds
        if "bus_watchdog" in written:
            self.watchdog_error = False
        self.mem[:] = trial
        return 0

    # -- lifecycle --------------------------------------------------------------------------

    def raise_hardware_error(self, bits: int) -> None:
        """Latch Hardware Error Status bits; drop torque when Shutdown names one of them."""
        self.mem[70] |= bits & 0xFF
        if bits & ct.HW_INPUT_VOLTAGE:
            self.put("present_input_voltage", 170)
        if bits & ct.HW_OVERHEATING:
            self.put("present_temperature", 85)
        if self.mem[70] & self.mem[63]:
            self.mem[64] = 0

    def reboot(self) -> None:
        """Restart: RAM to defaults, hardware error cleared, torque off; EEPROM kept."""
        fresh = ct.default_table()
        here = round(self.position)
        for it in ct.ITEMS:
            if it.area == "RAM":
                self.mem[it.address : it.end] = fresh[it.address : it.end]
        self.put("goal_position", here)
        self.put("present_position", here)
        self.registered = None
        self.watchdog_error = False

    def factory_reset(self, option: int) -> None:
        """FACTORY_RESET: 0xFF everything, 0x01 all but ID, 0x02 all but ID and baud rate."""
        keep_id, keep_baud = self.mem[7], self.mem[8]
        here = round(self.position)
        self.mem[:] = ct.default_table()
        if option in (0x01, 0x02):
            self.mem[7] = keep_id
        if option == 0x02:
            self.mem[8] = keep_baud
        self.put("goal_position", here)
        self.put("present_position", here)
        self.registered = None

    def step(self, dt: float, now_ms: int, frozen: bool, load_ma: float | None) -> None:
        """Advance the joint model by `dt` seconds."""
        self.put("realtime_tick", now_ms % 32768)
        if dt <= 0:
            return  # two steps within one clock tick: keep the last velocity and flags
        goal = self.get("goal_position")
        speed = 0.0
        mode = self.mem[11]
        if self.torque and not frozen:
            if mode in (3, 4, 5):
                limit = self.get("profile_velocity") or self.get("velocity_limit")
                err = goal - self.position
                if limit <= 0:
                    step = err
                else:
                    vmax = limit * VELOCITY_UNIT_RPM / 60.0 * COUNTS_PER_REV
                    step = max(-vmax * dt, min(vmax * dt, err))
                self.position += step
                speed = step / dt
            elif mode == 1:
                vmax = self.get("velocity_limit")
                v = max(-vmax, min(vmax, self.get("goal_velocity")))
                speed = v * VELOCITY_UNIT_RPM / 60.0 * COUNTS_PER_REV
                self.position += speed * dt
        self.position = max(-(2.0**31), min(2.0**31 - 1, self.position))
        if mode == 3:
            self.position = max(0.0, min(4095.0, self.position))
        self._publish(speed, self.load_ma if load_ma is None else load_ma, frozen)

    def sensed(
        self,
        now_ms: int,
        position: float,
        speed: float,
        current_ma: float,
        frozen: bool,
        load_ma: float | None,
    ) -> None:
        """Physics mode: show a simulated joint's readings (counts, counts/s, mA).

        A frozen servo keeps showing the position it had (its joint is held there too).
        """
        self.put("realtime_tick", now_ms % 32768)
        if frozen:
            speed = 0.0
        else:
            self.position = max(-(2.0**31), min(2.0**31 - 1, position))
        self._publish(speed, current_ma if load_ma is None else load_ma, frozen)

    def _publish(self, speed: float, load_ma: float, frozen: bool) -> None:
        """Present Position/Velocity/Current and Moving from the joint state (counts/s, mA)."""
        goal = self.get("goal_position")
        self.put("present_position", round(self.position))
        self.put("present_velocity", round(speed * 60.0 / COUNTS_PER_REV / VELOCITY_UNIT_RPM))
        moving = abs(goal - self.position) > self.get("moving_threshold") and self.torque
        self.mem[122] = 1 if (moving and not frozen) else 0
        current = round(load_ma / CURRENT_UNIT_MA) if self.torque else 0
        limit = self.get("current_limit")
        self.put("present_current", max(-limit, min(limit, current)))


Response = tuple[int | None, bytes]
"""(servo ID the response comes from, or None for a bus-level packet; the bytes)."""


class ServoBus:
    """Emulated servos on one bus, answering instruction packets."""

    def __init__(
        self,
        servos: dict[int, int] | Iterable[int],
        faults: Iterable[Fault | str] = (),
        *,
        baud: int = 1_000_000,
        wire_timing: bool = False,
        load_ma: float = 0.0,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
        joints: Joints | None = None,
    ) -> None:
        """`servos`: IDs, or {ID: initial position count}; faults as `Fault`s or spec strings.

        `joints`: an external joint model (physics mode); None for the built-in one.
        """
        positions = dict(servos) if isinstance(servos, dict) else {i: 2048 for i in servos}
        self.servos: dict[int, Servo] = {}
        baud_code = {v: k for k, v in ct.BAUD_RATES.items()}.get(baud)
        for sid in sorted(positions):
            servo = Servo.new(sid, positions[sid], load_ma)
            if baud_code is not None:
                servo.mem[8] = baud_code
            self.servos[sid] = servo
        self.faults = [f if isinstance(f, Fault) else Fault.parse(f) for f in faults]
        self.baud = baud
        self.wire_timing = wire_timing
        self.rng = random.Random(seed)
        self.clock = clock
        self.joints = joints
        self.t0 = clock()
        self._last_step = self.t0
        for servo in self.servos.values():
            servo.last_heard = self.t0
        self.parser = p.PacketParser()
        self.stats = {"packets": 0, "crc_errors": 0, "responses": 0, "periods": 0}

    @classmethod
    def from_robot(cls, robot: RobotDescription, **kwargs: Any) -> ServoBus:
        """One servo per joint of a `RobotDescription`, standing at the joint's rest angle."""
        positions = {}
        for leg in robot.legs:
            for j in leg.joints:
                counts = j.zero + j.direction * round(j.rest / (2 * math.pi) * COUNTS_PER_REV)
                positions[j.servo_id] = int(min(4095, max(0, counts)))
        return cls(positions, **kwargs)

    # -- time, faults ------------------------------------------------------------------------

    def elapsed(self, now: float | None = None) -> float:
        """Seconds on the faults' clock: since the bus started, or simulated (physics mode)."""
        if self.joints is not None:
            return self.joints.time
        return (self.clock() if now is None else now) - self.t0

    def _active(self, kind: str, servo_id: int | None, elapsed: float) -> list[Fault]:
        return [f for f in self.faults if f.kind == kind and f.hits(servo_id) and f.active(elapsed)]

    def is_silent(self, servo_id: int, elapsed: float | None = None) -> bool:
        """Whether a silent fault mutes `servo_id` now."""
        el = self.elapsed() if elapsed is None else elapsed
        return bool(self._active("silent", servo_id, el))

    def step(self, now: float | None = None, idle: bool = False) -> None:
        """Advance the joint models, fire due faults and run the bus watchdogs.

        `idle`: a call between packets. In physics mode the readings are then left as they
        are: they change only with a physics period or a packet, and both publish them.
        """
        now = self.clock() if now is None else now
        dt = max(0.0, now - self._last_step)
        self._last_step = now
        el = self.elapsed(now)
        now_ms = round(el * 1000) if self.joints is not None else int(el * 1000)
        for sid, servo in self.servos.items():
            for k, f in enumerate(self.faults):
                if f.kind == "hw" and f.hits(sid) and f.active(el) and k not in servo.fired:
                    servo.fired.add(k)
                    servo.raise_hardware_error(int(f.value or 0))
            wd = servo.mem[98]
            if (
                servo.torque
                and not servo.watchdog_error
                and 0 < wd <= 127
                and now - servo.last_heard > wd * WATCHDOG_UNIT_S
            ):
                servo.watchdog_error = True
                servo.mem[64] = 0
                servo.mem[98] = WATCHDOG_ERROR
            if idle and self.joints is not None:
                continue
            frozen = bool(self._active("freeze", sid, el))
            loads = self._active("load", sid, el)
            value = loads[-1].value if loads else None
            load = None if value is None else float(value)
            if self.joints is not None:
                servo.sensed(now_ms, *self.joints.present(sid), frozen, load)
            else:
                servo.step(dt, now_ms, frozen, load)

    def _advance_physics(self) -> None:
        """Physics mode: every servo's goal to its joint, then one control period of physics.

        Called from a write handler, after `handle` has fired due faults and run the
        watchdogs, so a servo that has just lost torque is limp for this period. A frozen
        servo's joint is held at the position it shows; a servo with torque off, or in a mode
        other than position control (3, 4, 5), goes limp.
        """
        if self.joints is None:
            return
        el = self.elapsed()
        goals: dict[int, JointGoal] = {}
        for sid, servo in self.servos.items():
            frozen = bool(self._active("freeze", sid, el))
            limit = servo.get("profile_velocity") or servo.get("velocity_limit")
            goals[sid] = JointGoal(
                round(servo.position) if frozen else servo.get("goal_position"),
                limit * VELOCITY_UNIT_RPM / 60.0 * COUNTS_PER_REV,
                servo.torque and servo.mem[11] in (3, 4, 5),
            )
        self.joints.apply_goals(goals)
        self.stats["periods"] += 1
        self.step(self.clock())

    # -- packets -----------------------------------------------------------------------------

    def feed(self, data: bytes) -> list[Response]:
        """Bytes from the controller in, responses out (in bus order)."""
        out: list[Response] = []
        for item in self.parser.feed(data):
            out.extend(self.handle(item))
        return out

    def handle(self, pkt: p.Packet | p.CrcMismatch) -> list[Response]:
        """Answer one parsed packet (or CRC mismatch)."""
        now = self.clock()
        self.step(now)
        el = self.elapsed(now)
        if isinstance(pkt, p.CrcMismatch):
            self.stats["crc_errors"] += 1
            servo = self.servos.get(pkt.id)
            if servo is None or self.is_silent(pkt.id, el):
                return []
            if servo.mem[68] < 2 and pkt.instruction not in (p.PING, p.READ):
                return []
            return [(pkt.id, p.status_packet(pkt.id, servo.error_byte(p.ERR_CRC)))]
        self.stats["packets"] += 1
        targets = self._heard_by(pkt)
        for sid in targets:
            self.servos[sid].last_heard = now
        handler = _HANDLERS.get(pkt.instruction)
        if handler is None:
            if pkt.id in self.servos and not self.is_silent(pkt.id, el):
                s = self.servos[pkt.id]
                return [(pkt.id, p.status_packet(pkt.id, s.error_byte(p.ERR_INSTRUCTION)))]
            return []
        responses = handler(self, pkt)
        return [(sid, raw) for sid, raw in responses if sid is None or not self.is_silent(sid, el)]

    def _heard_by(self, pkt: p.Packet) -> list[int]:
        if pkt.id == p.BROADCAST_ID:
            return list(self.servos)
        return [pkt.id] if pkt.id in self.servos else []

    def _status(self, servo: Servo, error: int = 0, params: bytes = b"") -> Response:
        return servo.id, p.status_packet(servo.id, servo.error_byte(error), params)

    def _reply(
        self, pkt: p.Packet, servo: Servo, error: int, params: bytes = b"", level: int | None = None
    ) -> list[Response]:
        """A unicast answer, if the instruction earns one under Status Return Level.

        `level`: the Status Return Level the packet arrived under (a write may change it).
        """
        if pkt.id == p.BROADCAST_ID:
            return []
        level = servo.mem[68] if level is None else level
        if pkt.instruction == p.PING or (pkt.instruction == p.READ and level >= 1) or level >= 2:
            return [self._status(servo, error, params)]
        return []

    def _targets(self, pkt: p.Packet) -> list[Servo]:
        if pkt.id == p.BROADCAST_ID:
            return list(self.servos.values())
        servo = self.servos.get(pkt.id)
        return [servo] if servo is not None else []

    def _rekey(self) -> None:
        self.servos = {s.id: s for s in sorted(self.servos.values(), key=lambda s: s.id)}

    def _ping(self, pkt: p.Packet) -> list[Response]:
        out = []
        for servo in self._targets(pkt):
            params = p.le_bytes(servo.get("model_number"), 2) + bytes([servo.mem[6]])
            out.append(self._status(servo, 0, params))
        return out

    def _read(self, pkt: p.Packet) -> list[Response]:
        servo = self.servos.get(pkt.id)
        if servo is None:
            return []
        if len(pkt.params) != 4:
            return self._reply(pkt, servo, p.ERR_DATA_LENGTH)
        err, data = servo.read(p.u16(pkt.params, 0), p.u16(pkt.params, 2))
        return self._reply(pkt, servo, err, data)

    def _write(self, pkt: p.Packet) -> list[Response]:
        out = []
        for servo in self._targets(pkt):
            if len(pkt.params) < 3:
                out += self._reply(pkt, servo, p.ERR_DATA_LENGTH)
                continue
            level = servo.mem[68]
            err = servo.write(p.u16(pkt.params, 0), pkt.params[2:])
            out += self._reply(pkt, servo, err, level=level)
        self._rekey()
        return out

    def _reg_write(self, pkt: p.Packet) -> list[Response]:
        out = []
        for servo in self._targets(pkt):
            if len(pkt.params) < 3:
                out += self._reply(pkt, servo, p.ERR_DATA_LENGTH)
                continue
            servo.registered = (p.u16(pkt.params, 0), bytes(pkt.params[2:]))
            servo.mem[69] = 1
            out += self._reply(pkt, servo, 0)
        return out

    def _action(self, pkt: p.Packet) -> list[Response]:
        out = []
        for servo in self._targets(pkt):
            err = 0
            if servo.registered is None:
                err = p.ERR_RESULT_FAIL
            else:
                address, data = servo.registered
                servo.registered = None
                servo.mem[69] = 0
                err = servo.write(address, data)
            out += self._reply(pkt, servo, err)
        self._rekey()
        return out

    def _clear(self, pkt: p.Packet) -> list[Response]:
        out = []
        for servo in self._targets(pkt):
            out += self._reply(pkt, servo, 0)
        return out

    def _factory_reset(self, pkt: p.Packet) -> list[Response]:
        out = []
        option = pkt.params[0] if pkt.params else 0xFF
        for servo in self._targets(pkt):
            if servo.torque:
                out += self._reply(pkt, servo, p.ERR_ACCESS)
                continue
            out += self._reply(pkt, servo, 0)
            servo.factory_reset(option)
        self._rekey()
        return out

    def _sync_ids(self, pkt: p.Packet) -> tuple[int, int, bytes] | None:
        if pkt.id != p.BROADCAST_ID or len(pkt.params) < 5:
            return None
        return p.u16(pkt.params, 0), p.u16(pkt.params, 2), pkt.params[4:]

    def _sync_read(self, pkt: p.Packet) -> list[Response]:
        parsed = self._sync_ids(pkt)
        if parsed is None:
            return []
        address, length, ids = parsed
        out = []
        for sid in ids:
            servo = self.servos.get(sid)
            if servo is None or servo.mem[68] < 1:
                continue
            err, data = servo.read(address, length)
            out.append(self._status(servo, err, data))
        return out

    def _fast_blocks(self, reads: list[tuple[int, int, int]]) -> list[Response]:
        """One status packet (ID 0xFE) of blocks ERR ID DATA CRC, the last CRC the packet's."""
        el = self.elapsed()
        blocks: list[tuple[int, bytes]] = []
        for sid, address, length in reads:
            servo = self.servos.get(sid)
            if servo is None or servo.mem[68] < 1 or self.is_silent(sid, el):
                continue  # a missing servo breaks the chain: its block is simply absent
            err, data = servo.read(address, length)
            blocks.append((servo.error_byte(err), bytes([sid]) + data))
        if not blocks:
            return []
        # LEN: INST + for every block ERR ID DATA CRC (the last block's CRC is the packet CRC)
        length = 1 + sum(1 + len(b) + 2 for _, b in blocks)
        raw = bytearray(p.HEADER + bytes([p.BROADCAST_ID, length & 0xFF, length >> 8, p.STATUS]))
        for k, (err, body) in enumerate(blocks):
            raw += bytes([err]) + body
            crc = p.crc16(raw)
            if k < len(blocks) - 1:
                raw += bytes([crc & 0xFF, crc >> 8])
        crc = p.crc16(raw)
        raw += bytes([crc & 0xFF, crc >> 8])
        return [(None, bytes(raw))]

    def _fast_sync_read(self, pkt: p.Packet) -> list[Response]:
        parsed = self._sync_ids(pkt)
        if parsed is None:
            return []
        address, length, ids = parsed
        return self._fast_blocks([(sid, address, length) for sid in ids])

    def _sync_write(self, pkt: p.Packet) -> list[Response]:
        parsed = self._sync_ids(pkt)
        if parsed is None:
            return []
        address, length, rest = parsed
        step = 1 + length
        if length == 0 or len(rest) % step:
            return []
        goal = False
        for k in range(0, len(rest), step):
            servo = self.servos.get(rest[k])
            if servo is not None:
                servo.write(address, rest[k + 1 : k + step])
                goal = goal or servo.touches(address, length, "goal_position")
        self._rekey()
        if goal:
            self._advance_physics()
        return []

    def _bulk_entries(self, pkt: p.Packet) -> list[tuple[int, int, int]]:
        if pkt.id != p.BROADCAST_ID or len(pkt.params) % 5:
            return []
        prm = pkt.params
        return [(prm[k], p.u16(prm, k + 1), p.u16(prm, k + 3)) for k in range(0, len(prm), 5)]

    def _bulk_read(self, pkt: p.Packet) -> list[Response]:
        out = []
        for sid, address, length in self._bulk_entries(pkt):
            servo = self.servos.get(sid)
            if servo is None or servo.mem[68] < 1:
                continue
            err, data = servo.read(address, length)
            out.append(self._status(servo, err, data))
        return out

    def _fast_bulk_read(self, pkt: p.Packet) -> list[Response]:
        return self._fast_blocks(self._bulk_entries(pkt))

    def _bulk_write(self, pkt: p.Packet) -> list[Response]:
        if pkt.id != p.BROADCAST_ID:
            return []
        prm, k = pkt.params, 0
        goal = False
        while k + 5 <= len(prm):
            sid, address, length = prm[k], p.u16(prm, k + 1), p.u16(prm, k + 3)
            data = prm[k + 5 : k + 5 + length]
            if len(data) != length:
                break
            servo = self.servos.get(sid)
            if servo is not None and length:
                servo.write(address, data)
                goal = goal or servo.touches(address, length, "goal_position")
            k += 5 + length
        self._rekey()
        if goal:
            self._advance_physics()
        return []

    # -- the wire ----------------------------------------------------------------------------

    def transmit(self, responses: list[Response], write: Callable[[bytes], object]) -> None:
        """Send responses through `write`, applying wire timing and per-response faults."""
        el = self.elapsed()
        for sid, raw in responses:
            data = bytearray(raw)
            if self.wire_timing:
                servo = self.servos.get(sid) if sid is not None else None
                delay = (servo.mem[9] if servo else 0) * RETURN_DELAY_UNIT_S
                time.sleep(delay + len(data) * 10.0 / self.baud)
            if self._roll("drop", sid, el):
                continue
            for f in self._active("late", sid, el):
                if self.rng.random() < f.p:
                    time.sleep(float(f.value or 0) / 1000.0)
            if self._roll("crc", sid, el):
                data[-1] ^= 0xA5
            if self._roll("stray", sid, el):
                noise = bytes(self.rng.randrange(256) for _ in range(self.rng.randint(1, 8)))
                data[:0] = noise
            self.stats["responses"] += 1
            write(bytes(data))

    def _roll(self, kind: str, sid: int | None, el: float) -> bool:
        return any(self.rng.random() < f.p for f in self._active(kind, sid, el))

    def serve(
        self,
        port: PtyPort,
        should_stop: Callable[[], bool] = lambda: False,
        poll: float = 0.002,
        stop_on_hangup: bool = False,
    ) -> None:
        """Answer packets arriving on `port` until `should_stop()` is true.

        `stop_on_hangup`: also return when the client closes the pty after it has sent a
        packet (only seen when the port does not hold the slave side itself).
        """
        while not should_stop():
            try:
                ready, _, _ = select.select([port.master], [], [], poll)
            except InterruptedError:
                continue
            if ready:
                try:
                    data = os.read(port.master, 4096)
                except (BlockingIOError, InterruptedError):
                    data = b""
                except OSError:
                    if stop_on_hangup and self.stats["packets"]:
                        return  # the client that talked to us has closed the pty
                    time.sleep(poll)  # EIO while no client holds the slave open
                    continue
                if data:
                    self.transmit(self.feed(data), port.write)
                    continue
            self.step(idle=True)


def _reboot(bus: ServoBus, pkt: p.Packet) -> list[Response]:
    """REBOOT: answer, then restart. A hw fault fired before does not fire again."""
    out = []
    for servo in bus._targets(pkt):
        out += bus._reply(pkt, servo, 0)
        servo.reboot()  # answered first (with the alert bit still set), then restarted
    return out


_HANDLERS: dict[int, Callable[[ServoBus, p.Packet], list[Response]]] = {
    p.PING: ServoBus._ping,
    p.READ: ServoBus._read,
    p.WRITE: ServoBus._write,
    p.REG_WRITE: ServoBus._reg_write,
    p.ACTION: ServoBus._action,
    p.REBOOT: _reboot,
    p.CLEAR: ServoBus._clear,
    p.FACTORY_RESET: ServoBus._factory_reset,
    p.SYNC_READ: ServoBus._sync_read,
    p.SYNC_WRITE: ServoBus._sync_write,
    p.FAST_SYNC_READ: ServoBus._fast_sync_read,
    p.BULK_READ: ServoBus._bulk_read,
    p.BULK_WRITE: ServoBus._bulk_write,
    p.FAST_BULK_READ: ServoBus._fast_bulk_read,
}


class PtyPort:
    """A pseudo-terminal pair in raw mode: the emulator holds the master, clients open `path`.

    The slave side stays open here too, so a client closing and reopening it never leaves the
    master without a peer.
    """

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        self.path = os.ttyname(self.slave)

    def release_slave(self) -> None:
        """Close this side's slave descriptor, so a client closing the pty is seen (EIO)."""
        if self.slave >= 0:
            with contextlib.suppress(OSError):
                os.close(self.slave)
            self.slave = -1

    def write(self, data: bytes) -> None:
        """Send bytes to the client."""
        view = memoryview(data)
        while view:
            n = os.write(self.master, view)
            view = view[n:]

    def close(self) -> None:
        """Close both ends."""
        for fd in (self.master, self.slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)

    def __enter__(self) -> PtyPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
