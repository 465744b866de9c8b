"""Splits a script's text into tokens by BT.CPP's rules (src/script_tokenizer.cpp).

Whitespace is space, tab, newline and carriage return; strings are in single quotes, with no
escapes; numbers are decimal integers, `0x` hex integers and reals with a fraction and/or an
exponent; a name is an ASCII letter or `_` (or `@` for the root blackboard) then letters,
digits and `_`. Anything else is an error here, where BT.CPP makes it an error token that its
parser refuses.
"""

from __future__ import annotations

import enum
import string
from dataclasses import dataclass

from bt_probe.bt.script.errors import ScriptError
from bt_probe.bt.script.values import quote


class TokenKind(enum.Enum):
    """What a token is."""

    INTEGER = "integer"
    REAL = "real"
    STRING = "string"
    BOOLEAN = "boolean"
    NAME = "name"
    OPERATOR = "operator"
    END = "end"


@dataclass(frozen=True, slots=True)
class Token:
    """One token: its kind, its text (a string's contents without the quotes) and its 1-based
    column in the script."""

    kind: TokenKind
    text: str
    column: int

    def is_operator(self, *texts: str) -> bool:
        """Whether this is one of the operators (or delimiters) `texts`."""
        return self.kind is TokenKind.OPERATOR and self.text in texts

    def shown(self) -> str:
        """The token as a message shows it."""
        if self.kind is TokenKind.END:
            return "the end of the script"
        if self.kind is TokenKind.STRING:
            return quote(self.text)
        return quote(self.text, limit=24)


TWO_CHAR_OPERATORS = frozenset(
    {"..", "&&", "||", "==", "!=", "<=", ">=", ":=", "+=", "-=", "*=", "/="}
)
ONE_CHAR_OPERATORS = frozenset("+-*/&|^~!<>=?:();")

_WHITESPACE = frozenset(" \t\n\r")
_DIGITS = frozenset(string.digits)
_HEX_DIGITS = frozenset(string.hexdigits)
_NAME_START = frozenset(string.ascii_letters + "_@")
_NAME_CHARS = frozenset(string.ascii_letters + string.digits + "_")

# operators of other languages, each refused by name rather than as two stray tokens
_FOREIGN_OPERATORS = frozenset({"**", "//", "%", "<<", ">>", "===", "!==", "<>", "=>", "->"})


def tokenize(text: str) -> list[Token]:
    """The tokens of `text`, ending with an END token; raises ScriptError at the first bad one."""
    tokens: list[Token] = []
    i = 0
    n = len(text)
    while i < n:
        c = text[i]
        if c in _WHITESPACE:
            i += 1
            continue
        if c == "'":
            end = text.find("'", i + 1)
            if end < 0:
                raise ScriptError("unterminated string: no closing single quote", i + 1)
            tokens.append(Token(TokenKind.STRING, text[i + 1 : end], i + 1))
            i = end + 1
        elif c in _DIGITS:
            end, kind = _scan_number(text, i)
            tokens.append(Token(kind, text[i:end], i + 1))
            i = end
        elif c in _NAME_START:
            end = i + 1
            while end < n and text[end] in _NAME_CHARS:
                end += 1
            word = text[i:end]
            if word == "@":
                raise ScriptError("expected a name after '@' (the root blackboard)", i + 1)
            kind = TokenKind.BOOLEAN if word in ("true", "false") else TokenKind.NAME
            tokens.append(Token(kind, word, i + 1))
            i = end
        else:
            i = _scan_operator(text, i, tokens)
    tokens.append(Token(TokenKind.END, "", n + 1))
    return tokens


def _scan_operator(text: str, i: int, tokens: list[Token]) -> int:
    """Append the operator or delimiter at `i`; return the index after it."""
    for width in (3, 2, 1):
        if text[i : i + width] in _FOREIGN_OPERATORS:
            raise ScriptError(f"unknown operator {quote(text[i : i + width])}", i + 1)
    two = text[i : i + 2]
    if two in TWO_CHAR_OPERATORS:
        tokens.append(Token(TokenKind.OPERATOR, two, i + 1))
        return i + 2
    c = text[i]
    if c in ONE_CHAR_OPERATORS:
        tokens.append(Token(TokenKind.OPERATOR, c, i + 1))
        return i + 1
    if c == '"':
        raise ScriptError("strings are written in single quotes, not double quotes", i + 1)
    if c == ".":
        raise ScriptError(
            "unexpected '.' (strings join with '..'; a real number needs a digit before its '.')",
            i + 1,
        )
    raise ScriptError(f"unexpected character {quote(c)}", i + 1)


def _scan_number(text: str, start: int) -> tuple[int, TokenKind]:
    """The end and kind of the number at `start` (a digit), by BT.CPP's scanner: a malformed
    one (`65.`, `3foo`, `0x`, `3e+`) is an error naming all of it."""
    n = len(text)
    i = start
    if text[i] == "0" and i + 1 < n and text[i + 1] in "xX":
        i += 2
        digits_start = i
        while i < n and text[i] in _HEX_DIGITS:
            i += 1
        if i == digits_start:
            return _malformed(text, start, i, "'0x' must be followed by hex digits")
        if i < n and (text[i] == "." or text[i] in _NAME_CHARS):
            return _malformed(text, start, i, "a hex integer has no fraction or suffix")
        return i, TokenKind.INTEGER

    kind = TokenKind.INTEGER
    while i < n and text[i] in _DIGITS:
        i += 1
    if i < n and text[i] == ".":
        following = text[i + 1] if i + 1 < n else ""
        if following in _DIGITS and following:
            kind = TokenKind.REAL
            i += 1
            while i < n and text[i] in _DIGITS:
                i += 1
        elif following != ".":  # "65.." is the integer 65 and the operator ".."
            return _malformed(text, start, i + 1, "a '.' must be followed by digits")
    if i < n and text[i] in "eE":
        kind = TokenKind.REAL
        i += 1
        if i < n and text[i] in "+-":
            i += 1
        if i >= n or text[i] not in _DIGITS:
            return _malformed(text, start, i, "an exponent needs digits")
        while i < n and text[i] in _DIGITS:
            i += 1
    if i < n and text[i] in _NAME_START:
        return _malformed(text, start, i, "a number can't run into a name")
    return i, kind


def _malformed(text: str, start: int, end: int, reason: str) -> tuple[int, TokenKind]:
    """Raise the error for a malformed number from `start`, taking in the letters, digits and
    dots that run on from `end` as BT.CPP does."""
    while end < len(text) and (text[end] in _NAME_CHARS or text[end] == "."):
        end += 1
    raise ScriptError(f"malformed number {quote(text[start:end], limit=24)}: {reason}", start + 1)
