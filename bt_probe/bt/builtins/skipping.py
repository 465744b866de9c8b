"""BT.CPP's SKIPPED status, on py_trees, which has none.

A node that BT.CPP would report SKIPPED (a `_skipIf` that held, a `_while` that was false, a
SkipUnlessUpdated with nothing new, RunOnce after its run) ends its tick with py_trees'
SUCCESS and `bt_skipped = True`. Our controls and decorators ask `was_skipped(child)` and
treat the child as BT.CPP does (a Sequence goes on to the next child; a Sequence whose
children were all skipped is itself skipped). A parent that does not know the convention (a
user's own py_trees composite) sees a success, the nearest py_trees meaning.

`bt_skipped` holds only for the tick that set it: a node that can skip clears it at the start
of each of its ticks (`clear_skipped`; the pre-condition wrapper does this for any node it
wraps), and it counts only while the node's status is still SUCCESS (a halt resets that).
"""

from __future__ import annotations

import py_trees
from py_trees.common import Status

__all__ = ["SKIPPED_ATTR", "clear_skipped", "mark_skipped", "was_skipped"]

SKIPPED_ATTR = "bt_skipped"


def mark_skipped(node: py_trees.behaviour.Behaviour) -> Status:
    """Note that `node` is skipped at this tick; the status for its update() to return."""
    setattr(node, SKIPPED_ATTR, True)
    return Status.SUCCESS


def clear_skipped(node: py_trees.behaviour.Behaviour) -> None:
    """A new tick of `node`: whatever it returns now is its own result, not a skip."""
    if getattr(node, SKIPPED_ATTR, False):
        setattr(node, SKIPPED_ATTR, False)


def was_skipped(node: py_trees.behaviour.Behaviour) -> bool:
    """Whether `node`'s last tick ended SKIPPED in BT.CPP's terms."""
    return node.status == Status.SUCCESS and bool(getattr(node, SKIPPED_ATTR, False))
