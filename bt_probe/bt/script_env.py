"""Where a BT.CPP script's variables live: py_trees' blackboard, through a tree's key scoping.

The loader gives each SubTree instance its own keys by renaming them (`bt_probe.bt.loader`),
so a script's `x` inside an instance is a different blackboard key from the main tree's `x`.
A `KeyResolver` maps a script variable (name, root) to that key, or to the literal text a
`<SubTree>` element gave the port; `@name` is always the main tree's `name`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import py_trees

from bt_probe.bt.script import ScriptError, Value

__all__ = ["BlackboardEnvironment", "KeyResolver", "Literal", "identity_keys"]


@dataclass(frozen=True)
class Literal:
    """A variable the enclosing `<SubTree>` set to literal text: it reads as that text."""

    text: str


#: (name, root) -> the blackboard key it is, or the Literal it was given.
KeyResolver = Callable[[str, bool], "str | Literal"]


def identity_keys(name: str, root: bool) -> str | Literal:
    """Outside any SubTree (or built without the loader): a variable is the key it names."""
    return name


class BlackboardEnvironment:
    """A script `Environment` over py_trees' blackboard, with the node's key scoping."""

    def __init__(self, resolve: KeyResolver = identity_keys) -> None:
        self.resolve = resolve

    def get(self, name: str, root: bool) -> Value:
        target = self.resolve(name, root)
        if isinstance(target, Literal):
            return target.text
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
        py_trees.blackboard.Blackboard.set("/" + target, value)

    def exists(self, name: str, root: bool) -> bool:
        target = self.resolve(name, root)
        if isinstance(target, Literal):
            return True
        return ("/" + target) in py_trees.blackboard.Blackboard.storage
