"""The one error a script can cause, at parse time or while it runs: a message and a column."""

from __future__ import annotations

from bt_probe.errors import BtProbeError


class ScriptError(BtProbeError):
    """A script that cannot be parsed or evaluated: `column` is 1-based in the script's text."""

    def __init__(self, message: str, column: int) -> None:
        # args stay (message, column) so the error pickles across processes
        super().__init__(message, column)
        self.message = message
        self.column = column

    def __str__(self) -> str:
        return f"column {self.column}: {self.message}"
