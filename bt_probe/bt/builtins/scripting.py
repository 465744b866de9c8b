"""BehaviorTree.CPP v4's scripting nodes: Script, ScriptCondition and the Precondition decorator.

Checked against BT.CPP 4.10 (include/behaviortree_cpp/actions/script_node.h,
script_condition.h, decorators/script_precondition.h). The language is
`bt_probe.bt.script`; a literal script is parsed when the node is built (the loader reports
its errors as file:line: column), a `{key}` one when it is first read, and again whenever
the text on the blackboard changes. The loader binds each node (`bind_scripts`) to the
blackboard with its SubTree key scoping and to the registry's enums; built by hand, a node
reads and writes keys by their own names.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_probe.bt.builtins.controls import PortReader
from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.conditions import as_bool
from bt_probe.bt.ports import Port, PortedBehaviour
from bt_probe.bt.script import Script as ParsedScript
from bt_probe.bt.script import ScriptError, Value, parse_script
from bt_probe.bt.script_env import BlackboardEnvironment
from bt_probe.errors import RunError

__all__ = ["Precondition", "Script", "ScriptCondition", "ScriptText"]

#: Statuses Precondition's `else` may name.
ELSE_STATUSES = ("FAILURE", "SUCCESS", "RUNNING", "SKIPPED")


class ScriptText:
    """One script port of a node: parsed once per text, run on the node's blackboard."""

    def __init__(self, owner: str) -> None:
        self.owner = owner
        self.text: str | None = None
        self.parsed: ParsedScript | None = None
        self.env = BlackboardEnvironment()
        self.enums: Mapping[str, int] = {}

    def prepare(self, text: Any) -> None:
        """Parse a literal script now (a `{key}` one waits for its first run)."""
        if isinstance(text, str):
            self.parsed, self.text = parse_script(text, self.enums), text

    def bind(self, env: BlackboardEnvironment, enums: Mapping[str, int]) -> None:
        """Run on `env`, reading `enums`; a literal script is parsed again with them."""
        self.env, self.enums = env, enums
        if self.text is not None:
            self.prepare(self.text)

    def run(self, text: str) -> Value:
        """Run `text` (parsing it first if it is new); errors name the node."""
        try:
            if text != self.text or self.parsed is None:
                self.parsed, self.text = parse_script(text, self.enums), text
            return self.parsed.evaluate(self.env)
        except ScriptError as e:
            raise RunError(f"{self.owner}: {e}") from None


class Script(PortedBehaviour):
    """Runs the script in `code` and returns SUCCESS (a script error stops the tree)."""

    PORTS = (Port("code", description="the script to run, e.g. count := count + 1"),)

    def __init__(self, name: str = "Script", **ports: Any) -> None:
        super().__init__(name=name, **ports)
        self.script = ScriptText(f"Script '{self.name}'")
        self.script.prepare(self.ports.bindings["code"].literal)

    def bind_scripts(self, env: BlackboardEnvironment, enums: Mapping[str, int]) -> None:
        """Run this node's script on `env` with `enums` (the loader's scoping and registry)."""
        self.script.bind(env, enums)

    def update(self) -> Status:
        self.script.run(str(self.port("code")))
        return Status.SUCCESS


class ScriptCondition(Script):
    """SUCCESS if the script in `code` is true, else FAILURE."""

    KIND = "Condition"
    PORTS = (Port("code", description="the script to evaluate; it must give true or false"),)

    def __init__(self, name: str = "ScriptCondition", **ports: Any) -> None:
        super().__init__(name=name, **ports)
        self.script.owner = f"ScriptCondition '{self.name}'"

    def update(self) -> Status:
        value = self.script.run(str(self.port("code")))
        return Status.SUCCESS if as_bool(value, self.script.owner) else Status.FAILURE


class Precondition(PortReader, py_trees.decorators.Decorator):
    """Ticks the child only if the script in `if` is true, checked when the child is not
    running; otherwise returns `else` (default FAILURE).

    BT.CPP `Precondition` (script_precondition.h): once the condition has let the child run,
    it is not checked again until the child finishes (SUCCESS or FAILURE: a skipped child has
    not finished). As in BT.CPP, a halt does not forget that the child was let run.
    """

    PORTS = (
        Port("if", description="the condition script"),
        Port(
            "else",
            default="FAILURE",
            choices=ELSE_STATUSES,
            description="the status to return when the condition is false",
        ),
    )

    def __init__(self, name: str, child: Behaviour, **ports: Any) -> None:
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)
        self.bind(ports)
        self.script = ScriptText(f"Precondition '{self.name}'")
        self.script.prepare(self.ports.bindings["if"].literal)
        self.children_running = False

    def bind_scripts(self, env: BlackboardEnvironment, enums: Mapping[str, int]) -> None:
        """Run this node's script on `env` with `enums` (the loader's scoping and registry)."""
        self.script.bind(env, enums)

    def update(self) -> Status:  # unused: tick() is overridden
        return self.status

    def tick(self) -> Iterator[Behaviour]:
        clear_skipped(self)
        if self.status != Status.RUNNING:
            self.initialise()
        otherwise = str(self.read_port("else"))
        if not self.children_running:
            value = self.script.run(str(self.read_port("if")))
            self.children_running = as_bool(value, self.script.owner)
        if not self.children_running:
            if otherwise == "SKIPPED":
                self.stop(mark_skipped(self))
            elif otherwise == "RUNNING":
                self.status = Status.RUNNING
            else:
                self.stop(Status[otherwise])
            yield self
            return
        yield from self.decorated.tick()
        child = self.decorated
        if child.status == Status.RUNNING:
            self.status = Status.RUNNING
        elif was_skipped(child):  # BT.CPP: not finished, so the child is still let run
            self.stop(mark_skipped(self))
        else:
            self.children_running = False
            self.stop(Status.SUCCESS if child.status == Status.SUCCESS else Status.FAILURE)
            child.stop(Status.INVALID)  # BT.CPP resets the finished child
        yield self
