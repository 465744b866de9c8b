"""A parsed script, ready to run many times: `parse_script` makes one, `Script.evaluate` runs it."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from bt_probe.bt.script.environment import Environment
from bt_probe.bt.script.errors import ScriptError
from bt_probe.bt.script.evaluate import evaluate
from bt_probe.bt.script.lexer import tokenize
from bt_probe.bt.script.limits import MAX_SCRIPT_CHARS
from bt_probe.bt.script.parser import parse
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
from bt_probe.bt.script.values import INT64_MAX, INT64_MIN, Value


def parse_script(text: str, enums: Mapping[str, int] | None = None) -> Script:
    """Parse BT.CPP script `text`; the names in `enums` stand for their integers.

    Raises ScriptError for any text that is not a valid script, or is over the limits.
    """
    if len(text) > MAX_SCRIPT_CHARS:
        raise ScriptError(
            f"script is {len(text)} characters long, over the limit of {MAX_SCRIPT_CHARS}",
            MAX_SCRIPT_CHARS + 1,
        )
    table = dict(enums or {})
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"enum {name!r} must be an int, not {type(value).__name__}")
        if not INT64_MIN <= value <= INT64_MAX:
            raise ValueError(f"enum {name!r} is outside the signed 64-bit range")
    parsed = parse(tokenize(text), table)
    return Script(text, parsed.statements, table, parsed.variables, parsed.assigned)


class Script:
    """A parsed script: its source, its statements and the entries it touches."""

    __slots__ = ("_assigned", "_enums", "_variables", "source", "statements")

    def __init__(
        self,
        source: str,
        statements: tuple[Expr, ...],
        enums: Mapping[str, int],
        variables: frozenset[tuple[str, bool]],
        assigned: frozenset[tuple[str, bool]],
    ) -> None:
        self.source = source
        self.statements = statements
        self._enums: Mapping[str, int] = MappingProxyType(dict(enums))
        self._variables = variables
        self._assigned = assigned

    def evaluate(self, env: Environment) -> Value:
        """Run the script against `env`; its value is the last statement's.

        Raises ScriptError, with the column of the failing sub-expression, for a missing
        entry, a type mismatch or a value over the limits; assignments made before the error
        stay made, as in BT.CPP.
        """
        return evaluate(self.statements, env, self._enums)

    def variables(self) -> frozenset[tuple[str, bool]]:
        """Every entry, as (name, root), that the script reads or writes (enums excluded)."""
        return self._variables

    def assigned(self) -> frozenset[tuple[str, bool]]:
        """Every entry, as (name, root), that the script writes."""
        return self._assigned

    def is_boolean_like(self) -> bool | None:
        """Whether the script's value is a boolean: True when it always is (a comparison,
        `&&`, `||`, `!`, true or false), False when it never is (a number or a string), None
        when that depends on the blackboard."""
        kind = _static_kind(self.statements[-1])
        return None if kind is None else kind == "boolean"

    def __repr__(self) -> str:
        return f"Script({self.source!r})"


def _static_kind(expr: Expr) -> str | None:
    """Which of "boolean", "number" or "string" `expr` gives, where the parse alone says."""
    match expr:
        case Literal(value=value):
            if isinstance(value, bool):
                return "boolean"
            return "string" if isinstance(value, str) else "number"
        case EnumValue():
            return "number"
        case Comparison():
            return "boolean"
        case Unary(op=op):
            return "boolean" if op == "!" else "number"
        case Chain(rest=rest):
            ops = {link.op for link in rest}
            if ops <= {"&&", "||"}:
                return "boolean"
            if ops == {".."}:
                return "string"
            if ops <= {"-", "*", "/", "&", "|", "^"}:
                return "number"
            return None
        case Ternary(then=then, otherwise=otherwise):
            kind = _static_kind(then)
            return kind if kind == _static_kind(otherwise) else None
        case Name() | Assignment():
            return None
    return None
