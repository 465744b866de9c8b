"""Bounds on what one script may cost: its length, its nesting and the strings it builds.

The language has no loops, so a script's running time is linear in its size once these hold.
"""

from __future__ import annotations

#: The longest script text accepted, in characters.
MAX_SCRIPT_CHARS = 10_000

#: The deepest nesting of sub-expressions (parentheses, operands of unary and binary operators,
#: ternary branches, right-hand sides of assignments): deeper is refused, never a RecursionError.
MAX_DEPTH = 64

#: The longest string value a script may build.
MAX_STRING_CHARS = 1_000_000

#: The most characters of strings one evaluation may build in all (every `..`, `+` and `+=`
#: on strings counts its result), so a script of many concatenations stays cheap.
MAX_STRING_WORK = 16 * MAX_STRING_CHARS
