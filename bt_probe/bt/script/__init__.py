"""BehaviorTree.CPP v4's scripting language (`<Script>`, `<ScriptCondition>`, `_skipIf` and
the other pre- and post-conditions): parsed and evaluated here, never by Python's eval.

    script = parse_script("x := 3; @speed > x * 2", enums={"RED": 0})
    script.evaluate(DictEnvironment({"speed": 7.5}))   # True
"""

from __future__ import annotations

from bt_probe.bt.script.environment import DictEnvironment, Environment
from bt_probe.bt.script.errors import ScriptError
from bt_probe.bt.script.limits import (
    MAX_DEPTH,
    MAX_SCRIPT_CHARS,
    MAX_STRING_CHARS,
    MAX_STRING_WORK,
)
from bt_probe.bt.script.script import Script, parse_script
from bt_probe.bt.script.values import Value

__all__ = [
    "MAX_DEPTH",
    "MAX_SCRIPT_CHARS",
    "MAX_STRING_CHARS",
    "MAX_STRING_WORK",
    "DictEnvironment",
    "Environment",
    "Script",
    "ScriptError",
    "Value",
    "parse_script",
]
