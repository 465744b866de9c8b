"""Node statuses tick by tick, as BT.CPP (and Groot2) would show them, from what py_trees keeps.

A run records, per tick, every node's py_trees status (ticks.json `statuses`: S, F, R, or -
for INVALID) and which nodes were ticked (`ticked`: x or .). py_trees and BT.CPP differ in
what a node shows between its results:

- BT.CPP keeps a child's last result until its parent's activation ends, then resets every
  descendant to IDLE. bt_probe's memory controls (Fallback, Sequence) reset a finished child
  to INVALID as soon as they move on, so "probe primary" showed as not ticked while its
  Fallback was still running the alternative because it had failed.
- py_trees leaves the children of a finished node as they were until the node is ticked
  again; BT.CPP shows them IDLE at once.
- A skipped node (a `_skipIf` that held, ...) returns py_trees' SUCCESS, marked skipped;
  BT.CPP leaves its status as it was (IDLE), so the record writes it as IDLE.

`displayed` gives BT.CPP's view per tick: a ticked node shows what it returned; a node not
ticked keeps what it showed, unless it was halted (RUNNING, then INVALID) or its parent's
activation ended on the tick before. Nodes whose parent finishes on a tick still show their
results on that tick (the drawing of a tick shows how the activation ended), and are IDLE from
the next one. `transitions` gives the same as BT.CPP's status-change events, with the resets
at the tick they happen (for .btlog files).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import SKIPPED_ATTR

#: The letters ticks.json uses.
IDLE, RUNNING, SUCCESS, FAILURE = "-", "R", "S", "F"
_LETTER = {Status.SUCCESS: SUCCESS, Status.FAILURE: FAILURE, Status.RUNNING: RUNNING}


def status_letters(nodes: Sequence[Behaviour]) -> str:
    """This tick's `statuses` string for `nodes`. A node skipped on this tick (SUCCESS with
    `bt_skipped`, see bt_probe.bt.builtins.skipping) is IDLE, as BT.CPP leaves a skipped node."""
    return "".join(
        [
            IDLE if s is Status.SUCCESS and n.__dict__.get(SKIPPED_ATTR) else _LETTER.get(s, IDLE)
            for n in nodes
            for s in (n.status,)
        ]
    )


class TickedVisitor(py_trees.visitors.VisitorBase):
    """Collects the behaviours ticked during one `tree.tick()` (py_trees calls `run` on every
    behaviour its tick yields)."""

    def __init__(self) -> None:
        super().__init__(full=False)
        self.ticked: set[int] = set()

    def initialise(self) -> None:
        self.ticked.clear()

    def run(self, behaviour: Behaviour) -> None:
        self.ticked.add(id(behaviour))

    def row(self, nodes: Sequence[Behaviour]) -> str:
        """This tick's `ticked` string for `nodes` (x: ticked)."""
        ticked = self.ticked
        return "".join(["x" if id(n) in ticked else "." for n in nodes])


def parents(order: Sequence[Behaviour]) -> list[int]:
    """For each node of `order` (ticks.json's, py_trees' iterate: children before their
    parent), the index of its parent in `order` (-1 for the root)."""
    index = {id(b): i for i, b in enumerate(order)}
    return [index.get(id(b.parent), -1) if b.parent is not None else -1 for b in order]


def _top_down(parent: Sequence[int]) -> list[int]:
    """Indices with every parent before its children (iterate order reversed)."""
    return list(range(len(parent) - 1, -1, -1))


def _descendants(parent: Sequence[int]) -> list[list[int]]:
    kids: list[list[int]] = [[] for _ in parent]
    for i, p in enumerate(parent):
        if p >= 0:
            kids[p].append(i)
    out: list[list[int]] = [[] for _ in parent]
    for i in range(len(parent)):  # children come before parents: their lists are complete
        for c in kids[i]:
            out[i] += [*out[c], c]
    return out


def _steps(
    statuses: Sequence[str], ticked: Sequence[str], parent: Sequence[int]
) -> Iterator[tuple[list[str], list[int]]]:
    """Per tick: what each node shows after it, and the nodes whose activation ended on it."""
    n = len(parent)
    shown = [IDLE] * n
    finished: list[int] = []
    below = _descendants(parent)
    order = _top_down(parent)
    for own, hit in zip(statuses, ticked, strict=True):
        for f in finished:  # BT.CPP reset them when their parent finished, last tick
            for d in below[f]:
                shown[d] = IDLE
        finished = []
        for i in order:
            if hit[i] == "x":
                if own[i] in (SUCCESS, FAILURE) and below[i]:
                    finished.append(i)
                shown[i] = own[i]
            elif own[i] == IDLE and shown[i] == RUNNING:
                shown[i] = IDLE  # halted
        yield shown, finished


def displayed(statuses: Sequence[str], ticked: Sequence[str], parent: Sequence[int]) -> list[str]:
    """Per tick, one letter per node: what BT.CPP would show at the end of that tick (see the
    module's docstring)."""
    return ["".join(shown) for shown, _ in _steps(statuses, ticked, parent)]


class BtcppStatuses:
    """BT.CPP's status of every node, updated one tick at a time (`step`): what a .btlog
    logs, a trace shows and a Groot2 publisher serves. `controls` marks the nodes with
    children (a BT.CPP control or decorator sets RUNNING when its tick starts)."""

    def __init__(self, parent: Sequence[int], controls: Sequence[bool]) -> None:
        self.logged = [IDLE] * len(parent)
        self._below = _descendants(parent)
        self._controls = list(controls)
        self._kids: list[list[int]] = [[] for _ in parent]
        for i, p in enumerate(parent):  # iterate order lists siblings left to right
            if p >= 0:
                self._kids[p].append(i)
        self._root = parent.index(-1) if -1 in parent else len(parent) - 1

    def step(self, own: str, hit: str) -> list[tuple[int, str]]:
        """One tick's status changes, in the order the tick made them: (node index, letter).

        The tick is replayed depth first, left to right, through the nodes it ticked: a node
        enters RUNNING before its children are ticked and gives its result after them; a
        node that finishes resets its descendants to IDLE just before its own result, as
        BT.CPP's controls do; a child its parent halted (RUNNING, now INVALID, not ticked)
        goes IDLE where the parent passed it."""
        logged, below, kids, controls = self.logged, self._below, self._kids, self._controls
        changes: list[tuple[int, str]] = []

        def log(i: int, letter: str) -> None:
            if logged[i] != letter:
                changes.append((i, letter))
                logged[i] = letter

        def halt(i: int) -> None:
            for d in [*below[i], i]:  # descendants first
                if own[d] == IDLE and logged[d] == RUNNING:
                    log(d, IDLE)

        def visit(i: int) -> None:
            if own[i] == IDLE:  # ticked, yet IDLE: skipped, or halted within the tick
                halt(i)
                return
            if own[i] == RUNNING or (controls[i] and logged[i] == IDLE):
                log(i, RUNNING)
            for c in kids[i]:
                if hit[c] == "x":
                    visit(c)
                else:
                    halt(c)
            if own[i] in (SUCCESS, FAILURE):
                for d in below[i]:
                    log(d, IDLE)
                log(i, own[i])

        if hit[self._root] == "x":
            visit(self._root)
        else:
            halt(self._root)
        return changes


def transitions(
    statuses: Sequence[str], ticked: Sequence[str], parent: Sequence[int], controls: Sequence[bool]
) -> list[list[tuple[int, str]]]:
    """Per tick, the status changes BT.CPP would log (`BtcppStatuses.step`)."""
    tracker = BtcppStatuses(parent, controls)
    return [tracker.step(own, hit) for own, hit in zip(statuses, ticked, strict=True)]
