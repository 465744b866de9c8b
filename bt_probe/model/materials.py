"""Terrain materials: how stiff, damped, strong and slippery a surface is to a probe foot.

The shipped table lives in `bt_probe/data/materials.toml`, one `[material.NAME]` table per
material; the file documents every key and why each value is what it is. Testbeds name these
materials for their surface and their regions; backends read the numbers (the kinematic one
pushes a foot into a spring of `stiffness` until `strength`, PyBullet sets per-tile contact
stiffness and damping and latches a tile away when its load passes `strength`).

Example:
    >>> from bt_probe.model.materials import load_materials
    >>> foam = load_materials()["styrofoam"]
    >>> foam.collapsible, foam.strength
    (True, 25.0)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from bt_probe.files.toml_check import Table, load_toml

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


@dataclass(frozen=True)
class Material:
    """One terrain material, in SI units.

    Attributes:
        name: the key it has in the materials table (`styrofoam`).
        stiffness: contact stiffness a probe foot sees, N/m (> 0).
        damping: contact damping, N·s/m (>= 0).
        strength: vertical load on one foot at which it collapses, N (> 0); `math.inf` for a
            material that does not collapse.
        collapsible: whether it can collapse at all (`strength` is finite exactly then).
        friction: Coulomb friction coefficient against the robot's rubber foot (>= 0).
        description: one line saying what it stands for.
    """

    name: str
    stiffness: float
    damping: float
    strength: float
    collapsible: bool
    friction: float
    description: str


def default_materials_path() -> Path:
    """The shipped materials table inside the installed package."""
    return Path(str(resources.files("bt_probe") / "data" / "materials.toml"))


def load_materials(path: str | Path | None = None) -> dict[str, Material]:
    """Load a materials table (the shipped one when `path` is None), keyed by name.

    Raises:
        ConfigError: naming the file and dotted key, for a missing file, bad TOML, a missing
            or unknown key, a wrong type, or an impossible value (non-positive stiffness or
            strength, a strength on a non-collapsible material, none on a collapsible one).
    """
    root = load_toml(default_materials_path() if path is None else path)
    table = root.table("material")
    root.reject_unknown()
    if not table.data:
        raise table.error(None, "no materials defined")
    out: dict[str, Material] = {}
    for name in table.data:
        if not _NAME.match(name):
            raise table.error(name, "a material name is a letter then letters, digits, _ or -")
        out[name] = _material(name, table.table(name))
    return out


def _material(name: str, t: Table) -> Material:
    stiffness = t.number("stiffness", positive=True)
    damping = t.number("damping", min=0.0)
    collapsible = t.boolean("collapsible")
    if collapsible:
        strength = t.number("strength", positive=True)
    else:
        if t.has("strength"):
            raise t.error(
                "strength",
                "only a collapsible material has a strength (set collapsible = true, or omit it)",
            )
        strength = math.inf
    friction = t.number("friction", min=0.0)
    description = t.string("description")
    t.reject_unknown()
    return Material(
        name=name,
        stiffness=stiffness,
        damping=damping,
        strength=strength,
        collapsible=collapsible,
        friction=friction,
        description=description,
    )
