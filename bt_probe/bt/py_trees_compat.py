"""The py_trees releases bt_probe runs on, and the one place where they differ for it.

bt_probe needs py_trees >= 2.2.1 and < 2.7 (pyproject.toml). 2.2.1 is the oldest release ROS 2
Humble or Jazzy has shipped (Jazzy's first py_trees; Humble's was 2.2.3; both distributions
have moved on since), and 2.6 is the newest. `make test` runs the suite on both ends
(docs/architecture.md, "py_trees versions"). What differs between those releases, as far as
bt_probe goes:

- No release sets `py_trees.__version__`: `version()` asks the installed distribution.
- `py_trees.decorators.PassThrough` (a decorator that returns its child's status) came in
  2.2.3. `PassThrough` here is py_trees' own where it exists and an equivalent before it.
- From 2.4.0, py_trees' Sequence and Selector end every tick that finishes them with
  `self.stop(status)`, which runs their `terminate()`. 2.2 and 2.3 do that only when a
  Sequence succeeds (or has no children) and otherwise just set `status`. bt_probe's controls
  (`bt_probe.bt.builtins.controls`) do not depend on this. Its Sequence and ReactiveSequence
  extend py_trees' Sequence, and their `stop` matters only on SUCCESS (it marks a success
  whose children were all skipped), and every release ends a success with `stop`. Its fallbacks,
  and every other composite and decorator of bt_probe's, tick their children themselves and
  call `stop` on their own.

py_trees 2.1.x (ROS 2 Foxy's) is not supported. Its `Sequence(memory=False)` halts and
re-initialises every child at every tick, RUNNING ones included, so a ReactiveSequence never
lets an asynchronous child finish (BT.CPP's gtest_reactive cases fail on it). bt_probe's tests
also use `py_trees.behaviours.StatusQueue`, 2.2.0's new name for 2.1's StatusSequence.
"""

from __future__ import annotations

import importlib.metadata

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

__all__ = ["PassThrough", "version"]


def version() -> str:
    """The version of the py_trees being imported ("2.6.0"), from its distribution's metadata
    (or from `py_trees.version` where a copy on the path carries no metadata)."""
    try:
        return importlib.metadata.version("py_trees")
    except importlib.metadata.PackageNotFoundError:
        return str(py_trees.version.__version__)


class _PassThrough(py_trees.decorators.Decorator):
    """py_trees 2.2.3's PassThrough, for 2.2.1 and 2.2.2: its child's status, unchanged."""

    def __init__(self, name: str, child: Behaviour) -> None:
        super().__init__(name=name, child=child)

    def update(self) -> Status:
        return self.decorated.status


#: A decorator that reflects its child's status: `PassThrough(name, child)`.
PassThrough: type[py_trees.decorators.Decorator] = getattr(
    py_trees.decorators, "PassThrough", _PassThrough
)
