"""A Pratt parser for BT.CPP's script grammar, with BT.CPP's binding powers
(src/script_parser.cpp), from tokens to the syntax tree of `syntax`.

Binding powers, loosest first: assignments 2 (right side a whole expression, not chained
further), `?:` 4, `||` 6, `&&` 8, comparisons 10 (chained), `|` `^` 12, `&` 14,
`+` `-` `..` 16, `*` `/` 18, prefix `-` `!` `~` 20. Binary operators are left-associative.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from bt_probe.bt.script.errors import ScriptError
from bt_probe.bt.script.lexer import Token, TokenKind
from bt_probe.bt.script.limits import MAX_DEPTH
from bt_probe.bt.script.syntax import (
    ASSIGNMENTS,
    COMPARISONS,
    Assignment,
    Chain,
    Comparison,
    EnumValue,
    Expr,
    Literal,
    Name,
    Operation,
    Ternary,
    Unary,
    column_of,
)
from bt_probe.bt.script.values import INT64_MAX, decimal_to_float, quote

ASSIGNMENT_BP = 2
TERNARY_BP = 4
COMPARISON_BP = 10
PREFIX_BP = 20

_INFIX_BP: dict[str, int] = {
    **dict.fromkeys(ASSIGNMENTS, ASSIGNMENT_BP),
    "?": TERNARY_BP,
    "||": 6,
    "&&": 8,
    **dict.fromkeys(COMPARISONS, COMPARISON_BP),
    "|": 12,
    "^": 12,
    "&": 14,
    "+": 16,
    "-": 16,
    "..": 16,
    "*": 18,
    "/": 18,
}

_PREFIX_OPERATORS = frozenset({"-", "!", "~"})


@dataclass(frozen=True)
class Parsed:
    """A parsed script: its statements and the entries it reads or writes."""

    statements: tuple[Expr, ...]
    variables: frozenset[tuple[str, bool]]
    assigned: frozenset[tuple[str, bool]]


def parse(tokens: list[Token], enums: Mapping[str, int]) -> Parsed:
    """Parse the tokens of a whole script (ending with END); raises ScriptError."""
    return _Parser(tokens, enums).script()


class _Parser:
    """One pass over a script's tokens."""

    def __init__(self, tokens: list[Token], enums: Mapping[str, int]) -> None:
        self._tokens = tokens
        self._enums = enums
        self._at = 0
        self._level = -1
        self._variables: set[tuple[str, bool]] = set()
        self._assigned: set[tuple[str, bool]] = set()

    # --- tokens ---

    def _peek(self) -> Token:
        return self._tokens[self._at]

    def _advance(self) -> Token:
        token = self._tokens[self._at]
        if token.kind is not TokenKind.END:
            self._at += 1
        return token

    def _previous(self) -> Token | None:
        return self._tokens[self._at - 1] if self._at > 0 else None

    # --- grammar ---

    def script(self) -> Parsed:
        """Statements until the end. As in BT.CPP, `;` may follow any statement any number of
        times, and a statement may also simply follow the one before."""
        if self._peek().kind is TokenKind.END:
            raise ScriptError("empty script", 1)
        statements: list[Expr] = []
        while self._peek().kind is not TokenKind.END:
            statements.append(self._expression(0))
            while self._peek().is_operator(";"):
                self._advance()
        return Parsed(tuple(statements), frozenset(self._variables), frozenset(self._assigned))

    def _expression(self, min_bp: int) -> Expr:
        """An expression whose operators all bind at least as tightly as `min_bp`."""
        self._level += 1
        if self._level > MAX_DEPTH:
            raise ScriptError(
                f"expression nested too deeply (more than {MAX_DEPTH} levels)",
                self._peek().column,
            )
        first = self._prefix()
        links: list[Operation] = []
        links_bp = 0
        while True:
            token = self._peek()
            bp = _INFIX_BP.get(token.text) if token.kind is TokenKind.OPERATOR else None
            if bp is None or bp < min_bp:
                break
            if token.text in ASSIGNMENTS:
                first = self._assignment(self._chain(first, links))
                links = []
                break
            if token.text == "?":
                first = self._ternary(self._chain(first, links))
                links = []
                break
            if token.text in COMPARISONS:
                first = self._comparison(self._chain(first, links))
                links = []
                continue
            self._advance()
            operand = self._expression(bp + 1)
            if links and bp != links_bp:
                first = self._chain(first, links)
                links = []
            links.append(Operation(token.text, token.column, operand))
            links_bp = bp
        self._level -= 1
        return self._chain(first, links)

    def _prefix(self) -> Expr:
        """A literal, a name, a parenthesised expression or a prefix operator and its operand."""
        before = self._previous()
        token = self._advance()
        if token.kind is TokenKind.OPERATOR:
            if token.text in _PREFIX_OPERATORS:
                operand = self._expression(PREFIX_BP)
                return self._checked(Unary(token.text, operand, token.column, operand.depth + 1))
            if token.text == "(":
                inner = self._expression(0)
                closing = self._peek()
                if not closing.is_operator(")"):
                    raise ScriptError(
                        self._expected(f"')' to close the '(' at column {token.column}", closing),
                        closing.column,
                    )
                self._advance()
                return inner
        if token.kind is TokenKind.INTEGER:
            return Literal(_integer(token), token.column)
        if token.kind is TokenKind.REAL:
            value = decimal_to_float(token.text)
            if value is None:
                raise ScriptError(
                    f"number {token.shown()} is out of the range of a double", token.column
                )
            return Literal(value, token.column)
        if token.kind is TokenKind.STRING:
            return Literal(token.text, token.column)
        if token.kind is TokenKind.BOOLEAN:
            return Literal(token.text == "true", token.column)
        if token.kind is TokenKind.NAME:
            return self._name(token)
        raise _missing_operand(token, before)

    def _name(self, token: Token) -> Expr:
        root = token.text.startswith("@")
        name = token.text[1:] if root else token.text
        if not root and name in self._enums:
            return EnumValue(name, self._enums[name], token.column)
        self._variables.add((name, root))
        return Name(name, root, token.column)

    def _assignment(self, target: Expr) -> Expr:
        op = self._advance()
        if isinstance(target, EnumValue):
            raise ScriptError(
                f"'{target.name}' is an enum value, not a blackboard entry: it can't be assigned",
                target.column,
            )
        if not isinstance(target, Name):
            raise ScriptError(
                f"the left side of '{op.text}' must be a blackboard entry's name", op.column
            )
        value = self._expression(0)
        self._assigned.add((target.name, target.root))
        return self._checked(Assignment(target, op.text, value, op.column, value.depth + 1))

    def _ternary(self, condition: Expr) -> Expr:
        question = self._advance()
        then = self._expression(0)
        colon = self._peek()
        if not colon.is_operator(":"):
            raise ScriptError(
                self._expected(f"':' for the '?' at column {question.column}", colon),
                colon.column,
            )
        self._advance()
        otherwise = self._expression(TERNARY_BP)
        depth = 1 + max(condition.depth, then.depth, otherwise.depth)
        return self._checked(Ternary(condition, then, otherwise, question.column, depth))

    def _comparison(self, first: Expr) -> Expr:
        links: list[Operation] = []
        while (token := self._peek()).kind is TokenKind.OPERATOR and token.text in COMPARISONS:
            self._advance()
            links.append(Operation(token.text, token.column, self._expression(COMPARISON_BP + 1)))
        depth = 1 + max(first.depth, *(link.operand.depth for link in links))
        return self._checked(Comparison(first, tuple(links), depth))

    def _chain(self, first: Expr, links: list[Operation]) -> Expr:
        if not links:
            return first
        depth = 1 + max(first.depth, *(link.operand.depth for link in links))
        return self._checked(Chain(first, tuple(links), depth))

    # --- errors ---

    def _checked(self, expr: Expr) -> Expr:
        if expr.depth > MAX_DEPTH:
            raise ScriptError(
                f"expression nested too deeply (more than {MAX_DEPTH} levels)", column_of(expr)
            )
        return expr

    @staticmethod
    def _expected(what: str, got: Token) -> str:
        if got.kind is TokenKind.END:
            return f"unexpected end of script, expected {what}"
        return f"expected {what}, got {got.shown()}"


def _missing_operand(token: Token, before: Token | None) -> ScriptError:
    """The error for a token where an operand should be, naming the operator that wanted it."""
    after = ""
    if before is not None and before.kind is TokenKind.OPERATOR and before.text != ")":
        after = f" after {quote(before.text)}"
    if token.kind is TokenKind.END:
        column = before.column if before is not None else token.column
        return ScriptError(f"unexpected end of script, expected an expression{after}", column)
    return ScriptError(f"expected an expression{after}, got {token.shown()}", token.column)


def _integer(token: Token) -> int:
    """An integer literal's value; beyond int64 is an error (BT.CPP's from_chars leaves 0)."""
    text = token.text
    if text[:2] in ("0x", "0X"):
        digits, base, max_digits = text[2:].lstrip("0"), 16, 16
    else:
        digits, base, max_digits = text.lstrip("0"), 10, 19
    # the length check comes first: int() of thousands of digits is slow, or refused
    if len(digits) > max_digits or (digits and int(digits, base) > INT64_MAX):
        raise ScriptError(
            f"integer {token.shown()} is outside the signed 64-bit range", token.column
        )
    return int(digits, base) if digits else 0
