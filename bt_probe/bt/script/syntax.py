"""The syntax tree of a parsed script: immutable nodes, each with its column and its depth.

Runs of left-associative operators of one precedence (`a + b - c .. d`) are one `Chain`, and
runs of comparisons one `Comparison`, so a long flat expression is a shallow tree.
"""

from __future__ import annotations

from dataclasses import dataclass

from bt_probe.bt.script.values import Value

#: Operators that assign to an entry.
ASSIGNMENTS = frozenset({":=", "=", "+=", "-=", "*=", "/="})

#: Comparison operators, which chain: `a < b < c` is `a < b && b < c`.
COMPARISONS = frozenset({"==", "!=", "<", "<=", ">", ">="})


@dataclass(frozen=True, slots=True)
class Literal:
    """A number, string or boolean written in the script."""

    value: Value
    column: int
    depth: int = 1


@dataclass(frozen=True, slots=True)
class Name:
    """A blackboard entry: `name`, or `@name` (root=True) on the root blackboard."""

    name: str
    root: bool
    column: int
    depth: int = 1

    @property
    def display(self) -> str:
        """The name as the script writes it."""
        return "@" + self.name if self.root else self.name


@dataclass(frozen=True, slots=True)
class EnumValue:
    """A registered enum's name, which stands for its integer."""

    name: str
    value: int
    column: int
    depth: int = 1


@dataclass(frozen=True, slots=True)
class Unary:
    """`-x`, `!x` or `~x`."""

    op: str
    operand: Expr
    column: int
    depth: int


@dataclass(frozen=True, slots=True)
class Operation:
    """One step of a chain: the operator, its column and its right operand."""

    op: str
    column: int
    operand: Expr


@dataclass(frozen=True, slots=True)
class Chain:
    """`first op1 x1 op2 x2 ...`, all one precedence, evaluated left to right."""

    first: Expr
    rest: tuple[Operation, ...]
    depth: int


@dataclass(frozen=True, slots=True)
class Comparison:
    """`x0 op1 x1 op2 x2 ...`: true when every adjacent pair compares true; it stops at the
    first false pair without evaluating the operands after it."""

    first: Expr
    rest: tuple[Operation, ...]
    depth: int


@dataclass(frozen=True, slots=True)
class Ternary:
    """`condition ? then : otherwise`; `column` is the `?`'s."""

    condition: Expr
    then: Expr
    otherwise: Expr
    column: int
    depth: int


@dataclass(frozen=True, slots=True)
class Assignment:
    """`target op value` for op in ASSIGNMENTS; `column` is the operator's."""

    target: Name
    op: str
    value: Expr
    column: int
    depth: int


Expr = Literal | Name | EnumValue | Unary | Chain | Comparison | Ternary | Assignment


def column_of(expr: Expr) -> int:
    """The column that errors about `expr` point at: its operator's, or its own."""
    if isinstance(expr, Chain | Comparison):
        return expr.rest[0].column
    return expr.column
