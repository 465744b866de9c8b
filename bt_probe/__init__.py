"""bt_probe: probe-before-step walking for legged robots on terrain that may collapse.

What a user scripts with is here; everything else lives in its room (`bt_probe.model`,
`walk`, `robot`, `bt`, `collapse`, `run`, `cli`, `dxl`) and may change between releases::

    import bt_probe

    walk = bt_probe.run_walk("probe_walk", testbed="double-collapse", seed=3)
    print(walk.outcome, walk.result.collapses_detected)

Names are imported on first use, so `import bt_probe` itself loads no numerical code.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: The one place the version is written: pyproject.toml reads it (`[tool.setuptools.dynamic]`),
#: `bt-probe --version` prints it. CHANGELOG.md says what each version brought.
__version__ = "0.2.0"

#: Public name -> the module that defines it.
_PUBLIC = {
    # trees
    "load_tree": "bt_probe.bt.loader",
    "validate": "bt_probe.bt.loader",
    "LoadedTree": "bt_probe.bt.loader",
    "TreeError": "bt_probe.bt.xml_reader",
    # behaviours and their ports; the node registry
    "Port": "bt_probe.bt.ports",
    "PortedBehaviour": "bt_probe.bt.ports",
    "WalkBehaviour": "bt_probe.behaviours.base",
    "NodeType": "bt_probe.bt.registry",
    "Registry": "bt_probe.bt.registry",
    "default_registry": "bt_probe.bt.plugins",
    # the robot, its world, its backends
    "Robot": "bt_probe.robot.facade",
    "RobotDescription": "bt_probe.model.robot_description",
    "load_robot": "bt_probe.model.robot_description",
    "Testbed": "bt_probe.model.testbed",
    "load_testbed": "bt_probe.model.testbed",
    "Backend": "bt_probe.robot.backend",
    "BackendOption": "bt_probe.robot.backend",
    "Capability": "bt_probe.robot.backend",
    # running a walk and what it records
    "run_walk": "bt_probe.run.runner",
    "WalkRun": "bt_probe.run.runner",
    "RunSpec": "bt_probe.run.runner",
    "RunResult": "bt_probe.run.result",
    "ProbeRecord": "bt_probe.walk.records",
    "FootholdRecord": "bt_probe.walk.records",
    # errors
    "BtProbeError": "bt_probe.errors",
}

__all__ = [
    "Backend",
    "BackendOption",
    "BtProbeError",
    "Capability",
    "FootholdRecord",
    "LoadedTree",
    "NodeType",
    "Port",
    "PortedBehaviour",
    "ProbeRecord",
    "Registry",
    "Robot",
    "RobotDescription",
    "RunResult",
    "RunSpec",
    "Testbed",
    "TreeError",
    "WalkBehaviour",
    "WalkRun",
    "__version__",
    "default_registry",
    "load_robot",
    "load_testbed",
    "load_tree",
    "run_walk",
    "validate",
]


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'bt_probe' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})


if TYPE_CHECKING:
    from bt_probe.behaviours.base import WalkBehaviour
    from bt_probe.bt.loader import LoadedTree, load_tree, validate
    from bt_probe.bt.plugins import default_registry
    from bt_probe.bt.ports import Port, PortedBehaviour
    from bt_probe.bt.registry import NodeType, Registry
    from bt_probe.bt.xml_reader import TreeError
    from bt_probe.errors import BtProbeError
    from bt_probe.model.robot_description import RobotDescription, load_robot
    from bt_probe.model.testbed import Testbed, load_testbed
    from bt_probe.robot.backend import Backend, BackendOption, Capability
    from bt_probe.robot.facade import Robot
    from bt_probe.run.result import RunResult
    from bt_probe.run.runner import RunSpec, WalkRun, run_walk
    from bt_probe.walk.records import FootholdRecord, ProbeRecord
