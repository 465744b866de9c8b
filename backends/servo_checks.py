"""The servo backend's safety rules as plain logic: what makes a reading a fault, and when.

Kept apart from the bus so each rule is small, named and testable on its own:

- `check_reading`: one servo's data block against the limits (hardware error bits, the status
  packet's alert bit and error number, the bus watchdog, torque that dropped, input voltage,
  temperature, torque over the joint's effort).
- `FreezeWatch`: Present Position that stops following a goal that is far away (a seized
  joint, a stripped gear, a dead encoder): the goal at least `error` counts away while the
  position has not moved more than a count for `cycles` cycles in a row, and the joint is not
  loaded. A joint stalled against a load (a probe pushing into the ground, a foot held by
  the terrain) shows the same standstill with a large error, but with torque behind it; only
  a standstill without load is a freeze.
- `RetryBudget`: the bus retry policy. A cycle's group read may be retried once; a retry
  that fails is a fault (the caller's rule), and so is a bus that needs retries too often:
  more than `max_retried` retried cycles within the last `window` cycles.
- `TickClock`: the servos' Realtime Tick (ms, wrapping at 32768) unwrapped into a clock, with
  a stuck tick counted rather than silently replaced by wall time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from bt_probe.backends.servo_bus import Reading, status_error_text
from bt_probe.dxl import control_table as ct

ALERT_BIT = 0x80
WATCHDOG_EXPIRED = 0xFF
TICK_MODULUS = 32768

HARDWARE_ERRORS: tuple[tuple[int, str], ...] = (
    (ct.HW_INPUT_VOLTAGE, "input voltage"),
    (ct.HW_OVERHEATING, "overheating"),
    (ct.HW_MOTOR_ENCODER, "motor encoder"),
    (ct.HW_ELECTRICAL_SHOCK, "electrical shock"),
    (ct.HW_OVERLOAD, "overload"),
)


def hardware_error_text(bits: int) -> str:
    """Hardware Error Status bits in words, e.g. "overload + input voltage"."""
    names = [name for bit, name in HARDWARE_ERRORS if bits & bit]
    rest = bits & ~sum(bit for bit, _ in HARDWARE_ERRORS) & 0xFF
    if rest:
        names.append(f"unknown bits 0x{rest:02X}")
    return " + ".join(names) if names else "none"


@dataclass(frozen=True)
class Limits:
    """Operating limits every reading must stay within (V, °C)."""

    min_voltage: float = 10.0
    max_voltage: float = 16.0
    max_temperature: float = 70.0


def check_reading(
    r: Reading, limits: Limits, torque_on: bool, tau: float | None, effort: float
) -> str | None:
    """The first thing wrong with one servo's reading, in words; None when it is fine.

    `torque_on`: whether the backend has this servo's torque on (then Torque Enable must read
    1). `tau`: the joint torque (N·m) from Present Current, None to skip the effort check.
    """
    if r.hardware_error:
        return f"hardware error: {hardware_error_text(r.hardware_error)}"
    if r.error & ALERT_BIT:
        return "alert bit set in the status packet (Hardware Error Status reads 0)"
    if r.error & 0x7F:
        return f"status error: {status_error_text(r.error)}"
    if r.watchdog == WATCHDOG_EXPIRED:
        return "bus watchdog expired: the servo dropped torque (no packet in time)"
    if torque_on and not r.torque:
        return "torque dropped (Torque Enable reads 0)"
    if not limits.min_voltage <= r.voltage <= limits.max_voltage:
        return (
            f"input voltage {r.voltage:.1f} V outside "
            f"{limits.min_voltage:g}–{limits.max_voltage:g} V"
        )
    if r.temperature > limits.max_temperature:
        return f"temperature {r.temperature} °C over {limits.max_temperature:g} °C"
    if tau is not None and abs(tau) > effort:
        return f"torque {abs(tau):.2f} N·m over the joint's effort {effort:g} N·m"
    return None


class FreezeWatch:
    """Per servo: how many cycles the position has stood still while the goal is far."""

    def __init__(self, cycles: int, error: int) -> None:
        """`cycles` in a row (0: never a fault); `error`: counts between goal and position."""
        self.cycles = cycles
        self.error = error
        self._last: dict[int, int] = {}
        self._count: dict[int, int] = {}

    def update(self, servo_id: int, goal: int, position: int, loaded: bool = False) -> int:
        """Record a cycle; the number of cycles in a row it has looked frozen.

        `loaded`: the joint carries a large torque (a stall against a load, not a freeze).
        """
        last = self._last.get(servo_id)
        self._last[servo_id] = position
        still = last is not None and abs(position - last) <= 1
        if still and not loaded and abs(goal - position) > self.error:
            self._count[servo_id] = self._count.get(servo_id, 0) + 1
        else:
            self._count[servo_id] = 0
        return self._count[servo_id]

    def frozen(self, servo_id: int) -> bool:
        """Whether the servo has looked frozen for `cycles` cycles."""
        return self.cycles > 0 and self._count.get(servo_id, 0) >= self.cycles

    def reset(self) -> None:
        """Forget the history (e.g. after torque came on)."""
        self._last.clear()
        self._count.clear()


class RetryBudget:
    """Retried cycles within a sliding window of cycles."""

    def __init__(self, window: int = 50, max_retried: int = 3) -> None:
        self.window = window
        self.max_retried = max_retried
        self._retried: deque[int] = deque()

    def spend(self, cycle: int) -> bool:
        """Record a retried cycle; True when that makes too many within the window."""
        self._retried.append(cycle)
        while self._retried and self._retried[0] <= cycle - self.window:
            self._retried.popleft()
        return len(self._retried) > self.max_retried

    @property
    def recent(self) -> int:
        """Retried cycles now in the window."""
        return len(self._retried)


class TickClock:
    """Realtime Tick (ms, wraps at 32768) unwrapped; time since `zero()` in seconds."""

    def __init__(self) -> None:
        self.ms = 0
        self._last: int | None = None
        self._zero_ms: int | None = None
        #: The raw tick at `zero()` (for comparing with a clock that counts from the
        #: servos' own start, like the emulator's fault times).
        self.zero_tick: int | None = None
        #: Cycles in a row the tick has not advanced.
        self.stalled = 0

    def update(self, tick: int) -> int:
        """Feed one reading of the tick; the ms it advanced (0: stuck this cycle)."""
        if self._last is None:
            self._last = tick
            return 0
        delta = (tick - self._last) % TICK_MODULUS
        self._last = tick
        self.ms += delta
        self.stalled = 0 if delta else self.stalled + 1
        return delta

    def zero(self) -> None:
        """Make now time 0."""
        self._zero_ms = self.ms
        self.zero_tick = self._last
        self.stalled = 0

    @property
    def started(self) -> bool:
        return self._zero_ms is not None

    @property
    def time(self) -> float:
        """Seconds since `zero()` (0 before)."""
        if self._zero_ms is None:
            return 0.0
        return (self.ms - self._zero_ms) / 1000.0
