"""The MX-106(2.0) control table as data, and the access rules a write must pass.

Each `Item` gives the address, size (bytes), name, access ("R" or "RW"), area ("EEPROM" or
"RAM"), initial value and the accepted range (as a signed or unsigned integer, per `signed`).
Addresses not listed are reserved: they read as 0 and writes to them are ignored.
Values follow the ROBOTIS e-manual for the MX-106(2.0) (firmware 2.0, Protocol 2.0).

Rules (checked by `check_write`, all before anything changes, so a refused write leaves the
table as it was):

- a write touching a read-only item is an access error;
- a write touching an EEPROM item while Torque Enable is 1 is an access error;
- a value outside its item's range is a data range error;
- a Goal Position outside Min/Max Position Limit in position mode is a data limit error;
- a write past the end of the table is an access error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bt_probe.dxl import protocol as p

MODEL_NUMBER_MX106 = 321
FIRMWARE_VERSION = 45
TABLE_SIZE = 252
"""Addresses 0..251 (indirect data 28 ends at 251); the second indirect bank is not emulated."""


@dataclass(frozen=True)
class Item:
    """One control-table item."""

    address: int
    size: int
    name: str
    access: str
    area: str
    default: int = 0
    low: int = 0
    high: int | None = None
    signed: bool = False

    @property
    def end(self) -> int:
        """One past the item's last address."""
        return self.address + self.size

    @property
    def writable(self) -> bool:
        """Whether the controller may write the item."""
        return self.access == "RW"

    def in_range(self, value: int) -> bool:
        """Whether `value` (already sign-interpreted) is accepted."""
        high = self.high if self.high is not None else (1 << (8 * self.size)) - 1
        return self.low <= value <= high


def _eeprom(addr: int, size: int, name: str, access: str = "RW", *rest: Any, **kw: Any) -> Item:
    """An EEPROM item: (address, size, name, access, default, low, high, signed)."""
    return Item(addr, size, name, access, "EEPROM", *rest, **kw)


def _ram(addr: int, size: int, name: str, access: str = "RW", *rest: Any, **kw: Any) -> Item:
    """A RAM item: (address, size, name, access, default, low, high, signed)."""
    return Item(addr, size, name, access, "RAM", *rest, **kw)


_ITEMS: list[Item] = [
    _eeprom(0, 2, "model_number", "R", MODEL_NUMBER_MX106),
    _eeprom(2, 4, "model_information", "R", 0),
    _eeprom(6, 1, "firmware_version", "R", FIRMWARE_VERSION),
    _eeprom(7, 1, "id", default=1, high=252),
    _eeprom(8, 1, "baud_rate", default=1, high=7),
    _eeprom(9, 1, "return_delay_time", default=250, high=254),
    _eeprom(10, 1, "drive_mode", default=0, high=5),
    _eeprom(11, 1, "operating_mode", default=3, high=16),
    _eeprom(12, 1, "secondary_id", default=255, high=255),
    _eeprom(13, 1, "protocol_type", default=2, low=1, high=2),
    _eeprom(20, 4, "homing_offset", default=0, low=-1044479, high=1044479, signed=True),
    _eeprom(24, 4, "moving_threshold", default=10, high=1023),
    _eeprom(31, 1, "temperature_limit", default=80, high=100),
    _eeprom(32, 2, "max_voltage_limit", default=160, low=95, high=160),
    _eeprom(34, 2, "min_voltage_limit", default=95, low=95, high=160),
    _eeprom(36, 2, "pwm_limit", default=885, high=885),
    _eeprom(38, 2, "current_limit", default=2047, high=2047),
    _eeprom(40, 4, "acceleration_limit", default=32767, high=32767),
    _eeprom(44, 4, "velocity_limit", default=210, high=1023),
    _eeprom(48, 4, "max_position_limit", default=4095, high=4095),
    _eeprom(52, 4, "min_position_limit", default=0, high=4095),
    _eeprom(63, 1, "shutdown", default=52, high=255),
    _ram(64, 1, "torque_enable", high=1),
    _ram(65, 1, "led", high=1),
    _ram(68, 1, "status_return_level", default=2, high=2),
    _ram(69, 1, "registered_instruction", "R"),
    _ram(70, 1, "hardware_error_status", "R"),
    _ram(76, 2, "velocity_i_gain", default=1920, high=16383),
    _ram(78, 2, "velocity_p_gain", default=100, high=16383),
    _ram(80, 2, "position_d_gain", default=0, high=16383),
    _ram(82, 2, "position_i_gain", default=0, high=16383),
    _ram(84, 2, "position_p_gain", default=850, high=16383),
    _ram(88, 2, "feedforward_2nd_gain", default=0, high=16383),
    _ram(90, 2, "feedforward_1st_gain", default=0, high=16383),
    _ram(98, 1, "bus_watchdog", default=0, high=127),
    _ram(100, 2, "goal_pwm", default=0, low=-885, high=885, signed=True),
    _ram(102, 2, "goal_current", default=0, low=-2047, high=2047, signed=True),
    _ram(104, 4, "goal_velocity", default=0, low=-1023, high=1023, signed=True),
    _ram(108, 4, "profile_acceleration", default=0, high=32767),
    _ram(112, 4, "profile_velocity", default=0, high=32767),
    _ram(116, 4, "goal_position", default=2048, low=-1048575, high=1048575, signed=True),
    _ram(120, 2, "realtime_tick", "R"),
    _ram(122, 1, "moving", "R"),
    _ram(123, 1, "moving_status", "R"),
    _ram(124, 2, "present_pwm", "R", signed=True),
    _ram(126, 2, "present_current", "R", signed=True),
    _ram(128, 4, "present_velocity", "R", signed=True),
    _ram(132, 4, "present_position", "R", signed=True),
    _ram(136, 4, "velocity_trajectory", "R", signed=True),
    _ram(140, 4, "position_trajectory", "R", signed=True),
    _ram(144, 2, "present_input_voltage", "R", default=120),
    _ram(146, 1, "present_temperature", "R", default=30),
]
INDIRECT_ADDRESS_BASE = 168
INDIRECT_DATA_BASE = 224
INDIRECT_COUNT = 28
INDIRECT_TARGET_RANGE = (64, 661)
for _n in range(INDIRECT_COUNT):
    _ITEMS.append(
        _ram(
            INDIRECT_ADDRESS_BASE + 2 * _n,
            2,
            f"indirect_address_{_n + 1}",
            default=INDIRECT_DATA_BASE + _n,
            low=INDIRECT_TARGET_RANGE[0],
            high=INDIRECT_TARGET_RANGE[1],
        )
    )
for _n in range(INDIRECT_COUNT):
    _ITEMS.append(_ram(INDIRECT_DATA_BASE + _n, 1, f"indirect_data_{_n + 1}"))

ITEMS: tuple[Item, ...] = tuple(sorted(_ITEMS, key=lambda it: it.address))
BY_NAME: dict[str, Item] = {it.name: it for it in ITEMS}
BY_ADDRESS: dict[int, Item] = {it.address: it for it in ITEMS}
_OWNER: list[Item | None] = [None] * TABLE_SIZE
for _it in ITEMS:
    for _a in range(_it.address, _it.end):
        if _OWNER[_a] is not None:
            raise AssertionError(f"control table overlap at {_a}")
        _OWNER[_a] = _it

# Hardware Error Status bits
HW_INPUT_VOLTAGE = 0x01
HW_OVERHEATING = 0x04
HW_MOTOR_ENCODER = 0x08
HW_ELECTRICAL_SHOCK = 0x10
HW_OVERLOAD = 0x20
HW_BITS = {
    "voltage": HW_INPUT_VOLTAGE,
    "overheating": HW_OVERHEATING,
    "overheat": HW_OVERHEATING,
    "encoder": HW_MOTOR_ENCODER,
    "shock": HW_ELECTRICAL_SHOCK,
    "overload": HW_OVERLOAD,
}

OPERATING_MODES = (0, 1, 3, 4, 5, 16)
"""Current, velocity, position, extended position, current-based position, PWM."""
BAUD_RATES = {0: 9600, 1: 57_600, 2: 115_200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}  # fmt: skip
GOAL_ITEMS = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")


def item_at(address: int) -> Item | None:
    """The item covering `address`, or None for a reserved address."""
    if 0 <= address < TABLE_SIZE:
        return _OWNER[address]
    return None


def items_in(address: int, length: int) -> list[Item]:
    """Items overlapping [address, address + length), in address order."""
    seen: list[Item] = []
    for a in range(max(0, address), min(TABLE_SIZE, address + length)):
        it = _OWNER[a]
        if it is not None and (not seen or seen[-1] is not it):
            seen.append(it)
    return seen


def default_table() -> bytearray:
    """A fresh table holding every item's initial value."""
    mem = bytearray(TABLE_SIZE)
    for it in ITEMS:
        mem[it.address : it.end] = p.le_bytes(it.default, it.size)
    return mem


def get(mem: bytearray | bytes, name: str) -> int:
    """Value of item `name` in `mem`."""
    it = BY_NAME[name]
    return p.from_le(bytes(mem[it.address : it.end]), it.signed)


def put(mem: bytearray, name: str, value: int) -> None:
    """Store `value` into item `name` (no checks: the servo's own updates)."""
    it = BY_NAME[name]
    mem[it.address : it.end] = p.le_bytes(value, it.size)


def check_write(mem: bytearray | bytes, address: int, data: bytes) -> int:
    """The Protocol 2.0 error number a write of `data` at `address` earns, 0 when it is allowed.

    Partial writes into a multi-byte item are merged with the current bytes before the range
    check, as the device does.
    """
    if address < 0 or address + len(data) > TABLE_SIZE:
        return p.ERR_ACCESS
    torque_on = mem[BY_NAME["torque_enable"].address] == 1
    items = items_in(address, len(data))
    for it in items:
        if not it.writable:
            return p.ERR_ACCESS
        if it.area == "EEPROM" and torque_on:
            return p.ERR_ACCESS
    for it in items:
        merged = bytearray(mem[it.address : it.end])
        for a in range(max(address, it.address), min(address + len(data), it.end)):
            merged[a - it.address] = data[a - address]
        value = p.from_le(bytes(merged), it.signed)
        if not it.in_range(value):
            return p.ERR_DATA_RANGE
        if it.name == "operating_mode" and value not in OPERATING_MODES:
            return p.ERR_DATA_RANGE
        if it.name == "goal_position" and get(mem, "operating_mode") == 3:
            lo, hi = get(mem, "min_position_limit"), get(mem, "max_position_limit")
            if not lo <= value <= hi:
                return p.ERR_DATA_LIMIT
    return 0
