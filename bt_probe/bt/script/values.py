"""The values a script handles and BT.CPP's conversions between them.

BT.CPP keeps every number as an int64 or a double (a C++ `bool` entry is an int64); here a
value is a Python bool, int (kept to signed 64 bits), float or str, and nothing else.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping

from bt_probe.bt.script.errors import ScriptError

Value = bool | int | float | str

INT64_MIN = -(2**63)
INT64_MAX = 2**63 - 1

#: The largest integer BT.CPP converts to a double without calling it a loss of precision.
MAX_EXACT_INT = 2**53 - 1

# std::from_chars' "general" format, whole string: what BT.CPP reads as a number from text
_DECIMAL = re.compile(r"-?(?:[0-9]++(?:\.[0-9]*+)?|\.[0-9]++)(?:[eE][+-]?[0-9]++)?")
_SPECIAL = re.compile(r"-?(?:inf(?:inity)?|nan)", re.IGNORECASE)
_NONZERO_MANTISSA = re.compile(r"[1-9]")


def quote(text: str, limit: int = 40) -> str:
    """`text` in single quotes for a one-line message: escaped and cut at `limit` characters."""
    shown = text if len(text) <= limit else text[:limit] + "…"
    return "'" + repr(shown)[1:-1] + "'"


def describe(value: Value) -> str:
    """A value as a message names it: "the string 'abc'", "the integer 3"."""
    if isinstance(value, bool):
        return f"the boolean {'true' if value else 'false'}"
    if isinstance(value, int):
        return f"the integer {value}" if value.bit_length() <= 64 else "a huge integer"
    if isinstance(value, float):
        return f"the real number {value!r}"
    return f"the string {quote(value)}"


def kind_of(value: Value) -> str:
    """What kind of entry holds `value`, with its article: "a string", "an integer"."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a real number"
    return "a string"


def decimal_to_float(text: str) -> float | None:
    """A decimal number's text as a double, or None where std::from_chars reports it out of
    range (overflow to infinity, or underflow of a nonzero mantissa to zero)."""
    value = float(text)
    if math.isinf(value):
        return None
    if value == 0.0:
        mantissa = re.split(r"[eE]", text, maxsplit=1)[0]
        if _NONZERO_MANTISSA.search(mantissa):
            return None
    return value


def text_to_number(text: str) -> float | None:
    """A string that holds a whole number (std::from_chars' general format) as a double,
    else None. BT.CPP accepts a numeric prefix too ('3abc' as 3): here the whole text must be
    the number."""
    if _DECIMAL.fullmatch(text):
        return decimal_to_float(text)
    if _SPECIAL.fullmatch(text):
        return float(text)
    return None


def string_to_number(text: str, enums: Mapping[str, int]) -> float | None:
    """BT.CPP's StringToDouble: 'true' and 'false', then a registered enum's name, then a
    number; None when the string is none of these."""
    if text == "true":
        return 1.0
    if text == "false":
        return 0.0
    if text in enums:
        return float(enums[text])
    return text_to_number(text)


def to_real(value: bool | int | float, column: int) -> float:
    """A number as the double BT.CPP computes with; an integer too big to be exact is an error,
    as BT.CPP's checked conversion makes it."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_EXACT_INT:
        raise ScriptError(
            f"the integer {value} can't be used as a real number without losing precision",
            column,
        )
    return float(value)


def real_to_int64(value: float) -> int | None:
    """A double that is a whole number within int64 as an int, else None."""
    if not math.isfinite(value) or value != math.floor(value):
        return None
    if value < INT64_MIN or value >= 2.0**63:
        return None
    return int(value)


def divide(left: float, right: float) -> float:
    """IEEE division, as BT.CPP's doubles do it: by zero gives an infinity or NaN."""
    if right == 0.0:
        if left == 0.0 or math.isnan(left):
            return math.nan
        return math.copysign(math.inf, left) * math.copysign(1.0, right)
    return left / right


def format_for_concat(value: Value) -> str:
    """A value as `..` writes it: strings as they are, integers in decimal, doubles as C's
    std::to_string does ("%f", six decimals), booleans as the int64 BT.CPP keeps them as."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    return f"{value:f}"


def from_environment(value: object, display: str, column: int) -> Value:
    """An entry's value as a script value: Python numbers and strings (numpy's too); anything
    else, or an integer beyond 64 bits, is an error."""
    if isinstance(value, bool):
        return value
    if isinstance(value, str):
        return str(value)
    if isinstance(value, numbers.Integral):
        number = int(value)
        if not INT64_MIN <= number <= INT64_MAX:
            raise ScriptError(
                f"'{display}' holds an integer outside the signed 64-bit range", column
            )
        return number
    if isinstance(value, numbers.Real):
        return float(value)
    raise ScriptError(
        f"'{display}' holds a {type(value).__name__}, which scripts can't use "
        "(only booleans, integers, real numbers and strings)",
        column,
    )
