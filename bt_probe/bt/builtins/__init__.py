"""BehaviorTree.CPP v4's built-in nodes as py_trees behaviours, with BT.CPP's semantics.

`builtin_types()` gives one `NodeType` per built-in (XML name, kind, typed ports, number of
children, a one-line description and a factory), for the XML loader's registry.
`validate_children(node_type_name, ports, n_children)` is the load-time check the loader calls
once it knows a node's literal ports and how many children it has (each type's own check is
also on the NodeType as `check`).

Controls (min 1 child, any number): Sequence, ReactiveSequence, SequenceWithMemory, Fallback,
ReactiveFallback, AsyncSequence, AsyncFallback, Parallel, ParallelAll; IfThenElse and
WhileDoElse take 2 or 3; TryCatch at least 2; SwitchN (Switch2 ... Switch6) exactly N + 1.
Decorators (exactly one child): Inverter, ForceSuccess, ForceFailure, RetryUntilSuccessful,
Repeat, Timeout, Delay, RunOnce, KeepRunningUntilFailure, LoopInt, LoopDouble, LoopString,
LoopBool, SkipUnlessUpdated, WaitValueUpdate. Leaves: AlwaysSuccess, AlwaysFailure,
SetBlackboard, UnsetBlackboard, Sleep, WasEntryUpdated. Scripting (BT.CPP's script
language, `bt_probe.bt.builtins.scripting`): Script, ScriptCondition and the decorator
Precondition. Timeout, Delay and Sleep run on the backend's clock (`setup(clock=...)` or
`setup(robot=...)`, see `bt_probe.bt.builtins.clock`). WasEntryUpdated, SkipUnlessUpdated and
WaitValueUpdate see blackboard writes through the write stamps of
`bt_probe.bt.builtins.write_stamps`.

That is every node BT.CPP 4.10's BehaviorTreeFactory registers (listed in
tests/data/btcpp_4_10_builtins.json) but SubTree, which the loader expands itself.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import py_trees

from bt_probe.bt.builtins.async_controls import AsyncFallback, AsyncSequence
from bt_probe.bt.builtins.clock import ClockError, clock_from_setup
from bt_probe.bt.builtins.controls import (
    Fallback,
    IfThenElse,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Sequence,
    SequenceWithMemory,
    WhileDoElse,
    parallel_count_error,
)
from bt_probe.bt.builtins.decorators import (
    RUN_ONCE_SKIPPED,
    Delay,
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    Repeat,
    RetryUntilSuccessful,
    RunOnce,
    Timeout,
)
from bt_probe.bt.builtins.entry_updates import (
    SkipUnlessUpdated,
    WaitValueUpdate,
    WasEntryUpdated,
)
from bt_probe.bt.builtins.leaves import (
    AlwaysFailure,
    AlwaysSuccess,
    SetBlackboard,
    Sleep,
    UnsetBlackboard,
)
from bt_probe.bt.builtins.loops import LoopBool, LoopDouble, LoopInt, LoopString
from bt_probe.bt.builtins.parallel_all import ParallelAll, max_failures_error
from bt_probe.bt.builtins.scripting import Precondition, Script, ScriptCondition
from bt_probe.bt.builtins.switch import Switch2, Switch3, Switch4, Switch5, Switch6
from bt_probe.bt.builtins.try_catch import TryCatch
from bt_probe.bt.ports import Kind
from bt_probe.bt.registry import NodeType

__all__ = [
    "RUN_ONCE_SKIPPED",
    "AlwaysFailure",
    "AlwaysSuccess",
    "AsyncFallback",
    "AsyncSequence",
    "BuiltinNodeType",
    "ClockError",
    "Delay",
    "Fallback",
    "ForceFailure",
    "ForceSuccess",
    "IfThenElse",
    "Inverter",
    "KeepRunningUntilFailure",
    "LoopBool",
    "LoopDouble",
    "LoopInt",
    "LoopString",
    "Parallel",
    "ParallelAll",
    "ReactiveFallback",
    "ReactiveSequence",
    "Repeat",
    "RetryUntilSuccessful",
    "RunOnce",
    "Sequence",
    "SequenceWithMemory",
    "SetBlackboard",
    "SkipUnlessUpdated",
    "Sleep",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "Timeout",
    "TryCatch",
    "UnsetBlackboard",
    "WaitValueUpdate",
    "WasEntryUpdated",
    "WhileDoElse",
    "builtin_types",
    "clock_from_setup",
    "validate_children",
]

#: (literal ports, number of children) -> why that is wrong, or None.
Check = Callable[[Mapping[str, Any], int], str | None]


@dataclass(frozen=True)
class BuiltinNodeType(NodeType):
    """A NodeType with an extra load-time `check(ports, n_children) -> str | None`.

    `check` gets the node's parsed ports (literals of the port's type, or "{key}" strings,
    which it leaves alone) and its number of children, and returns a one-line reason the
    combination can never work (e.g. a Parallel success_count above the number of children).
    """

    check: Check | None = None


def _check_parallel(ports: Mapping[str, Any], n_children: int) -> str | None:
    for name, default in (("success_count", -1), ("failure_count", 1)):
        error = parallel_count_error(name, ports.get(name, default), n_children)
        if error:
            return error
    return None


def _first_doc_line(cls: type) -> str:
    doc = (cls.__doc__ or "").strip().splitlines()
    return doc[0].strip() if doc else ""


def _description(cls: type) -> str:
    """The docstring's first sentence, joined onto one line."""
    doc = (cls.__doc__ or "").strip()
    paragraph = doc.split("\n\n", 1)[0]
    return " ".join(line.strip() for line in paragraph.splitlines()) or _first_doc_line(cls)


def _control(
    cls: type, min_children: int = 1, max_children: int | None = None, **kw: Any
) -> BuiltinNodeType:
    def factory(
        name: str, ports: Mapping[str, Any], children: list[py_trees.behaviour.Behaviour]
    ) -> py_trees.behaviour.Behaviour:
        return cls(name or cls.__name__, children=list(children), **dict(ports))

    return _node_type(cls, "Control", factory, min_children, max_children, **kw)


def _decorator(cls: type, **kw: Any) -> BuiltinNodeType:
    def factory(
        name: str, ports: Mapping[str, Any], children: list[py_trees.behaviour.Behaviour]
    ) -> py_trees.behaviour.Behaviour:
        if len(children) != 1:
            raise ValueError(f"{cls.__name__} takes exactly 1 child, got {len(children)}")
        return cls(name or cls.__name__, children[0], **dict(ports))

    return _node_type(cls, "Decorator", factory, 1, 1, **kw)


def _leaf(cls: type, kind: Kind = "Action", **kw: Any) -> BuiltinNodeType:
    def factory(
        name: str, ports: Mapping[str, Any], children: list[py_trees.behaviour.Behaviour]
    ) -> py_trees.behaviour.Behaviour:
        if children:
            raise ValueError(f"{cls.__name__} takes no children, got {len(children)}")
        return cls(name or cls.__name__, **dict(ports))

    return _node_type(cls, kind, factory, 0, 0, **kw)


def _node_type(
    cls: type,
    kind: Kind,
    factory: Callable[..., py_trees.behaviour.Behaviour],
    min_children: int,
    max_children: int | None,
    check: Check | None = None,
) -> BuiltinNodeType:
    return BuiltinNodeType(
        name=cls.__name__,
        kind=kind,
        factory=factory,
        ports=tuple(getattr(cls, "PORTS", ())),
        min_children=min_children,
        max_children=max_children,
        description=_description(cls),
        origin="builtin",
        check=check,
    )


def builtin_types() -> list[NodeType]:
    """One NodeType (a BuiltinNodeType) per BehaviorTree.CPP v4 built-in, for the registry."""
    return [
        _control(Sequence),
        _control(ReactiveSequence),
        _control(SequenceWithMemory),
        _control(Fallback),
        _control(ReactiveFallback),
        _control(Parallel, check=_check_parallel),
        _control(AsyncSequence),
        _control(AsyncFallback),
        _control(ParallelAll, check=max_failures_error),
        _control(IfThenElse, 2, 3),
        _control(WhileDoElse, 2, 3),
        _control(TryCatch, 2),
        _control(Switch2, 3, 3),
        _control(Switch3, 4, 4),
        _control(Switch4, 5, 5),
        _control(Switch5, 6, 6),
        _control(Switch6, 7, 7),
        _decorator(Inverter),
        _decorator(ForceSuccess),
        _decorator(ForceFailure),
        _decorator(RetryUntilSuccessful),
        _decorator(Repeat),
        _decorator(Timeout),
        _decorator(Delay),
        _decorator(RunOnce),
        _decorator(KeepRunningUntilFailure),
        _decorator(LoopInt),
        _decorator(LoopDouble),
        _decorator(LoopString),
        _decorator(LoopBool),
        _decorator(SkipUnlessUpdated),
        _decorator(WaitValueUpdate),
        _leaf(AlwaysSuccess),
        _leaf(AlwaysFailure),
        _leaf(SetBlackboard),
        _leaf(UnsetBlackboard),
        _leaf(Sleep),
        _leaf(Script),
        _leaf(ScriptCondition, "Condition"),
        _decorator(Precondition),
        _leaf(WasEntryUpdated),
    ]


@functools.cache
def _builtin_by_name() -> dict[str, NodeType]:
    return {t.name: t for t in builtin_types()}


def validate_children(node_type_name: str, ports: Mapping[str, Any], n_children: int) -> str | None:
    """Why a built-in node with these literal ports and `n_children` children can never work,
    or None (also None for a name that is not a built-in).

    Checks the number of children against the type's min/max, then the type's own `check`
    (Parallel: a success_count or failure_count larger than the number of children, as
    BT.CPP's "Number of children is less than threshold"). `ports` holds the parsed values;
    "{key}" references are skipped here and checked when the node starts. The message has no
    location: the caller adds file:line and the element.
    """
    node_type = _builtin_by_name().get(node_type_name)
    if node_type is None:
        return None
    if n_children < node_type.min_children or (
        node_type.max_children is not None and n_children > node_type.max_children
    ):
        if node_type.max_children is None:
            want = f"at least {node_type.min_children}"
        elif node_type.min_children == node_type.max_children:
            want = f"exactly {node_type.min_children}"
        else:
            want = f"{node_type.min_children} to {node_type.max_children}"
        plural = "" if want.endswith(" 1") else "ren"
        return f"{node_type_name} takes {want} child{plural}, got {n_children}"
    check = getattr(node_type, "check", None)
    return check(ports, n_children) if check else None
