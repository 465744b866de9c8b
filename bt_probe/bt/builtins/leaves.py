"""BehaviorTree.CPP v4's built-in leaves: AlwaysSuccess, AlwaysFailure, SetBlackboard,
UnsetBlackboard, Sleep.

Checked against BT.CPP v4 (include/behaviortree_cpp/actions/always_success_node.h,
always_failure_node.h, set_blackboard_node.h, unset_blackboard_node.h, sleep_node.h and
src/actions/sleep_node.cpp).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from py_trees.common import Access, Status

from bt_probe.bt.builtins.clock import Clock, clock_from_setup, require_clock
from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.ports import (
    Port,
    PortedBehaviour,
    PortError,
    blackboard_reference,
    check_entry_write,
)

__all__ = ["AlwaysFailure", "AlwaysSuccess", "SetBlackboard", "Sleep", "UnsetBlackboard"]


class AlwaysSuccess(PortedBehaviour):
    """Returns SUCCESS at once."""

    def update(self) -> Status:
        return Status.SUCCESS


class AlwaysFailure(PortedBehaviour):
    """Returns FAILURE at once."""

    def update(self) -> Status:
        return Status.FAILURE


def _bare_key(value: Any) -> Any:
    """`{key}` -> `key`; anything else unchanged."""
    key = blackboard_reference(value) if isinstance(value, str) else None
    return key if key is not None else value


class SetBlackboard(PortedBehaviour):
    """Writes `value` (a literal, or a copy of another entry given as {key}) to the entry
    named by `output_key`, and succeeds.

    BT.CPP `SetBlackboard` (set_blackboard_node.h):

    - `output_key` is the bare name of the entry to write: `output_key="the_answer"`. BT.CPP
      reads it with getInput, so `output_key="{k}"` there would mean "the entry whose *name*
      is stored in k"; nobody writes that on purpose, so here `{k}` is accepted as the entry
      `k` itself (a leniency, not BT.CPP's behaviour).
    - A literal `value` is stored as the string it is in the XML ("42" stays "42"), except
      that if the entry already holds an int, float or bool the string is converted to that
      type (BT.CPP converts to the existing entry's type too); a string that does not convert
      raises PortError.
    - `value="{src}"` copies src's value with its type; a missing src raises PortError
      (BT.CPP throws "Can't find the port referred by [value]").
    - Either way the entry keeps the type it has (`bt_probe.bt.ports.check_entry_write`, as
      BT.CPP's Blackboard::set): a value of another type that does not convert exactly
      raises PortError.
    """

    PORTS = (
        Port("value", description="value to write into output_key (a literal or {key})"),
        Port(
            "output_key",
            description="name of the blackboard entry to write (bare name, e.g. the_answer)",
        ),
    )

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        if "output_key" in ports:
            ports = {**ports, "output_key": _bare_key(ports["output_key"])}
        super().__init__(name, **ports)
        self.output_key: str = self.ports.bindings["output_key"].literal
        if not self.output_key:
            raise PortError(f"SetBlackboard '{self.name}': output_key is empty")
        self.blackboard.register_key(key=self.output_key, access=Access.WRITE)
        #: The tree's declared entries (key -> the loader's entry record, with its `type`).
        self.declared: Mapping[str, Any] = {}

    def update(self) -> Status:
        binding = self.ports.bindings["value"]
        if binding.key is not None:
            try:
                value = self.blackboard.get(binding.key)
            except KeyError:
                raise PortError(
                    f"SetBlackboard '{self.name}': value refers to {{{binding.key}}}, "
                    f"which is not on the blackboard"
                ) from None
        else:
            value = binding.literal
            value = self._as_existing_type(value)
        if isinstance(value, str):
            value = self._as_declared_type(value)
        try:  # BT.CPP's Blackboard::set: an entry keeps the type it has
            value = check_entry_write(self.output_key, value)
        except PortError as e:
            raise PortError(f"SetBlackboard '{self.name}': {e}") from None
        self.blackboard.set(self.output_key, value, overwrite=True)
        self.feedback_message = f"{self.output_key} = {value!r}"
        return Status.SUCCESS

    def bind_declared_entries(self, entries: Mapping[str, Any]) -> None:
        """The loader's hook: keep its live table of the entries the tree's ports declare
        (key -> a record with the entry's `type`). BT.CPP creates those entries, typed, when
        it builds the tree, so SetBlackboard parses a string for such an entry's type even
        before anything has written it."""
        self.declared = entries

    def _as_declared_type(self, value: str) -> Any:
        """A string for an entry not written yet that a port of the tree declared with a
        bool, int or double type: parsed to that type (BT.CPP's `dst_entry->info.parseString`),
        or PortError."""
        try:
            self.blackboard.get(self.output_key)
        except KeyError:
            pass
        else:
            return value  # an entry that holds a value: `_as_existing_type` and the type lock
        entry = self.declared.get(self.output_key)
        kind = getattr(entry, "type", None)
        if kind not in (bool, int, float):
            return value
        return self._parse_as(value, kind, f"a port declares '{self.output_key}' with")

    def _as_existing_type(self, value: Any) -> Any:
        try:
            existing = self.blackboard.get(self.output_key)
        except KeyError:
            return value
        kind = type(existing)
        if isinstance(value, str) and kind in (bool, int, float):
            return self._parse_as(value, kind, f"already in '{self.output_key}'")
        return value

    def _parse_as(self, text: str, kind: type, whose: str) -> Any:
        """`text` parsed to `kind`; PortError naming the node and `whose` type it is."""
        try:
            return Port(self.output_key, type=kind).parse_literal(text)
        except PortError as e:
            raise PortError(
                f"SetBlackboard '{self.name}': cannot convert {text!r} to the "
                f"{kind.__name__} {whose} ({e})"
            ) from None


class UnsetBlackboard(PortedBehaviour):
    """Removes the entry named `key` from the blackboard (if there) and succeeds.

    BT.CPP `UnsetBlackboard` (unset_blackboard_node.h): `key` is the bare entry name; as for
    SetBlackboard.output_key, `{k}` is accepted as the entry `k`.
    """

    PORTS = (Port("key", description="name of the blackboard entry to remove"),)

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        if "key" in ports:
            ports = {**ports, "key": _bare_key(ports["key"])}
        super().__init__(name, **ports)
        self.key: str = self.ports.bindings["key"].literal
        self.blackboard.register_key(key=self.key, access=Access.WRITE)

    def update(self) -> Status:
        self.blackboard.unset(self.key)
        return Status.SUCCESS


class Sleep(PortReader, PortedBehaviour):
    """RUNNING until `msec` ms of backend time have passed since it started, then SUCCESS.

    BT.CPP `Sleep` (sleep_node.h / sleep_node.cpp): msec=0 succeeds on the first tick; else
    the first tick is RUNNING and a later tick succeeds once the time is up; a halt cancels
    it and the next start waits the whole time again. Difference: the time is the backend's
    clock (setup(clock=...) or setup(robot=...)), read at each tick, not a wall-time timer.
    """

    PORTS = (Port("msec", type=int, minimum=0, description="how long to sleep, in ms"),)

    def __init__(self, name: str | None = None, **ports: Any) -> None:
        super().__init__(name, **ports)
        self.clock: Clock | None = None
        self.msec = 0
        self.started = 0.0

    def _who(self) -> str:
        return f"Sleep '{self.name}'"

    def setup(self, **kwargs: Any) -> None:
        self.clock = clock_from_setup(kwargs, self._who())

    def initialise(self) -> None:
        self.started = require_clock(self.clock, self._who())()
        self.msec = self.read_port("msec")

    def update(self) -> Status:
        if self.msec <= 0:
            return Status.SUCCESS
        elapsed = (require_clock(self.clock, self._who())() - self.started) * 1000.0
        if elapsed + 1e-6 >= self.msec:
            self.feedback_message = ""
            return Status.SUCCESS
        self.feedback_message = f"sleeping {elapsed:.0f}/{self.msec} ms"
        return Status.RUNNING
