"""Write stamps on the py_trees blackboard: BT.CPP's per-entry `sequence_id`, for py_trees.

BT.CPP bumps an entry's `sequence_id` on every write, and WasEntryUpdated /
SkipUnlessUpdated / WaitValueUpdate compare it with the id they saw last. py_trees keeps no
such count, but every write it makes, by any writer, is one statement,
`Blackboard.storage[key] = value`: `Client.__setattr__` and `Client.set` (a behaviour's own
client, a port output, SetBlackboard, a script writing through a client) and the static
`Blackboard.set` all end there, and deletes end in `del Blackboard.storage[key]`.

`install()` swaps the class attribute `Blackboard.storage` for a `StampedStorage`, a dict
that keeps its contents and stamps each key, on each write, with the next number of a
process-wide counter (so a key that is removed and written again never gets an old stamp
back). py_trees reads `Blackboard.storage` afresh at every access, so every client sees the
new dict at once. Only the entry-update nodes call `install()`, when they are built (and again
at each tick, should something have swapped the storage back): a process that never builds
one keeps py_trees' plain dict, and pays nothing; once installed, a write costs one Python-level
`__setitem__` more. `Blackboard.clear()` empties the storage (and its stamps) but keeps it.

Not seen, as in BT.CPP: changes made inside a stored object (`bb.path.append(p)`, or
`Blackboard.set("a.b", v)`, which sets an attribute of the object in "a"), since the entry
itself is not written. Keys present when the storage is swapped get fresh stamps: they count
as written once, as a BT.CPP entry that holds a value has been.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from typing import Any

from py_trees.blackboard import Blackboard

__all__ = ["StampedStorage", "install", "stamp"]

_counter = itertools.count(1)


class StampedStorage(dict[str, Any]):
    """Blackboard storage that stamps each key with the counter's next value at each write."""

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        super().__init__(data or {})
        self.stamps: dict[str, int] = {key: next(_counter) for key in self}

    def __setitem__(self, key: str, value: Any) -> None:
        super().__setitem__(key, value)
        self.stamps[key] = next(_counter)

    def __delitem__(self, key: str) -> None:
        super().__delitem__(key)
        self.stamps.pop(key, None)

    def __ior__(self, other: Any) -> StampedStorage:  # type: ignore[override,misc]
        self.update(other)
        return self

    def update(self, other: Any = (), /, **more: Any) -> None:
        pairs: Iterable[tuple[str, Any]] = other.items() if isinstance(other, Mapping) else other
        for key, value in itertools.chain(pairs, more.items()):
            self[key] = value

    def setdefault(self, key: str, default: Any = None, /) -> Any:
        if key not in self:
            self[key] = default
        return self[key]

    def pop(self, key: str, /, *default: Any) -> Any:
        self.stamps.pop(key, None)
        return super().pop(key, *default)

    def popitem(self) -> tuple[str, Any]:
        key, value = super().popitem()
        self.stamps.pop(key, None)
        return key, value

    def clear(self) -> None:
        super().clear()
        self.stamps.clear()


def install() -> StampedStorage:
    """Make `Blackboard.storage` a StampedStorage (keeping its contents); return it."""
    storage = Blackboard.storage
    if not isinstance(storage, StampedStorage):
        storage = StampedStorage(storage)
        Blackboard.storage = storage
    return storage


def stamp(key: str) -> int | None:
    """The write stamp of blackboard entry `key` (a bare or absolute name), None if absent."""
    return install().stamps.get(Blackboard.absolute_name(Blackboard.separator, key))
