"""BT.CPP's scripting language (bt_probe.bt.script): values, errors and their columns, BT.CPP's
own script tests transcribed, the limits, and a fuzz test that nothing but ScriptError escapes."""

from __future__ import annotations

import math
import pickle
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bt_probe.bt.script as script_package
import bt_probe.bt.script.evaluate as evaluator_module
from bt_probe.bt.script import (
    MAX_DEPTH,
    MAX_SCRIPT_CHARS,
    MAX_STRING_CHARS,
    MAX_STRING_WORK,
    DictEnvironment,
    Script,
    ScriptError,
    Value,
    parse_script,
)
from bt_probe.errors import BtProbeError

COLORS = {"RED": 1, "BLUE": 3, "GREEN": 5}


def run(
    text: str, env: DictEnvironment | None = None, enums: dict[str, int] | None = None
) -> Value:
    """Parse and evaluate `text` in `env` (a fresh empty one by default)."""
    return parse_script(text, enums).evaluate(env if env is not None else DictEnvironment())


def same(actual: Value, expected: Value) -> bool:
    """Equal and of the same type (NaN equals NaN)."""
    if type(actual) is not type(expected):
        return False
    if isinstance(expected, float) and math.isnan(expected):
        return isinstance(actual, float) and math.isnan(actual)
    return actual == expected


def env_with(**entries: Value) -> DictEnvironment:
    return DictEnvironment(dict(entries))


# --- values --------------------------------------------------------------------------------

VALUES: list[Any] = [
    # literals
    pytest.param("628", 628, id="int"),
    pytest.param("0x1F", 31, id="hex"),
    pytest.param("0X1f", 31, id="hex-upper-x"),
    pytest.param("007", 7, id="leading-zeros"),
    pytest.param("9223372036854775807", 2**63 - 1, id="int64-max"),
    pytest.param("0x7FFFFFFFFFFFFFFF", 2**63 - 1, id="hex-int64-max"),
    pytest.param("3.25", 3.25, id="real"),
    pytest.param("3e2", 300.0, id="exponent"),
    pytest.param("2.5E-1", 0.25, id="exponent-upper"),
    pytest.param("'hi there'", "hi there", id="string"),
    pytest.param("''", "", id="empty-string"),
    pytest.param("'say \"x\"'", 'say "x"', id="double-quotes-inside"),
    pytest.param("'a\nb'", "a\nb", id="newline-in-string"),
    pytest.param("true", True, id="true"),
    pytest.param("false", False, id="false"),
    # arithmetic is in doubles, as BT.CPP's
    pytest.param("1 + 2", 3.0, id="int-plus-int-is-real"),
    pytest.param("7 / 2", 3.5, id="no-integer-division"),
    pytest.param("-3", -3.0, id="negation-is-real"),
    pytest.param("1 / 0", math.inf, id="div-zero-inf"),
    pytest.param("-1 / 0", -math.inf, id="div-zero-neg-inf"),
    pytest.param("0 / 0", math.nan, id="div-zero-nan"),
    pytest.param("1e308 * 10", math.inf, id="overflow-inf"),
    pytest.param("true + true", 2.0, id="bool-arithmetic"),
    pytest.param("5 & 3", 1.0, id="bit-and"),
    pytest.param("5 | 3", 7.0, id="bit-or"),
    pytest.param("5 ^ 3", 6.0, id="bit-xor"),
    pytest.param("4.0 & 6", 4.0, id="bit-and-whole-real"),
    pytest.param("~5", -6.0, id="complement"),
    pytest.param("~1.7", -2.0, id="complement-truncates"),
    # precedence
    pytest.param("2 + 3 * 4", 14.0, id="mul-over-add"),
    pytest.param("(2 + 3) * 4", 20.0, id="parens"),
    pytest.param("-2 * 3", -6.0, id="unary-binds-tightest"),
    pytest.param("10 - 2 - 3", 5.0, id="minus-left-assoc"),
    pytest.param("100 / 10 / 5", 2.0, id="div-left-assoc"),
    pytest.param("1 + 2 & 7", 3.0, id="add-over-bit-and"),
    pytest.param("6 | 3 & 5", 7.0, id="bit-and-over-bit-or"),
    pytest.param("1 | 2 ^ 3", 0.0, id="bit-or-xor-left-assoc"),
    pytest.param("1 < 2 == true", False, id="comparisons-chain-not-nest"),  # 1<2 and 2==1
    pytest.param("3 | 4 == 7", True, id="bitwise-over-comparison"),
    pytest.param("1 < 2 && 3 < 4", True, id="comparison-over-and"),
    pytest.param("false && true || true", True, id="and-over-or"),
    pytest.param("true || true && false", True, id="and-over-or-right"),
    pytest.param("!0 == 1", True, id="not-binds-tight"),
    pytest.param("1 + 2 .. 'x'", "3.000000x", id="concat-same-level-as-plus"),
    pytest.param("'x' .. 1 + 2", None, id="concat-then-plus-is-string-plus-number"),
    pytest.param("--1", 1.0, id="double-negation"),
    pytest.param("!!2", True, id="double-not"),
    pytest.param("10 + -3", 7.0, id="negative-operand"),
    # comparisons
    pytest.param("1 < 2 < 3", True, id="chain-true"),
    pytest.param("1 < 3 < 2", False, id="chain-false"),
    pytest.param("3 > 2 > 1", True, id="chain-desc"),
    pytest.param("1 > 2 < nothere", False, id="chain-stops-at-first-false"),
    pytest.param("1.1 == 1.0 + 0.1", True, id="real-equality-epsilon"),
    pytest.param("1 == 1.0000001", True, id="epsilon-is-float-epsilon"),
    pytest.param("1 == 1.000001", False, id="beyond-epsilon"),
    pytest.param("'abc' < 'abd'", True, id="string-order"),
    pytest.param("'ab' < 'abc'", True, id="string-prefix-order"),
    pytest.param("'B' < 'a'", True, id="string-byte-order"),
    pytest.param("'3' == 3", True, id="numeric-string-vs-number"),
    pytest.param("'2.5' < 3", True, id="real-string-vs-number"),
    pytest.param("'true' == 1", True, id="true-string-vs-number"),
    pytest.param("'false' == 0", True, id="false-string-vs-number"),
    pytest.param("'3' == '3.0'", False, id="strings-compare-as-strings"),
    pytest.param("0/0 < 1", True, id="nan-less-is-true-as-in-btcpp"),
    pytest.param("0/0 == 0/0", False, id="nan-not-equal"),
    # strings
    pytest.param("'a' + 'b'", "ab", id="string-plus"),
    pytest.param("'a' .. 'b'", "ab", id="concat"),
    pytest.param("'n=' .. 42", "n=42", id="concat-int"),
    pytest.param("'v=' .. 2.5", "v=2.500000", id="concat-real-to-string"),
    pytest.param("1.0/3 .. ''", "0.333333", id="concat-real-six-decimals"),
    pytest.param("'' .. 1/0", "inf", id="concat-inf"),
    pytest.param("'a' .. true", "a1", id="concat-bool"),
    pytest.param("'a' .. ' ' .. 'b'", "a b", id="concat-chain"),
    # logic: both sides are evaluated
    pytest.param("true && false", False, id="and"),
    pytest.param("0.5 && 2.5", True, id="and-reals"),
    pytest.param("1 || 0", True, id="or-ints-0-1"),
    pytest.param("!'0' == false", None, id="not-string-is-error"),
    # ternary
    pytest.param("true ? 1 : 2", 1, id="ternary-true"),
    pytest.param("0 ? 1 : 2", 2, id="ternary-zero"),
    pytest.param("2.5 ? 'y' : 'n'", "y", id="ternary-real"),
    pytest.param("'1' ? 'y' : 'n'", "y", id="ternary-numeric-string"),
    pytest.param("'0' ? 'y' : 'n'", "n", id="ternary-zero-string"),
    pytest.param("false ? 1 : true ? 2 : 3", 2, id="ternary-right-assoc"),
    pytest.param("true ? 1 : nothere", 1, id="ternary-only-one-branch"),
    pytest.param("1 < 2 ? 'lt' : 'ge'", "lt", id="ternary-comparison-condition"),
    pytest.param("true ? 2 + 3 : 10", 5.0, id="ternary-expression-branch"),
    # statements
    pytest.param("1; 2; 3", 3, id="last-statement"),
    pytest.param("1;;;", 1, id="trailing-semicolons"),
    pytest.param("1 2", 2, id="statements-need-no-semicolon-as-in-btcpp"),
    pytest.param(" \t\r\n1\n", 1, id="whitespace"),
]


@pytest.mark.parametrize(("text", "expected"), VALUES)
def test_values(text: str, expected: Value | None) -> None:
    if expected is None:
        with pytest.raises(ScriptError):
            run(text)
        return
    actual = run(text)
    assert same(actual, expected), f"{text!r} gave {actual!r}, expected {expected!r}"


# --- errors --------------------------------------------------------------------------------

ERRORS: list[Any] = [
    # parse errors
    pytest.param("", 1, "empty script", id="empty"),
    pytest.param("   \n", 1, "empty script", id="blank"),
    pytest.param(";", 1, "expected an expression, got ';'", id="leading-semicolon"),
    pytest.param("2 ** 3", 3, "unknown operator '**'", id="power"),
    pytest.param("7 % 2", 3, "unknown operator '%'", id="modulo"),
    pytest.param("7 // 2", 3, "unknown operator '//'", id="floor-div"),
    pytest.param("a === b", 3, "unknown operator '==='", id="triple-equals"),
    pytest.param('"hi"', 1, "single quotes", id="double-quoted-string"),
    pytest.param("'hi", 1, "unterminated string", id="unterminated"),
    pytest.param("1 +", 3, "unexpected end of script, expected an expression after '+'", id="eos"),
    pytest.param("x :=", 3, "expected an expression after ':='", id="eos-assign"),
    pytest.param("1 + )", 5, "expected an expression after '+', got ')'", id="bad-operand"),
    pytest.param("+1", 1, "expected an expression, got '+'", id="no-unary-plus"),
    pytest.param("(1 + 2", 7, "expected ')' to close the '(' at column 1", id="unclosed"),
    pytest.param("(1 2)", 4, "expected ')' to close the '(' at column 1, got '2'", id="paren-two"),
    pytest.param("1)", 2, "expected an expression, got ')'", id="stray-close"),
    pytest.param("true ? 1", 9, "expected ':' for the '?' at column 6", id="ternary-no-colon"),
    pytest.param("a ? b : c = 1", 11, "expected an expression", id="assign-after-ternary"),
    pytest.param(".5", 1, "unexpected '.'", id="leading-dot"),
    pytest.param("65.", 1, "malformed number '65.'", id="trailing-dot"),
    pytest.param("3foo", 1, "malformed number '3foo'", id="number-into-name"),
    pytest.param("0x", 1, "malformed number '0x'", id="hex-no-digits"),
    pytest.param("0x1.5", 1, "malformed number '0x1.5'", id="hex-fraction"),
    pytest.param("3e+", 1, "malformed number '3e+'", id="exponent-no-digits"),
    pytest.param("1 # c", 3, "unexpected character '#'", id="hash"),
    pytest.param("x\x7f", 2, "unexpected character '\\x7f'", id="control-char"),
    pytest.param("é", 1, "unexpected character 'é'", id="non-ascii-name"),
    pytest.param("@", 1, "expected a name after '@'", id="bare-at"),
    pytest.param("9223372036854775808", 1, "outside the signed 64-bit range", id="int-overflow"),
    pytest.param("0x8000000000000000", 1, "outside the signed 64-bit range", id="hex-overflow"),
    pytest.param("1" * 5000, 1, "outside the signed 64-bit range", id="int-5000-digits"),
    pytest.param("1e999", 1, "out of the range of a double", id="real-overflow"),
    pytest.param("1e-999", 1, "out of the range of a double", id="real-underflow"),
    pytest.param(
        "'a' = 'b'", 5, "left side of '=' must be a blackboard entry", id="assign-literal"
    ),
    pytest.param("1 + x := 2", 7, "left side of ':='", id="assign-expression"),
    pytest.param("RED := 2", 1, "'RED' is an enum value", id="assign-enum"),
    # runtime errors
    pytest.param("nothere", 1, "'nothere' is not a blackboard entry", id="unknown"),
    pytest.param("@nothere", 1, "not an entry of the root blackboard", id="unknown-root"),
    pytest.param("1 + nothere", 5, "'nothere' is not a blackboard entry", id="unknown-column"),
    pytest.param("x and y", 3, "scripts write '&&', not 'and'", id="word-and"),
    pytest.param(
        "z = 1", 3, "'z' is not a blackboard entry (use := to create it)", id="eq-missing"
    ),
    pytest.param("z += 1", 3, "'z' is not a blackboard entry", id="plus-eq-missing"),
    pytest.param("'a' - 1", 5, "'-' can't take the string 'a' and the integer 1", id="str-minus"),
    pytest.param("'a' + 1", 5, "join a string and a number with '..'", id="str-plus-num"),
    pytest.param("1 .. 2", 3, "'..' joins strings", id="concat-two-numbers"),
    pytest.param("-'a'", 1, "'-' can't take the string 'a'", id="negate-string"),
    pytest.param("!'a'", 1, "'!' can't take the string", id="not-string"),
    pytest.param("5 ^ 5.1", 3, "'^' needs integers, not the real number 5.1", id="bit-real"),
    pytest.param("1 & 1/0", 3, "'&' needs integers", id="bit-inf"),
    pytest.param("~1e300", 1, "64-bit integer range", id="complement-range"),
    pytest.param("~(0/0)", 1, "64-bit integer range", id="complement-nan"),
    pytest.param("2 && true", 3, "only the integers 0 and 1 convert", id="and-int-2"),
    pytest.param("'a' || true", 5, "'||' can't take the string 'a'", id="or-string"),
    pytest.param("'abc' < 1", 7, "can't compare the string 'abc' with a number", id="cmp-str"),
    pytest.param("'3abc' == 3", 8, "holds no number", id="cmp-numeric-prefix"),
    pytest.param("' 3' == 3", 6, "holds no number", id="cmp-space-number"),
    pytest.param("'' ? 1 : 2", 4, "condition before '?'", id="ternary-empty-string"),
    pytest.param("'true' ? 1 : 2", 8, "condition before '?'", id="ternary-true-string"),
    pytest.param("false && nothere", 10, "'nothere'", id="and-evaluates-both-sides"),
]


@pytest.mark.parametrize(("text", "column", "message"), ERRORS)
def test_errors(text: str, column: int, message: str) -> None:
    with pytest.raises(ScriptError) as caught:
        run(text, env_with(x=1, y=2), enums=COLORS)
    error = caught.value
    assert message in error.message, str(error)
    assert error.column == column, str(error)
    assert str(error) == f"column {column}: {error.message}"
    assert "\n" not in str(error)


def test_script_error_is_a_bt_probe_error_and_pickles() -> None:
    error = ScriptError("something", 7)
    assert isinstance(error, BtProbeError)
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.message, copy.column, str(copy)) == ("something", 7, "column 7: something")


# --- assignments ---------------------------------------------------------------------------


def test_create_and_read_back() -> None:
    env = DictEnvironment()
    assert same(run("a := 3; b := 2.5; c := 'txt'; d := true", env), True)
    assert env.local == {"a": 3, "b": 2.5, "c": "txt", "d": True}
    assert same(run("a := 4", env), 4)  # := on an existing entry assigns like =


def test_assign_needs_an_entry_and_creates_none() -> None:
    env = DictEnvironment()
    for text in ("x = 1", "x += 1", "x -= 1", "x *= 1", "x /= 1"):
        with pytest.raises(ScriptError, match="use := to create it"):
            run(text, env)
    assert env.local == {}


@pytest.mark.parametrize(
    ("text", "entries", "expected", "stored"),
    [
        pytest.param("x = 7", {"x": 1}, 7, 7, id="int-int"),
        pytest.param("x = 2.0 * 3", {"x": 1}, 6, 6, id="whole-real-into-int"),
        pytest.param("x = true", {"x": 1}, 1, 1, id="bool-into-int"),
        pytest.param("x = '12'", {"x": 1}, 12, 12, id="numeric-string-into-int"),
        pytest.param("x = 'RED'", {"x": 0}, 1, 1, id="enum-string-into-int"),
        pytest.param("x = 'true'", {"x": 0}, 1, 1, id="true-string-into-int"),
        pytest.param("f = 3", {"f": 0.5}, 3.0, 3.0, id="int-into-real"),
        pytest.param("f = '2.5'", {"f": 0.5}, 2.5, 2.5, id="string-into-real"),
        pytest.param("b = 0", {"b": True}, False, False, id="zero-into-bool"),
        pytest.param("b = 1 < 2", {"b": False}, True, True, id="comparison-into-bool"),
        pytest.param("s = 'new'", {"s": "old"}, "new", "new", id="string-string"),
        pytest.param("x += 2", {"x": 1}, 3, 3, id="plus-eq-int"),
        pytest.param("x -= 2", {"x": 1}, -1, -1, id="minus-eq-int"),
        pytest.param("x *= 2.5", {"x": 2}, 5, 5, id="times-eq-int-whole"),
        pytest.param("x /= 2", {"x": 8}, 4, 4, id="div-eq-int-whole"),
        pytest.param("f /= 4", {"f": 1.0}, 0.25, 0.25, id="div-eq-real"),
        pytest.param("f /= 0", {"f": 1.0}, math.inf, math.inf, id="div-eq-zero-real"),
        pytest.param("s += 'b'", {"s": "a"}, "ab", "ab", id="plus-eq-string"),
        pytest.param("b += 1", {"b": False}, True, True, id="plus-eq-bool"),
        pytest.param("x := (x := 1) + 1", {}, 2, 2, id="inner-create-then-typed"),
        pytest.param("a := b := 5", {}, 5, 5, id="assignment-right-nested"),
        pytest.param("(x := 2) * 3", {}, 6.0, 2, id="assignment-in-expression"),
    ],
)
def test_typed_assignment(
    text: str, entries: dict[str, Value], expected: Value, stored: Value
) -> None:
    env = DictEnvironment(dict(entries))
    assert same(run(text, env, enums=COLORS), expected)
    name = re.match(r"\(?(\w+)", text)
    assert name is not None
    assert same(env.local[name.group(1)], stored)


@pytest.mark.parametrize(
    ("text", "entries", "message"),
    [
        pytest.param("x = 1.5", {"x": 1}, "which holds an integer", id="fraction-into-int"),
        pytest.param("x = 1e19", {"x": 1}, "signed 64-bit range", id="big-into-int"),
        pytest.param("x = 'msg'", {"x": 1}, "the string holds no number", id="text-into-int"),
        pytest.param("x = 'a'", {"x": 1.0}, "which holds a real number", id="text-into-real"),
        pytest.param("s = 1", {"s": "a"}, "which holds a string", id="number-into-string"),
        pytest.param("s = true", {"s": "a"}, "which holds a string", id="bool-into-string"),
        pytest.param("b = 2", {"b": True}, "which holds a boolean", id="two-into-bool"),
        pytest.param("x /= 2", {"x": 3}, "which holds an integer", id="div-eq-fraction-int"),
        pytest.param("x /= 0", {"x": 3}, "which holds an integer", id="div-eq-zero-int"),
        pytest.param("x -= 'a'", {"x": 3}, "'-=' can't take the string", id="minus-eq-string"),
        pytest.param("x += 'a'", {"x": 3}, "can't add the string 'a' to 'x'", id="num-plus-str"),
        pytest.param("s *= 2", {"s": "a"}, "needs 's' to hold a number", id="str-times-eq"),
        pytest.param("f = 2**62", {"f": 1.0}, "unknown operator", id="power-is-unknown"),
        pytest.param("f = big", {"f": 1.0, "big": 2**62}, "losing precision", id="int-precision"),
        pytest.param("x := x + 1", {}, "'x' is not a blackboard entry", id="self-reference"),
    ],
)
def test_assignment_errors(text: str, entries: dict[str, Value], message: str) -> None:
    env = DictEnvironment(dict(entries))
    with pytest.raises(ScriptError, match=re.escape(message)) as caught:
        run(text, env)
    assert caught.value.column >= 1
    assert env.local == entries  # a failed assignment writes nothing


def test_error_leaves_earlier_statements_done() -> None:
    env = DictEnvironment()
    with pytest.raises(ScriptError):
        run("a := 1; b := nothere; c := 3", env)
    assert env.local == {"a": 1}


# --- the root blackboard ------------------------------------------------------------------


def test_root_entries_are_separate_from_local_ones() -> None:
    env = DictEnvironment({"speed": 1.0}, root={"speed": 9.0})
    assert same(run("@speed - speed", env), 8.0)
    assert same(run("@made := 'r'; made := 'l'; @made .. made", env), "rl")
    assert env.root == {"speed": 9.0, "made": "r"}
    assert env.local == {"speed": 1.0, "made": "l"}
    with pytest.raises(ScriptError, match="'@x' is not an entry of the root blackboard"):
        run("@x = 1", DictEnvironment())
    with pytest.raises(ScriptError, match="'@x' is not an entry of the root blackboard"):
        run("@x", DictEnvironment({"x": 1}, root={}))


def test_without_a_root_dict_the_root_is_the_local_blackboard() -> None:
    env = DictEnvironment()
    run("@a := 1; a += 1", env)
    assert env.local == {"a": 2} and env.root is env.local


# --- enums ---------------------------------------------------------------------------------


def test_enums() -> None:
    env = DictEnvironment()
    assert same(run("c := BLUE; c == 3 && c != RED", env, enums=COLORS), True)
    assert env.local == {"c": 3}
    # an enum wins over an entry of the same name, but not over @name
    env = DictEnvironment({"RED": 99}, root={"RED": 42})
    assert same(run("RED", env, enums=COLORS), 1)
    assert same(run("@RED", env, enums=COLORS), 42)
    # a string holding an enum's name converts to it, as BT.CPP's StringToDouble does
    assert same(run("GREEN == 'GREEN'", enums=COLORS), True)
    assert parse_script("RED + x", enums=COLORS).variables() == frozenset({("x", False)})


def test_enum_table_must_hold_integers() -> None:
    with pytest.raises(TypeError):
        parse_script("1", enums={"A": 1.5})  # type: ignore[dict-item]
    with pytest.raises(ValueError, match="64-bit"):
        parse_script("1", enums={"A": 2**70})


# --- what a script touches -------------------------------------------------------------------


def test_variables_and_assigned() -> None:
    script = parse_script("a := b + @c; @d += 1; e = a ? f : g; RED", enums=COLORS)
    assert script.variables() == {
        ("a", False),
        ("b", False),
        ("c", True),
        ("d", True),
        ("e", False),
        ("f", False),
        ("g", False),
    }
    assert script.assigned() == {("a", False), ("d", True), ("e", False)}
    assert script.source == "a := b + @c; @d += 1; e = a ? f : g; RED"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a < b", True),
        ("!a", True),
        ("a && b || c", True),
        ("true", True),
        ("x ? a == 1 : false", True),
        ("a + 1", None),
        ("a - 1", False),
        ("'s' .. a", False),
        ("3", False),
        ("a", None),
        ("a := true", None),
        ("x ? 1 : true", None),
    ],
)
def test_is_boolean_like(text: str, expected: bool | None) -> None:
    assert parse_script(text).is_boolean_like() is expected


# --- environment values ----------------------------------------------------------------------


class _StrictEnvironment(DictEnvironment):
    """An environment that refuses writes the way a loader's might: with a column-1 error."""

    def set(self, name: str, root: bool, value: Value) -> None:
        raise ScriptError(f"'{name}' is read-only", 1)


def test_environment_errors_take_the_column_of_the_expression() -> None:
    env = _StrictEnvironment({"x": 1})
    with pytest.raises(ScriptError) as caught:
        run("1; x = 2", env)
    assert (caught.value.column, caught.value.message) == (6, "'x' is read-only")


def test_entries_of_other_types_are_errors() -> None:
    env = DictEnvironment({"obj": [1, 2], "huge": 2**80, "none": None})  # type: ignore[dict-item]
    for text, message in [
        ("obj", "'obj' holds a list"),
        ("huge + 1", "outside the signed 64-bit range"),
        ("none == 0", "holds a NoneType"),
    ]:
        with pytest.raises(ScriptError, match=re.escape(message)):
            run(text, env)


def test_numpy_numbers_read_as_python_numbers() -> None:
    np = pytest.importorskip("numpy")
    env = DictEnvironment({"i": np.int64(4), "f": np.float64(0.5)})
    assert same(run("i * f", env), 2.0)
    assert same(run("i", env), 4)


def test_no_python_object_is_reachable() -> None:
    # no attribute access, calls or indexing: a dot or bracket is a parse error, and a name
    # before parentheses is only a statement followed by another (as in BT.CPP)
    env = env_with(x="s", len=1, __import__=1)
    for text in ("x.__class__", "x[0]", "x,y", "{x}", "x.y"):
        with pytest.raises(ScriptError):
            run(text, env)
    assert same(run("len(x)", env), "s")
    assert same(run("__import__('os')", env), "os")


def test_the_package_never_evaluates_python() -> None:
    source = "\n".join(
        path.read_text() for path in Path(script_package.__file__).parent.glob("*.py")
    )
    forbidden = re.compile(r"(?<![.\w])(eval|exec|compile|literal_eval|__import__)\s*\(")
    assert not forbidden.search(source)
    assert not re.search(r"import pickle|pickle\.|marshal|importlib", source)


# --- BT.CPP's tests/script_parser_test.cpp (4.10), transcribed -----------------------------

RAISES = object()  # the step must raise ScriptError
Step = tuple[str, object] | Callable[[DictEnvironment], None]


def _entries(**expected: Value) -> Callable[[DictEnvironment], None]:
    def check(env: DictEnvironment) -> None:
        for key, value in expected.items():
            assert env.local[key] == value, key

    return check


def _key_count(count: int) -> Callable[[DictEnvironment], None]:
    def check(env: DictEnvironment) -> None:
        assert len(env.local) == count

    return check


def _put(**entries: Value) -> Callable[[DictEnvironment], None]:
    def change(env: DictEnvironment) -> None:
        env.local.update(entries)

    return change


GTEST_CASES: list[Any] = [
    pytest.param(
        [
            ("628", 628),
            ("-628", -628),
            ("0x100", 256),
            ("0X100", 256),
            ("3.14", 3.14),
            ("-3.14", -3.14),
            ("3.14e2", 314),
            ("3.14e-2", 0.0314),
            ("3e2", 300),
            ("3e-2", 0.03),
            ("'hello world '", "hello world "),
            ("true", 1),
            ("false", 0),
        ],
        None,
        id="ParserTest.AnyTypes",
    ),
    pytest.param(
        [
            ("0X100g", RAISES),
            ("0X100.", RAISES),
            ("3foo", RAISES),
            ("65.", RAISES),
            ("65.43foo", RAISES),
            ("foo", RAISES),
        ],
        None,
        id="ParserTest.AnyTypes_Failing",
    ),
    pytest.param(
        [
            ("x:= 3; y:=5; x+y", 8.0),
            _key_count(2),
            _entries(x=3, y=5),
            ("x+=1", 4.0),
            _entries(x=4),
            ("x += 1", 5.0),
            ("x-=1", 4.0),
            ("x -= 1", 3.0),
            ("x*=2", 6.0),
            ("-x", -6.0),
            ("x/=2", 3.0),
            _entries(x=3),
            ("y", 5.0),
            ("y/2", 2.5),
            ("y*2", 10.0),
            ("y-x", 2.0),
            ("y & x", 5 & 3),
            ("y | x", 5 | 3),
            ("y ^ x", 5 ^ 3),
            ("y ^ 5.1", RAISES),
            ("A:='hello'; B:=' '; C:='world'; A+B+C", "hello world"),
            _key_count(5),
            _entries(A="hello", B=" ", C="world"),
            ("A= '   right'; B= ' center '; C= 'left    '  ", "left    "),
            _key_count(5),
            _entries(A="   right", B=" center ", C="left    "),
            ("x=A", RAISES),
            ("x='msg'", RAISES),
            ("A=1.0", RAISES),
            (" 'hello' = 'world' ", RAISES),
            (" 'hello' = 2.0 ", RAISES),
            (" 3.0 = 2.0 ", RAISES),
            ("new_var=69", RAISES),
            _key_count(5),
            ("x < y", 1),
            ("y > x", 1),
            ("y != x", 1),
            ("y == x", 0),
            (" 'hello' == 'hello'", 1),
            (" 'hello' != 'world'", 1),
            (" 'hello' < 'world'", 1),
            (" 'hello' > 'world'", 0),
            ("x > y", 0),
            ("y < x", 0),
            ("y == x ? 'T' : 'F'", "F"),
            ("y != x ? 'T' : 'F'", "T"),
            ("y == 5", 1),
            ("x == 3", 1),
            (" true ", 1),
            (" 'true' ", "true"),
            ("v1:= true; v2:= false", 0),
            _entries(v1=1, v2=0),
            (" v2 = true ", 1),
            (" v2 = !false ", 1),
            (" v2 = !v2 ", 0),
            ("v1 && v2", 0),
            ("v1 || v2", 1),
            ("(y == x) && (x == 3)", 0),
            ("(y == x) || (x == 3)", 1),
            (" y == x  &&  x == 3 ", 0),
            (" y == x  ||  x == 3 ", 1),
            (" par1:='3'; par2:=3; par1==par2", 1),
            (" par1:='3'; par2:=4; par1!=par2", 1),
        ],
        None,
        id="ParserTest.Equations",
    ),
    pytest.param(
        [],
        None,
        id="ParserTest.NotInitializedComparison",
        marks=pytest.mark.skip(
            reason="needs an entry that exists with no value (a uint8_t port never written); "
            "an Environment of Python values can't hold one"
        ),
    ),
    pytest.param(
        [
            ("A:=RED", 1),
            ("B:=RED", 1),
            ("C:=BLUE", 3),
            ("A==B", 1),
            ("A!=C", 1),
            ("A", COLORS["RED"]),
            ("B", COLORS["RED"]),
            ("C", COLORS["BLUE"]),
        ],
        COLORS,
        id="ParserTest.EnumsBasic",
    ),
    pytest.param(
        [
            ("A:=THE_ANSWER; color1:=RED; color2:=BLUE; color3:=GREEN", 5),
            _entries(A=42, color1=1, color2=3, color3=5),
        ],
        {"THE_ANSWER": 42, **COLORS},
        id="ParserTest.EnumsXML (the Script node's code)",
    ),
    pytest.param(
        [
            (" deviceA:=BATT; deviceB:=CONTROLLER; battery_level:=30 ", 30),
            _put(isLowBattery=False),  # CheckLevel: 30 < 25
            ("!isLowBattery", 1),  # _skipIf: the first SaySomething is skipped
            (" battery_level:=20 ", 20),
            _put(isLowBattery=True),  # CheckLevel: 20 < 25
            ("!isLowBattery", 0),
            _entries(deviceA=1, deviceB=2, isLowBattery=True),
        ],
        {"BATT": 1, "CONTROLLER": 2},
        id="ParserTest.Enums_Issue_523 (its scripts and _skipIf)",
    ),
    pytest.param(
        [_put(find_enemy=0), ("find_enemy==0", 1)],
        None,
        id="ParserTest.Issue595 (its _skipIf)",
    ),
    pytest.param(
        [
            ("5 - 2 + 1", 4.0),
            ("10 - 3 - 2", 5.0),
            ("2 + 3 - 1", 4.0),
            ("12 / 3 / 2", 2.0),
            ("12 / 3 * 2", 8.0),
            ("2 + 3 * 4 - 1", 13.0),
            ("A:='hello'; B:=' world'; A .. B", "hello world"),
            ("A .. ' ' .. B", "hello  world"),
        ],
        None,
        id="ParserTest.OperatorAssociativity_Issue1029",
    ),
    pytest.param(
        [
            (
                (
                    "+6e66>6666.6+66\r6>6;6e62=6+6e66>66666'; en';o';o'; en'; "
                    "\x7fn\x7fr;6.6+66.H>6+6\x806\x1e;@e66"
                )
                * 10,
                RAISES,
            )
        ],
        None,
        id="ParserTest.ValidateScriptLargeError_Issue923",
    ),
    pytest.param(
        [
            ("A:=0; A!=-1", 1),
            ("A:=-1; A!=-1", 0),
            ("A:=0; A==-1", 0),
            ("A:=0; A>-1", 1),
            ("A:=0; A<-1", 0),
            (" A:=0 ", 0),
            ("A!=-1", 1),  # the _failureIf of the XML part
        ],
        None,
        id="ParserTest.CompareWithNegativeNumber_Issue832",
    ),
    pytest.param(
        [("A:=5;\nB:=6", 6), _entries(A=5, B=6)],
        None,
        id="ParserTest.NewLine",
    ),
    pytest.param(
        [
            ("'hello", RAISES),
            ("0x", RAISES),
            ("0xG", RAISES),
            ("3e", RAISES),
            ("3e+", RAISES),
            ("A:='65'; B:='66'; A..B", "6566"),
            ("", RAISES),
            ("   ", RAISES),
            ("\t\n\r", RAISES),
        ],
        None,
        id="ParserTest.TokenizerEdgeCases",
    ),
    pytest.param(
        [
            ("1 < 2 < 3", 1),
            ("3 > 2 > 1", 1),
            ("1 < 2 > 3", 0),
            ("5 == 5 == 5", 1),
            ("5 == 5 != 3", 1),
            ("1 <= 2 <= 3", 1),
            ("3 >= 2 >= 1", 1),
        ],
        None,
        id="ParserTest.ChainedComparisons",
    ),
    pytest.param(
        [
            ("6 | 3 & 5", 7),
            ("true && (6 | 0)", 1),
            ("false || true && true", 1),
            ("false && true || true", 1),
            ("(2 + 3) * 4", 20.0),
            ("2 * (3 + 4)", 14.0),
        ],
        None,
        id="ParserTest.OperatorPrecedence",
    ),
    pytest.param(
        [
            ("!true", 0),
            ("!false", 1),
            ("!!true", 1),
            ("~0", -1),
            ("-(3 + 2)", -5.0),
            ("10 + -3", 7.0),
        ],
        None,
        id="ParserTest.UnaryOperators",
    ),
    pytest.param(
        [
            ("true ? 1 : 2", 1),
            ("false ? 1 : 2", 2),
            ("true ? 2 + 3 : 10", 5.0),
            ("false ? 10 : 2 + 3", 5.0),
            ("3 > 2 ? 'yes' : 'no'", "yes"),
            ("3 < 2 ? 'yes' : 'no'", "no"),
        ],
        None,
        id="ParserTest.TernaryExpressions",
    ),
    pytest.param(
        [("a:=1;;; b:=2;;", 2), _entries(a=1, b=2), ("a:=10; b:=20; a+b", 30.0)],
        None,
        id="ParserTest.MultipleStatements",
    ),
    # the scripts of tests/gtest_preconditions.cpp
    pytest.param(
        [("A:=1; B:=1; C:=3", 3), ("A==B", 1), ("A==C", 0), ("A!=C", 1)],
        None,
        id="PreconditionsDecorator.Integers",
    ),
    pytest.param(
        [(" A:=1.1; B:=(1.0+0.1); C:= 2.0 ", 2.0), ("A==B", 1), ("A==C", 0), ("A!=C", 1)],
        None,
        id="PreconditionsDecorator.DoubleEquals",
    ),
    pytest.param(
        [
            ("A:='hello'", "hello"),
            ("B:='world'", "world"),
            ("C:='world'", "world"),
            (" A==B ", 0),
            (" B==C ", 1),
        ],
        None,
        id="PreconditionsDecorator.StringEquals",
    ),
    pytest.param(
        [_put(A=3), ("A!=3", 0), ("A=2", 2), ("A!=2", 0), ("A=1", 1), ("A!=1", 0)],
        None,
        id="Preconditions.Issue533",
    ),
    pytest.param(
        [_put(check=False), ("check == true", 0), _put(check=True), ("check==false", 0)],
        None,
        id="Preconditions.Issue615",
    ),
    pytest.param(
        [("value:=true", 1), ("param := value", 1), ("param != true", 0)],
        None,
        id="Preconditions.Remapping",
    ),
    pytest.param(
        [_put(A=1, B=0), ("A==1", 1), ("B=69", 69), _entries(B=69)],
        None,
        id="Preconditions.WhileCallsOnHalt",
    ),
]


@pytest.mark.parametrize(("steps", "enums"), GTEST_CASES)
def test_btcpp_cases(steps: list[Step], enums: dict[str, int] | None) -> None:
    env = DictEnvironment()
    for step in steps:
        if callable(step):
            step(env)
            continue
        text, expected = step
        if expected is RAISES:
            with pytest.raises(ScriptError):
                run(text, env, enums)
        else:
            actual = run(text, env, enums)
            assert actual == expected, f"{text!r} gave {actual!r}, expected {expected!r}"


# --- limits --------------------------------------------------------------------------------


def test_script_length_limit() -> None:
    assert run("1" + " " * (MAX_SCRIPT_CHARS - 1)) == 1
    with pytest.raises(ScriptError, match="over the limit") as caught:
        parse_script("1" + " " * MAX_SCRIPT_CHARS)
    assert caught.value.column == MAX_SCRIPT_CHARS + 1


@pytest.mark.parametrize(
    "deep",
    [
        lambda n: "(" * n + "1" + ")" * n,
        lambda n: "-" * n + "1",
        lambda n: "!" * n + "1",
        lambda n: "a := " * n + "1",
        lambda n: "true ? " * n + "1" + " : 0" * n,
        lambda n: "1 + (" * n + "1" + ")" * n,
    ],
    ids=["parens", "negations", "nots", "assignments", "ternaries", "sums"],
)
def test_nesting_limit(deep: Callable[[int], str]) -> None:
    assert isinstance(parse_script(deep(MAX_DEPTH // 2)), Script)
    longest = (MAX_SCRIPT_CHARS - len(deep(0))) // (len(deep(1)) - len(deep(0)))
    for n in (MAX_DEPTH + 1, longest):
        with pytest.raises(ScriptError, match="nested too deeply"):
            parse_script(deep(n))


def test_exactly_max_depth_parentheses_parse() -> None:
    assert run("(" * MAX_DEPTH + "1" + ")" * MAX_DEPTH) == 1
    with pytest.raises(ScriptError, match="nested too deeply"):
        parse_script("(" * (MAX_DEPTH + 1) + "1" + ")" * (MAX_DEPTH + 1))


def test_long_flat_expressions_are_shallow() -> None:
    count = MAX_SCRIPT_CHARS // 4
    assert run(" + ".join(["1"] * count)) == float(count)
    assert run(" < ".join(str(i) for i in range(1500))) is True
    assert run(" .. ".join(["'a'"] * 1400)) == "a" * 1400


def test_string_length_limit() -> None:
    env = DictEnvironment({"s": "x" * (MAX_STRING_CHARS // 2)})
    assert len(str(run("s .. s", env))) == MAX_STRING_CHARS
    for text in ("s .. s .. 'y'", "s + s + 'y'", "t := s .. s; t += 'y'"):
        with pytest.raises(ScriptError, match="over the limit"):
            run(text, env)


def test_string_work_limit() -> None:
    env = DictEnvironment({"s": "x" * (MAX_STRING_CHARS // 2)})
    per_join = MAX_STRING_CHARS // 2
    joins = MAX_STRING_WORK // per_join
    assert run("s .. '';" * joins, env) == env.local["s"]
    with pytest.raises(ScriptError, match="builds more than"):
        run("s .. '';" * (joins + 1), env)


def test_doubling_a_string_stops_at_the_limit() -> None:
    with pytest.raises(ScriptError, match="over the limit"):
        run("s := 'ab';" + "s += s;" * 40)


# --- fuzz ----------------------------------------------------------------------------------

_PIECES = [
    *["1", "0", "42", "0x1F", "2.5", "1e3", "3e-2", "9223372036854775807"],
    *["'a'", "'hello'", "''", "'3'", "'RED'", "'", "x", "y", "s", "b", "big", "n", "@x"],
    *["@r", "nothere", "RED", "true", "false", "and", "+", "-", "*", "/", "..", "&", "|"],
    *["^", "~", "!", "&&", "||", "<", "<=", "==", "!=", ">", ">=", "?", ":", ":=", "="],
    *["+=", "-=", "*=", "/=", "(", ")", ";", " ", "\n", "**", '"', "%", "@", ".", "é"],
    *["\x00", "9" * 30, "1e999", "0x" + "F" * 20, "1/0", "0/0"],
]
_ALPHABET = "0123456789abcxyzRED_@'\" \t\n+-*/.&|^~!<>=?:();%#e"

_HOSTILE: list[Callable[[int], str]] = [
    lambda n: "(" * n + "1" + ")" * n,
    lambda n: "(" * n,
    lambda n: "-" * n + "1",
    lambda n: "~" * n + "0",
    lambda n: "a := " * n + "1",
    lambda n: "true ? " * n + "1" + " : 0" * n,
    lambda n: " + ".join(["x"] * n),
    lambda n: " .. ".join(["s"] * n),
    lambda n: "s := 'ab'; " + "s := s .. s; " * n,
    lambda n: "q := 'abc';" + "q += q;" * n + "q .. q",
    lambda n: "9" * n,
    lambda n: "0x" + "F" * n,
    lambda n: "1e" + "9" * n,
    lambda n: "0." + "0" * n + "1",
    lambda n: "1" * n + ".5",
    lambda n: "'" + "x" * n,
    lambda n: "nothere" * n,
    lambda n: "big" + " * big" * n,
    lambda n: "s - " * n + "1",
    lambda n: "x < " * n + "'abc'",
    lambda n: "1" * (MAX_SCRIPT_CHARS + n),
]

_ATOMS = ["1", "0", "2.5", "0x10", "'a'", "'3'", "''", "true", "false", "x", "y", "s", "b"]
_ATOMS += ["big", "n", "@x", "@r", "RED", "nothere", "1e300", "(0/0)", "(1/0)"]
_BINARY = ["+", "-", "*", "/", "..", "&", "|", "^", "&&", "||", "<", "<=", "==", "!=", ">"]
_TARGETS = ["x", "y", "s", "b", "big", "new", "@r", "@new"]

# well-formed scripts, to reach the evaluator's type rules rather than the parser's errors
_well_formed = st.recursive(
    st.sampled_from(_ATOMS),
    lambda inner: st.one_of(
        st.builds("{} {} {}".format, inner, st.sampled_from(_BINARY), inner),
        st.builds("{}({})".format, st.sampled_from(["-", "!", "~", ""]), inner),
        st.builds("{} ? {} : {}".format, inner, inner, inner),
        st.builds(
            "({} {} {})".format,
            st.sampled_from(_TARGETS),
            st.sampled_from([":=", "=", "+=", "-=", "*=", "/="]),
            inner,
        ),
    ),
    max_leaves=16,
)

_fuzz_scripts = st.one_of(
    st.lists(_well_formed, min_size=1, max_size=4).map("; ".join),
    st.lists(st.sampled_from(_PIECES), max_size=40).map("".join),
    st.text(alphabet=_ALPHABET, max_size=60),
    st.text(max_size=30),
    st.builds(lambda make, n: make(n), st.sampled_from(_HOSTILE), st.integers(0, 3000)),
)


def _fuzz_environment() -> DictEnvironment:
    return DictEnvironment(
        {"x": 1, "y": 2.5, "s": "str", "b": True, "big": 2**62, "n": 0.0 / 1},
        root={"x": -1, "r": "root"},
    )


class _StepCounter:
    """Counts the syntax-tree nodes an evaluation visits, by wrapping the evaluator's one
    dispatch method for the duration of a `with` block."""

    def __init__(self) -> None:
        self.steps = 0
        self._original = evaluator_module._Evaluation.value

    def __enter__(self) -> _StepCounter:
        original = self._original

        def counted(evaluation: Any, expr: Any) -> Value:
            self.steps += 1
            return original(evaluation, expr)

        evaluator_module._Evaluation.value = counted  # type: ignore[method-assign, assignment]
        return self

    def __exit__(self, *exc: object) -> None:
        evaluator_module._Evaluation.value = self._original  # type: ignore[method-assign]


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=_fuzz_scripts)
def test_fuzz_only_script_errors_escape(text: str) -> None:
    started = time.process_time()
    env = _fuzz_environment()
    try:
        script = parse_script(text, enums=COLORS)
    except ScriptError as error:
        assert error.column >= 1 and "\n" not in str(error)
    else:
        for _ in range(2):  # a second run sees the first one's assignments
            with _StepCounter() as counter:
                try:
                    value = script.evaluate(env)
                except ScriptError as error:
                    assert error.column >= 1 and "\n" not in str(error)
                else:
                    assert type(value) in (bool, int, float, str)
                    assert not isinstance(value, str) or len(value) <= MAX_STRING_CHARS
                    assert not isinstance(value, int) or -(2**63) <= value < 2**63
            # no loops: each node runs at most once, and a node takes at least one character
            assert counter.steps <= len(text)
        for stored in (*env.local.values(), *env.root.values()):
            assert type(stored) in (bool, int, float, str)
    # loose: each case takes milliseconds of CPU; this only catches a runaway
    assert time.process_time() - started < 1.0, text[:80]
