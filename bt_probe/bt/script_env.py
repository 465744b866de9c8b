"""Where a BT.CPP script's variables live: py_trees' blackboard, through a tree's key scoping.

The loader gives each SubTree instance its own keys by renaming them (`bt_probe.bt.loader`),
so a script's `x` inside an instance is a different blackboard key from the main tree's `x`.
A `KeyResolver` maps a script variable (name, root) to that key, or to the literal text a
`<SubTree>` element gave the port; `@name` is always the main tree's `name`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Container, Mapping
from dataclasses import dataclass

import py_trees

from bt_probe.bt.ports import PortError, check_entry_write
from bt_probe.bt.script import ScriptError, Value

__all__ = ["BlackboardEnvironment", "KeyResolver", "Literal", "identity_keys", "literal_value"]


@dataclass(frozen=True)
class Literal:
    """A variable the enclosing `<SubTree>` set to literal text: it reads as BT.CPP stores
    such a text in the SubTree's blackboard (`value`): an integer if it is one, else a number
    if it is one, else the text."""

    text: str

    @property
    def value(self) -> Value:
        return literal_value(self.text)


_INT = re.compile(r"-?[0-9]+")
# What std::from_chars(double) takes in full: no '+', no spaces, no hex; inf and nan too.
_REAL = re.compile(r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|-?(?i:inf(?:inity)?|nan)")


def literal_value(text: str) -> Value:
    """A `<SubTree>` literal as BT.CPP 4.10's XML parser stores it in the SubTree's
    blackboard (xml_parsing.cpp): an integer when the whole text is one (no '.', 'e' or 'E')
    and fits 64 bits, else a double when the whole text is one, else the text itself."""
    if not any(c in text for c in ".eE") and _INT.fullmatch(text):
        number = int(text)
        if -(2**63) <= number < 2**63:
            return number
    if _REAL.fullmatch(text):
        return float(text)
    return text


#: (name, root) -> the blackboard key it is, or the Literal it was given.
KeyResolver = Callable[[str, bool], "str | Literal"]


def identity_keys(name: str, root: bool) -> str | Literal:
    """Outside any SubTree (or built without the loader): a variable is the key it names."""
    return name


class BlackboardEnvironment:
    """A script `Environment` over py_trees' blackboard, with the node's key scoping.

    `declared` holds the blackboard keys the tree's ports declare: BT.CPP creates those
    entries (empty) when it builds the tree, so a script may assign one with `=` before
    anything has written it. It is only looked into, when a script asks whether an entry
    exists, so it may be filled after the environment is made.
    """

    def __init__(
        self, resolve: KeyResolver = identity_keys, declared: Container[str] = frozenset()
    ) -> None:
        self.resolve = resolve
        self.declared = declared

    def get(self, name: str, root: bool) -> Value:
        target = self.resolve(name, root)
        if isinstance(target, Literal):
            return target.value
        storage = py_trees.blackboard.Blackboard.storage
        value = storage["/" + target]  # KeyError when absent, as Environment says
        if isinstance(value, bool | int | float | str):
            return value
        raise ScriptError(f"'{name}' holds a {type(value).__name__}, which scripts cannot read", 1)

    def set(self, name: str, root: bool, value: Value) -> None:
        target = self.resolve(name, root)
        if isinstance(target, Literal):
            raise ScriptError(
                f"cannot assign to '{name}': the SubTree gives it the literal {target.text!r}"
                " (remap it to a {key} to write it)",
                1,
            )
        py_trees.blackboard.Blackboard.set("/" + target, self._locked(name, target, value))

    def _locked(self, name: str, target: str, value: Value) -> Value:
        """`value` as an entry not written yet takes it: one that a typed port of the tree
        declared parses a string to the port's type, as BT.CPP's typed entries do. (The
        evaluator itself keeps the type of an entry that holds a value.)"""
        kind = self._declared_type(target)
        if not isinstance(value, str) or kind is None or kind is str:
            return value
        if py_trees.blackboard.Blackboard.storage.get("/" + target) is not None:
            return value
        try:
            return check_entry_write(target, value, kind)
        except PortError as e:
            raise ScriptError(f"cannot assign to '{name}': {e}", 1) from None

    def _declared_type(self, target: str) -> type | None:
        """The type a typed port of the tree declared entry `target` with, if known."""
        if isinstance(self.declared, Mapping):
            kind = getattr(self.declared.get(target), "type", None)
            return kind if isinstance(kind, type) else None
        return None

    def exists(self, name: str, root: bool) -> bool:
        target = self.resolve(name, root)
        if isinstance(target, Literal):
            return True
        return ("/" + target) in py_trees.blackboard.Blackboard.storage or target in self.declared
