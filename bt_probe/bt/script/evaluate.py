"""Evaluates a parsed script against an environment by BT.CPP's rules (scripting/operators.hpp).

Arithmetic is done in doubles, as BT.CPP does it: `+ - * /`, the bitwise operators and unary
`-` and `~` give real numbers, and `/` by zero gives an infinity or NaN. Comparisons, `&&`,
`||` and `!` give booleans (BT.CPP's 1.0 and 0.0). `&&` and `||` evaluate both sides.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import assert_never

from bt_probe.bt.script.environment import Environment
from bt_probe.bt.script.errors import ScriptError
from bt_probe.bt.script.limits import MAX_STRING_CHARS, MAX_STRING_WORK
from bt_probe.bt.script.syntax import (
    Assignment,
    Chain,
    Comparison,
    EnumValue,
    Expr,
    Literal,
    Name,
    Ternary,
    Unary,
)
from bt_probe.bt.script.values import (
    INT64_MIN,
    Value,
    describe,
    divide,
    format_for_concat,
    from_environment,
    kind_of,
    real_to_int64,
    string_to_number,
    text_to_number,
    to_real,
)

# std::numeric_limits<float>::epsilon(): BT.CPP's tolerance for `==` between numbers
_EQUAL_EPSILON = 2.0**-23

_WORD_OPERATORS = {"and": "&&", "or": "||", "not": "!"}

Number = bool | int | float


def evaluate(statements: tuple[Expr, ...], env: Environment, enums: Mapping[str, int]) -> Value:
    """Run the statements in order against `env`; the value is the last one's."""
    evaluation = _Evaluation(env, enums)
    value: Value = False
    for statement in statements:
        value = evaluation.value(statement)
    return value


class _Evaluation:
    """One run of a script: the environment, the enums, and the string work done so far."""

    def __init__(self, env: Environment, enums: Mapping[str, int]) -> None:
        self.env = env
        self.enums = enums
        self.string_work = 0

    def value(self, expr: Expr) -> Value:
        """The value of one expression."""
        match expr:
            case Literal():
                return expr.value
            case EnumValue():
                return expr.value
            case Name():
                return self._read(expr)
            case Unary():
                return self._unary(expr)
            case Chain():
                result = self.value(expr.first)
                for link in expr.rest:
                    result = self._binary(link.op, result, self.value(link.operand), link.column)
                return result
            case Comparison():
                return self._comparison(expr)
            case Ternary():
                return self._ternary(expr)
            case Assignment():
                return self._assignment(expr)
            case _:
                assert_never(expr)

    # --- entries ---

    def _read(self, name: Name) -> Value:
        try:
            raw: object = self.env.get(name.name, name.root)
        except KeyError:
            hint = ""
            if not name.root and name.name in _WORD_OPERATORS:
                hint = f" (scripts write '{_WORD_OPERATORS[name.name]}', not '{name.name}')"
            raise ScriptError(f"{_missing(name)}{hint}", name.column) from None
        except ScriptError as error:
            raise ScriptError(error.message, name.column) from None
        return from_environment(raw, name.display, name.column)

    def _empty(self, name: Name) -> bool:
        """Whether the entry exists but holds no value yet."""
        try:
            self.env.get(name.name, name.root)
        except KeyError:
            return True
        except ScriptError:
            return False
        return False

    def _exists(self, name: Name, column: int) -> bool:
        try:
            return self.env.exists(name.name, name.root)
        except ScriptError as error:
            raise ScriptError(error.message, column) from None

    def _write(self, name: Name, value: Value, column: int) -> None:
        try:
            self.env.set(name.name, name.root, value)
        except ScriptError as error:
            raise ScriptError(error.message, column) from None

    # --- operators ---

    def _unary(self, expr: Unary) -> Value:
        operand = self.value(expr.operand)
        if isinstance(operand, str):
            raise ScriptError(f"'{expr.op}' can't take {describe(operand)}", expr.column)
        number = to_real(operand, expr.column)
        if expr.op == "-":
            return -number
        if expr.op == "!":
            return not number
        if math.isnan(number) or not INT64_MIN <= number < 2.0**63:
            raise ScriptError(
                f"'~' needs a number in the 64-bit integer range, not {describe(operand)}",
                expr.column,
            )
        return float(~int(number))  # int() truncates toward zero, as BT.CPP's static_cast

    def _binary(self, op: str, left: Value, right: Value, column: int) -> Value:
        if not isinstance(left, str) and not isinstance(right, str):
            return self._numeric(op, left, right, column)
        if op == "+" and isinstance(left, str) and isinstance(right, str):
            return self._join(left, right, column)
        if op == "..":
            return self._join(format_for_concat(left), format_for_concat(right), column)
        hint = " (join a string and a number with '..')" if op == "+" else ""
        raise ScriptError(f"'{op}' can't take {describe(left)} and {describe(right)}{hint}", column)

    def _numeric(self, op: str, left: Number, right: Number, column: int) -> Value:
        # BT.CPP converts both sides to double before looking at the operator
        lv = to_real(left, column)
        rv = to_real(right, column)
        if op == "+":
            return lv + rv
        if op == "-":
            return lv - rv
        if op == "*":
            return lv * rv
        if op == "/":
            return divide(lv, rv)
        if op in ("&", "|", "^"):
            li = _to_integer(op, left, column)
            ri = _to_integer(op, right, column)
            return float(li & ri if op == "&" else li | ri if op == "|" else li ^ ri)
        if op in ("&&", "||"):
            lb = _to_logic(op, left, column)
            rb = _to_logic(op, right, column)
            return (lb and rb) if op == "&&" else (lb or rb)
        raise ScriptError(
            f"'{op}' joins strings: at least one side must be a string, not "
            f"{describe(left)} and {describe(right)}",
            column,
        )

    def _join(self, left: str, right: str, column: int) -> str:
        length = len(left) + len(right)
        if length > MAX_STRING_CHARS:
            raise ScriptError(
                f"the string would be {length} characters long, over the limit of "
                f"{MAX_STRING_CHARS}",
                column,
            )
        self.string_work += length
        if self.string_work > MAX_STRING_WORK:
            raise ScriptError(
                f"the script builds more than {MAX_STRING_WORK} characters of strings",
                column,
            )
        return left + right

    def _comparison(self, expr: Comparison) -> bool:
        left = self.value(expr.first)
        for link in expr.rest:
            right = self.value(link.operand)
            if not self._compare(link.op, left, right, link.column):
                return False
            left = right
        return True

    def _compare(self, op: str, left: Value, right: Value, column: int) -> bool:
        if isinstance(left, str) and isinstance(right, str):
            return _holds(op, left, right)
        return _holds(op, self._comparable(left, column), self._comparable(right, column))

    def _comparable(self, value: Value, column: int) -> float:
        """A comparison operand as a double; a string facing a number must hold one."""
        if not isinstance(value, str):
            return to_real(value, column)
        number = string_to_number(value, self.enums)
        if number is None:
            raise ScriptError(
                f"can't compare {describe(value)} with a number: the string holds no number",
                column,
            )
        return number

    def _ternary(self, expr: Ternary) -> Value:
        condition = self.value(expr.condition)
        if isinstance(condition, str):
            number = text_to_number(condition)
            if number is None:
                raise ScriptError(
                    "the condition before '?' must be a boolean or a number, not "
                    f"{describe(condition)}",
                    expr.column,
                )
        else:
            number = to_real(condition, expr.column)
        return self.value(expr.then if number != 0.0 else expr.otherwise)

    # --- assignments ---

    def _assignment(self, expr: Assignment) -> Value:
        target, op, column = expr.target, expr.op, expr.column
        if op != ":=" and not self._exists(target, column):
            raise ScriptError(f"{_missing(target)} (use := to create it)", column)
        value = self.value(expr.value)
        if op == ":=" and not self._exists(target, column):
            self._write(target, value, column)
            return value
        if op in (":=", "=") and self._empty(target):
            # an entry the tree declared (BT.CPP creates it, empty, when it builds the
            # tree) takes its first value as a new one would
            self._write(target, value, column)
            return value
        current = self._read(target)
        if op in (":=", "="):
            stored = self._converted(value, current, target, column)
        else:
            stored = self._combined(op, current, value, target, column)
        self._write(target, stored, column)
        return stored

    def _converted(self, value: Value, current: Value, target: Name, column: int) -> Value:
        """`value` as the type of the entry that holds `current`, or an error (BT.CPP: an
        entry keeps its type once it has a value)."""
        if isinstance(current, str):
            if isinstance(value, str):
                return value
            raise ScriptError(
                f"can't assign {describe(value)} to '{target.display}', which holds a string",
                column,
            )
        if isinstance(value, str):
            number = string_to_number(value, self.enums)
            if number is None:
                raise ScriptError(
                    f"can't assign {describe(value)} to '{target.display}', which holds "
                    f"{kind_of(current)}: the string holds no number",
                    column,
                )
            return _as_type_of(current, number, target, column)
        return _as_type_of(current, value, target, column)

    def _combined(self, op: str, current: Value, value: Value, target: Name, column: int) -> Value:
        """`current op value` for the compound assignments, kept to the entry's type."""
        if isinstance(value, str):
            if op != "+=":
                raise ScriptError(f"'{op}' can't take {describe(value)}", column)
            if not isinstance(current, str):
                raise ScriptError(
                    f"'+=' can't add {describe(value)} to '{target.display}', which holds "
                    f"{kind_of(current)}",
                    column,
                )
            return self._join(current, value, column)
        if isinstance(current, str):
            raise ScriptError(
                f"'{op}' needs '{target.display}' to hold a number, but it holds "
                f"{describe(current)}",
                column,
            )
        lv = to_real(current, column)
        rv = to_real(value, column)
        if op == "+=":
            result = lv + rv
        elif op == "-=":
            result = lv - rv
        elif op == "*=":
            result = lv * rv
        else:
            result = divide(lv, rv)
        return _as_type_of(current, result, target, column)


def _missing(name: Name) -> str:
    """The message for an entry that does not exist."""
    where = "an entry of the root blackboard" if name.root else "a blackboard entry"
    return f"'{name.display}' is not {where}"


def _holds(op: str, left: float | str, right: float | str) -> bool:
    """Whether `left op right` (two strings or two doubles), in BT.CPP's formulation: `<` is
    "not >=" and so on, so NaN compares true with `<`, `>`, `<=` and `>=`; numbers are equal
    within float epsilon."""
    if isinstance(left, str) or isinstance(right, str):
        same = left == right
        lt = ge = le = gt = False
        if isinstance(left, str) and isinstance(right, str):
            lt, le, gt, ge = left < right, left <= right, left > right, left >= right
    else:
        same = abs(left - right) <= _EQUAL_EPSILON
        lt, le, gt, ge = left < right, left <= right, left > right, left >= right
    if op == "==":
        return same
    if op == "!=":
        return not same
    if op == "<":
        return not ge
    if op == ">":
        return not le
    if op == "<=":
        return not gt
    return not lt


def _to_integer(op: str, value: Number, column: int) -> int:
    """A bitwise operand as int64: a real number must be whole and in range."""
    if isinstance(value, int):
        return int(value)
    whole = real_to_int64(value)
    if whole is None:
        raise ScriptError(f"'{op}' needs integers, not {describe(value)}", column)
    return whole


def _to_logic(op: str, value: Number, column: int) -> bool:
    """A `&&`/`||` operand as a boolean: any nonzero real is true, but an integer must be 0
    or 1 (BT.CPP's checked int64-to-bool conversion)."""
    if isinstance(value, float):
        return value != 0.0
    if value in (0, 1):
        return bool(value)
    raise ScriptError(
        f"'{op}' can't take {describe(value)} as a boolean: only the integers 0 and 1 convert",
        column,
    )


def _as_type_of(current: Number, value: Number, target: Name, column: int) -> Value:
    """A number converted to the type of the numeric entry holding `current`."""
    if isinstance(current, bool):
        if value in (0, 1):
            return bool(value)
        expected = "only 0 and 1 (or true and false) fit"
        raise ScriptError(
            f"can't assign {describe(value)} to '{target.display}', which holds a boolean: "
            f"{expected}",
            column,
        )
    if isinstance(current, int):
        if isinstance(value, int):
            return int(value)
        whole = real_to_int64(value)
        if whole is None:
            raise ScriptError(
                f"can't assign {describe(value)} to '{target.display}', which holds an "
                "integer: it is not a whole number in the signed 64-bit range",
                column,
            )
        return whole
    return to_real(value, column)
