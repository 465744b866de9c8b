"""Every blackboard key the walk shares, its type, and who writes it, in one place.

Behaviours register these with READ or WRITE access through their py_trees Blackboard client
(see `bt_probe.bt.ports.PortedBehaviour.READS/WRITES`); the runner seeds them before the first
tick. Port keys (such as the swing leg) are named by the tree, not here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import py_trees


@dataclass(frozen=True)
class Key:
    """A shared blackboard key: absolute name, value type, writers and meaning."""

    name: str
    type: str
    writers: str
    description: str


FOOTHOLDS = "/footholds"
PROBES = "/probes"
OUTCOME = "/outcome"
GOAL_X = "/goal_x"
GAIT_STEP = "/gait_step"
PROBE_LEGS = "/probe_legs"
STEPS = "/steps"

SCHEMA: tuple[Key, ...] = (
    Key(
        FOOTHOLDS,
        "FootholdLedger",
        "runner (seed); ProbeStep, NonProbeStep",
        "every foothold: position, state, force limit (N); which leg stands where",
    ),
    Key(
        PROBES,
        "list[dict]",
        "ProbeStep",
        "one record per probe: leg, target, features, decision, force limit",
    ),
    Key(OUTCOME, "str | None", "StopOnSecondCollapse", "'stopped' once the walk stops itself"),
    Key(GOAL_X, "float", "runner", "distance along the heading the body must reach (m)"),
    Key(GAIT_STEP, "int", "NextSwingLeg", "how many legs the gait sequence has moved"),
    Key(PROBE_LEGS, "tuple[str, ...]", "runner", "legs that probe before they step"),
    Key(STEPS, "int", "ProbeStep, NonProbeStep", "completed leg steps"),
)


def seed(values: dict[str, Any]) -> None:
    """Write the runner's initial values of the shared keys (every key must be given)."""
    missing = {k.name for k in SCHEMA} - set(values)
    if missing:
        raise KeyError(f"blackboard keys not seeded: {sorted(missing)}")
    client = py_trees.blackboard.Client(name="runner")
    for key in SCHEMA:
        client.register_key(key=key.name, access=py_trees.common.Access.WRITE)
        client.set(key.name, values[key.name], overwrite=True)


def clear() -> None:
    """Forget every key and client: each run starts from an empty blackboard."""
    py_trees.blackboard.Blackboard.clear()
