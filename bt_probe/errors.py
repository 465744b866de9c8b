"""Errors a user can cause, each rendered as one line that says where the problem is."""

from __future__ import annotations

from pathlib import Path


class BtProbeError(Exception):
    """Base of every error the CLI reports as a single line and exit code 2."""

    exit_code = 2


class ConfigError(BtProbeError):
    """A robot, testbed or materials file is malformed: names the file and the key."""

    def __init__(self, file: str | Path | None, key: str | None, message: str) -> None:
        self.file = str(file) if file is not None else None
        self.key = key
        self.message = message
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.file or "<config>"
        if self.key:
            where = f"{where}: {self.key}"
        return f"{where}: {self.message}"


class RunError(BtProbeError):
    """A run cannot start or continue for a reason the user can fix (bad option, port, tree)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a `kill`, a service stop), taken down the same path as Ctrl-C: the robot is
    left safe and a stopped campaign still logs its session."""


#: The stops that Ctrl-C or SIGTERM asked for in this process (the CLI's signal handlers).
_stops: list[type[KeyboardInterrupt]] = []


def request_stop(kind: type[KeyboardInterrupt]) -> KeyboardInterrupt:
    """Note that a signal asked to stop, and give the exception to raise for it.

    A signal that lands inside a C extension's first import comes out of that import as an
    ImportError, which a library's optional import (plotly's, say) then swallows; the note
    lets `check_stop` stop at the next point that asks."""
    _stops.append(kind)
    return kind()


def stop_requested() -> type[KeyboardInterrupt] | None:
    """The stop a signal asked for in this process, if any."""
    return _stops[-1] if _stops else None


def check_stop() -> None:
    """Raise the stop a signal asked for, if one was asked for (and perhaps swallowed)."""
    kind = stop_requested()
    if kind is not None:
        raise kind()


def import_failure(what: str, exc: BaseException) -> str:
    """One line saying that `what` (a plugin, say) failed to import, and the first line of why."""
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{what} failed to import: {type(exc).__name__}: {first}".rstrip(": ")
