"""BT.CPP's pre- and post-conditions (`_skipIf="..."`, `_onSuccess="..."`) on any py_trees node.

BT.CPP runs them in `TreeNode::executeTick` (src/tree_node.cpp), around the node's own tick:

- `_failureIf`, `_successIf`, `_skipIf`, in that order, only when the node is not RUNNING:
  the first that is true ends the tick with FAILURE, SUCCESS or SKIPPED, and the node's own
  tick does not run.
- `_while`: false when the node is not RUNNING skips it; false while it is RUNNING halts it
  and skips it. It is the only condition checked while the node runs.
- When the tick ends SUCCESS or FAILURE (from the node or from a pre-condition):
  `_onSuccess` or `_onFailure`, then `_post`. A skip runs none of them.
- `_onHalted` when a RUNNING node is halted.

`install_conditions` does this by replacing one node's `tick` and `stop` with wrappers, so
the tree keeps its shape (drawings, .btlog uids and node paths do not change). SKIPPED is
`bt_probe.bt.builtins.skipping`'s convention.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.ports import POST_CONDITIONS, PRE_CONDITIONS
from bt_probe.bt.script import Script, ScriptError, Value
from bt_probe.bt.script_env import BlackboardEnvironment
from bt_probe.errors import RunError

__all__ = [
    "POST_CONDITIONS",
    "PRE_CONDITIONS",
    "BoundScript",
    "as_bool",
    "install_conditions",
]

_FORCED = {"_failureIf": Status.FAILURE, "_successIf": Status.SUCCESS}
#: Stands for BT.CPP's SKIPPED among the statuses the pre-conditions give.
_SKIP = Status.INVALID


def as_bool(value: Value, what: str) -> bool:
    """A script's value as a condition, as BT.CPP's `cast<bool>` takes it."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return value != 0
    text = value.strip().lower()
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise RunError(f"{what}: the script gives {value!r}, which is not true or false")


@dataclass(frozen=True)
class BoundScript:
    """A parsed script with the blackboard it runs on and where it was written."""

    script: Script
    env: BlackboardEnvironment
    where: str  # "file:line: <Tag> attribute", for run-time errors

    def run(self) -> Value:
        try:
            return self.script.evaluate(self.env)
        except ScriptError as e:
            raise RunError(f"{self.where}: {e}") from None

    def holds(self) -> bool:
        return as_bool(self.run(), self.where)


def install_conditions(node: Behaviour, scripts: Mapping[str, BoundScript]) -> None:
    """Make `node` run its pre- and post-condition `scripts` (by attribute name) as BT.CPP
    does. Nothing is installed for an empty mapping."""
    if not scripts:
        return
    pre = [(name, scripts[name]) for name in PRE_CONDITIONS if name in scripts]
    on_done = {
        Status.SUCCESS: [s for n in ("_onSuccess", "_post") if (s := scripts.get(n))],
        Status.FAILURE: [s for n in ("_onFailure", "_post") if (s := scripts.get(n))],
    }
    on_halted = scripts.get("_onHalted")
    own_tick: Callable[[], Iterator[Behaviour]] = node.tick
    own_stop: Callable[[Status], None] = node.stop

    def before() -> Status | None:
        """What the pre-conditions make of this tick: a status, SKIP, or None (tick)."""
        running = node.status == Status.RUNNING
        for name, bound in pre:
            if running:
                if name == "_while" and not bound.holds():
                    node.stop(Status.INVALID)  # halted (its _onHalted runs)
                    return _SKIP
                continue
            if name == "_while":
                if not bound.holds():
                    return _SKIP
            elif bound.holds():
                return _FORCED.get(name, _SKIP)
        return None

    def after(status: Status) -> None:
        if not was_skipped(node):
            for bound in on_done.get(status, ()):
                bound.run()

    def tick() -> Iterator[Behaviour]:
        clear_skipped(node)
        forced = before()
        if forced is None:
            for visited in own_tick():
                if visited is node:
                    after(node.status)
                yield visited
            return
        if forced is _SKIP:
            node.status = mark_skipped(node)
        else:
            node.status = forced
            after(forced)
        yield node

    def stop(new_status: Status = Status.INVALID) -> None:
        halted = new_status == Status.INVALID and node.status == Status.RUNNING
        own_stop(new_status)
        if halted and on_halted is not None:
            on_halted.run()

    node.tick = tick  # type: ignore[method-assign]
    node.stop = stop  # type: ignore[method-assign]
    node.bt_conditions = dict(scripts)  # type: ignore[attr-defined]
