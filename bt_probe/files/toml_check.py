"""Typed access to parsed TOML tables that reports mistakes as ConfigError naming file and key.

Robot and testbed files are user input: every read goes through a `Table`, which knows the file
and the dotted key path, so a wrong type or a missing key becomes one precise line.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bt_probe.errors import ConfigError

_MISSING = object()


def load_toml(path: str | Path) -> Table:
    """Parse a TOML file into a root `Table`; a syntax error names the file and line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(p, None, "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(p, None, f"cannot read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, None, f"invalid TOML: {exc}") from None
    return Table(data, p, "")


class Table:
    """A TOML table with the file it came from and its dotted path, for precise errors."""

    def __init__(self, data: dict[str, Any], file: Path, path: str) -> None:
        self.data = data
        self.file = file
        self.path = path
        self._read: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted path of `name` inside this table."""
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, message: str) -> ConfigError:
        """A ConfigError about key `name` of this table (or the table itself)."""
        return ConfigError(self.file, self.key(name) if name else (self.path or None), message)

    def has(self, name: str) -> bool:
        return name in self.data

    def _get(self, name: str, default: Any) -> Any:
        self._read.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, "missing required key")
            return default
        return self.data[name]

    def number(
        self,
        name: str,
        default: Any = _MISSING,
        *,
        min: float | None = None,
        max: float | None = None,
        positive: bool = False,
    ) -> float:
        """A finite real number, optionally bounded; integers are accepted."""
        value = self._get(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"expected a number, got {_kind(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, "must be finite")
        if positive and value <= 0.0:
            raise self.error(name, f"must be > 0, got {value:g}")
        if min is not None and value < min:
            raise self.error(name, f"must be >= {min:g}, got {value:g}")
        if max is not None and value > max:
            raise self.error(name, f"must be <= {max:g}, got {value:g}")
        return value

    def integer(
        self, name: str, default: Any = _MISSING, *, min: int | None = None, max: int | None = None
    ) -> int:
        """An integer, optionally bounded."""
        value = self._get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {_kind(value)}")
        if min is not None and value < min:
            raise self.error(name, f"must be >= {min}, got {value}")
        if max is not None and value > max:
            raise self.error(name, f"must be <= {max}, got {value}")
        return value

    def string(self, name: str, default: Any = _MISSING, *, choices: tuple[str, ...] = ()) -> str:
        """A string, optionally one of `choices`."""
        value = self._get(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_kind(value)}")
        if choices and value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        value = self._get(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {_kind(value)}")
        return value

    def vector(self, name: str, length: int, default: Any = _MISSING) -> tuple[float, ...]:
        """An array of exactly `length` finite numbers."""
        value = self._get(name, default)
        if not isinstance(value, list) or len(value) != length:
            raise self.error(name, f"expected an array of {length} numbers")
        out = []
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, int | float):
                raise self.error(f"{name}[{i}]", f"expected a number, got {_kind(item)}")
            if not math.isfinite(float(item)):
                raise self.error(f"{name}[{i}]", "must be finite")
            out.append(float(item))
        return tuple(out)

    def strings(self, name: str, default: Any = _MISSING) -> tuple[str, ...]:
        """An array of strings."""
        value = self._get(name, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, "expected an array of strings")
        return tuple(value)

    def table(self, name: str, default: Any = _MISSING) -> Table:
        """A sub-table; a missing optional one comes back empty."""
        value = self._get(name, {} if default is _MISSING else default)
        if default is _MISSING and name not in self.data:
            raise self.error(name, "missing required table")
        if not isinstance(value, dict):
            raise self.error(name, f"expected a table, got {_kind(value)}")
        return Table(value, self.file, self.key(name))

    def tables(self, name: str, *, required: bool = True) -> list[Table]:
        """An array of tables (`[[name]]`)."""
        value = self._get(name, _MISSING if required else [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(name, "expected an array of tables")
        return [Table(v, self.file, f"{self.key(name)}[{i}]") for i, v in enumerate(value)]

    def keys(self) -> Iterator[str]:
        return iter(self.data)

    def reject_unknown(self) -> None:
        """Raise for any key of this table that no accessor has read: a typo is an error."""
        for name in self.data:
            if name not in self._read:
                raise self.error(name, "unknown key")


def _kind(value: Any) -> str:
    if value is _MISSING:
        return "nothing"
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "an array",
        dict: "a table",
    }.get(type(value), type(value).__name__)
