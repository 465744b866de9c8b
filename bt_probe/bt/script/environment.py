"""Where a script's variables live: the `Environment` protocol, and a plain one over dicts."""

from __future__ import annotations

from typing import Protocol

from bt_probe.bt.script.values import Value


class Environment(Protocol):
    """A script's blackboard: `root` selects the root blackboard (the script's `@name`)."""

    def get(self, name: str, root: bool) -> Value:
        """The entry's value; raises KeyError when there is no such entry."""
        ...

    def set(self, name: str, root: bool, value: Value) -> None:
        """Create the entry or replace its value."""
        ...

    def exists(self, name: str, root: bool) -> bool:
        """Whether the entry exists."""
        ...


class DictEnvironment:
    """An Environment over two dicts: `local` for `name`, `root` for `@name`.

    Without a `root`, the root blackboard is the local one, as for a script in the main tree.
    """

    def __init__(
        self, local: dict[str, Value] | None = None, root: dict[str, Value] | None = None
    ) -> None:
        self.local: dict[str, Value] = {} if local is None else local
        self.root: dict[str, Value] = self.local if root is None else root

    def _entries(self, root: bool) -> dict[str, Value]:
        return self.root if root else self.local

    def get(self, name: str, root: bool) -> Value:
        """The entry's value; KeyError when absent."""
        return self._entries(root)[name]

    def set(self, name: str, root: bool, value: Value) -> None:
        """Create the entry or replace its value."""
        self._entries(root)[name] = value

    def exists(self, name: str, root: bool) -> bool:
        """Whether the entry exists."""
        return name in self._entries(root)

    def __repr__(self) -> str:
        if self.root is self.local:
            return f"DictEnvironment({self.local!r})"
        return f"DictEnvironment({self.local!r}, root={self.root!r})"
