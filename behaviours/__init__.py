"""py_trees behaviours of the probe-before-step walk, one per module."""

from bt_probe.bt.registry import NodeType, from_behaviour_class

from .collapse_fallback import CollapseFallback
from .goal_reached import GoalReached
from .is_probe_leg import IsProbeLeg
from .next_swing_leg import NextSwingLeg
from .non_probe_step import NonProbeStep
from .probe_step import ProbeStep
from .stop_on_second_collapse import StopOnSecondCollapse

BEHAVIOURS = (
    NextSwingLeg,
    IsProbeLeg,
    ProbeStep,
    CollapseFallback,
    StopOnSecondCollapse,
    NonProbeStep,
    GoalReached,
)


def node_types() -> list[NodeType]:
    """The walk's behaviours as node types (the `bt_probe.behaviours` entry point)."""
    return [from_behaviour_class(cls, cls.KIND, "bt_probe") for cls in BEHAVIOURS]


__all__ = [
    "BEHAVIOURS",
    "CollapseFallback",
    "GoalReached",
    "IsProbeLeg",
    "NextSwingLeg",
    "NonProbeStep",
    "ProbeStep",
    "StopOnSecondCollapse",
    "node_types",
]
