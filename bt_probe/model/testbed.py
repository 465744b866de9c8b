"""Testbeds: a raised platform of panels with rectangular regions of other materials.

A testbed file (DESIGN.md §5) is TOML:

    name = "experiment-a"
    length = 1.5          # m, along x (the direction of travel)
    width = 1.0           # m, along y
    panel_width = 0.09    # m, panels run across the platform; joints every panel_width in x
    height = 0.3          # m, platform top above the pit floor
    surface = "wood"      # optional, the platform's material (default "wood")
    start = { x = 0.42, y = 0.0, yaw = 0.0 }   # robot body start, m and rad
    goal_x = 0.95         # m, the walk has crossed when the body gets here

    [[region]]            # any number of these
    name = "foam-1"       # optional, default "region[i]"
    x = 0.945             # m, centre
    y = -0.30
    size_x = 0.09         # m, extent along x and y
    size_y = 0.16
    material = "styrofoam"
    strength_n = 25.0     # optional, N: collapse load, overrides the material's strength

Frame: x forward, y left, origin at the centre of the platform's start edge, so the platform
covers x in [0, length] and y in [-width/2, width/2]; z = 0 is the platform top and the pit
floor is at z = -height. Off the platform, and under a region once it has collapsed, there is
nothing to stand on (collapse is a backend's state; a `Testbed` is the static layout).

Decisions the format makes:
- `strength_n` is only valid on a region of a collapsible material: it tunes *when* a patch
  gives way, it cannot make wood collapse. For a patch that should collapse, pick a collapsible
  material.
- The surface must be a non-collapsible material; collapsible patches are regions.
- A region owns its low edges and not its high ones (x0 <= x < x1, y0 <= y < y1), so regions
  that abut share no point and `region_index` is a partition. Regions may abut but not overlap.
- Regions must lie entirely on the platform (to 1e-9 m).

Every mistake is a one-line `ConfigError` naming the file and dotted key, e.g.
`bad.toml: region[1].material: unknown material 'foam' (known: balsa, ...)`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.files import resources
from bt_probe.files.toml_check import Table, load_toml
from bt_probe.model.materials import Material, load_materials

#: Slack, in m, for "on the platform" and "overlapping" checks, so that regions computed from
#: decimal centres and sizes may touch an edge or each other without a rounding-error refusal.
TOLERANCE = 1e-9

DEFAULT_SURFACE = "wood"


@dataclass(frozen=True)
class Region:
    """An axis-aligned rectangle of one material on the platform.

    Attributes:
        index: its position among the file's `[[region]]` tables.
        name: its `name`, or `region[index]`.
        x, y: centre, m.
        size_x, size_y: extent along x and y, m (> 0).
        material: what it is made of.
        strength: the load at which it collapses, N: `strength_n` if given, else the
            material's (`math.inf` for a material that does not collapse).
    """

    index: int
    name: str
    x: float
    y: float
    size_x: float
    size_y: float
    material: Material
    strength: float

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1), the shapely order."""
        hx, hy = self.size_x / 2.0, self.size_y / 2.0
        return (self.x - hx, self.y - hy, self.x + hx, self.y + hy)

    @property
    def collapsible(self) -> bool:
        return math.isfinite(self.strength)

    def contains(self, points: Any) -> np.ndarray:
        """Whether each point (array of shape (..., 2)) lies in the region: x0 <= x < x1,
        y0 <= y < y1. Returns a bool array of shape (...)."""
        p = _points(points)
        x0, y0, x1, y1 = self.bounds
        px, py = p[..., 0], p[..., 1]
        return (px >= x0) & (px < x1) & (py >= y0) & (py < y1)


@dataclass(frozen=True)
class Testbed:
    """The static layout of a testbed; see the module docstring for the frame.

    Attributes:
        name: its `name`.
        length, width: platform extent along x and y, m.
        panel_width: width of one panel along x, m.
        height: platform top above the pit floor, m.
        start_x, start_y, start_yaw: the robot body's start pose, m and rad.
        goal_x: x the body must reach to have crossed, m.
        surface: the platform's material outside every region.
        regions: the regions, in file order (`regions[i].index == i`).
        source: the file it was loaded from.
    """

    name: str
    length: float
    width: float
    panel_width: float
    height: float
    start_x: float
    start_y: float
    start_yaw: float
    goal_x: float
    surface: Material
    regions: tuple[Region, ...]
    source: Path
    _bounds: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        b = np.array([r.bounds for r in self.regions], dtype=float).reshape(-1, 4)
        b.setflags(write=False)
        object.__setattr__(self, "_bounds", b)

    @property
    def start(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the start pose."""
        return (self.start_x, self.start_y, self.start_yaw)

    @property
    def region_bounds(self) -> np.ndarray:
        """Read-only (n_regions x 4) array of (x0, y0, x1, y1)."""
        return self._bounds

    def on_platform(self, points: Any) -> np.ndarray:
        """Whether each point (..., 2) is over the platform: 0 <= x <= length, |y| <= width/2
        (edges included). Returns a bool array of shape (...)."""
        p = _points(points)
        px, py = p[..., 0], p[..., 1]
        half = self.width / 2.0
        return (px >= 0.0) & (px <= self.length) & (py >= -half) & (py <= half)

    def region_index(self, points: Any) -> np.ndarray:
        """Index of the region holding each point (..., 2), -1 where none; an int array (...).

        Vectorised over points and regions by broadcasting (points x regions); a point on the
        shared edge of two abutting regions belongs to the one it is at the low edge of.
        """
        p = _points(points)
        if not self.regions:
            return np.full(p.shape[:-1], -1, dtype=np.intp)
        px, py = p[..., 0, None], p[..., 1, None]
        x0, y0, x1, y1 = self._bounds.T
        inside = (px >= x0) & (px < x1) & (py >= y0) & (py < y1)
        return np.where(inside.any(axis=-1), inside.argmax(axis=-1), -1).astype(np.intp)

    def regions_near(self, point: Any, radius: float) -> list[int]:
        """Indices of the regions that come within `radius` (m) of `point` (2,): those a foot
        disc of that radius standing there would touch."""
        px, py = (float(v) for v in _points(point))
        out = []
        for i, (x0, y0, x1, y1) in enumerate(self._bounds.tolist()):
            dx = max(x0 - px, 0.0, px - x1)
            dy = max(y0 - py, 0.0, py - y1)
            if math.hypot(dx, dy) < radius:
                out.append(i)
        return out

    def material_at(self, point: Any) -> Material | None:
        """The material under one point (2,): a region's, else the surface's; None off the
        platform. Collapse is not considered (that is a backend's state)."""
        p = _points(point)
        if p.shape != (2,):
            raise ValueError(f"material_at takes one point of shape (2,), got {p.shape}")
        if not bool(self.on_platform(p)):
            return None
        i = int(self.region_index(p))
        return self.regions[i].material if i >= 0 else self.surface

    def strength_at(self, points: Any) -> np.ndarray:
        """Collapse load under each point (..., 2), N: a region's strength, `inf` on plain
        surface, 0 off the platform (nothing holds a foot there)."""
        p = _points(points)
        strengths = np.array([r.strength for r in self.regions] + [math.inf], dtype=float)
        out = strengths[self.region_index(p)]  # -1 picks the trailing inf
        return np.where(self.on_platform(p), out, 0.0)

    def panel_edges(self) -> np.ndarray:
        """x positions of the joints between panels, strictly inside (0, length), ascending.

        Panels run across the platform (along y), `panel_width` apart from the start edge; a
        last partial panel ends at the far edge, which is not a joint."""
        n = math.floor(self.length / self.panel_width + TOLERANCE)
        xs = self.panel_width * np.arange(1, n + 1, dtype=float)
        return xs[xs < self.length - TOLERANCE]


def load_testbed(
    name_or_path: str | Path, materials: Mapping[str, Material] | None = None
) -> Testbed:
    """Load a shipped testbed by name (`"flat"`) or a testbed file by path.

    Args:
        name_or_path: a path to an existing file, else the name of a shipped testbed.
        materials: the materials table to resolve names against; the shipped one if None.

    Raises:
        ConfigError: one line naming the file and dotted key of the first mistake.
    """
    path = resources.resolve("testbeds", name_or_path)
    root = load_toml(path)
    return parse_testbed(root, load_materials() if materials is None else materials)


def parse_testbed(root: Table, materials: Mapping[str, Material]) -> Testbed:
    """Validate a parsed testbed file (a root `Table`) and build the `Testbed`.

    Separate from `load_testbed` so that tests and tools can validate generated data with
    `Table(data, Path("generated.toml"), "")`.
    """
    name = root.string("name")
    if not name.strip():
        raise root.error("name", "must not be empty")
    length = root.number("length", positive=True)
    width = root.number("width", positive=True)
    panel_width = root.number("panel_width", positive=True)
    height = root.number("height", positive=True)
    surface = _material(root, "surface", materials, default=DEFAULT_SURFACE)
    if surface.collapsible:
        raise root.error(
            "surface",
            f"{surface.name!r} collapses; the platform surface must be a non-collapsible "
            "material (put collapsible patches in [[region]] tables)",
        )

    start = root.table("start")
    start_x = start.number("x")
    start_y = start.number("y")
    start_yaw = start.number("yaw")
    start.reject_unknown()

    goal_x = root.number("goal_x")
    region_tables = root.tables("region", required=False)
    root.reject_unknown()

    half = width / 2.0
    if not (0.0 <= start_x <= length and -half <= start_y <= half):
        raise start.error(
            None,
            f"start ({start_x:g}, {start_y:g}) is off the platform "
            f"(x in [0, {length:g}], y in [{-half:g}, {half:g}])",
        )
    if goal_x <= start_x:
        raise root.error("goal_x", f"must be ahead of start.x = {start_x:g}, got {goal_x:g}")
    if goal_x > length:
        raise root.error("goal_x", f"{goal_x:g} is beyond the platform (length {length:g})")

    regions: list[Region] = []
    names: dict[str, int] = {}
    for i, t in enumerate(region_tables):
        region = _region(i, t, materials)
        x0, y0, x1, y1 = region.bounds
        if not box_on_platform(region.bounds, length, width):
            raise t.error(
                None,
                f"off the platform: spans x [{x0:g}, {x1:g}], y [{y0:g}, {y1:g}]; the platform "
                f"is x [0, {length:g}], y [{-half:g}, {half:g}]",
            )
        for other in regions:
            if boxes_overlap(region.bounds, other.bounds):
                raise t.error(
                    None,
                    f"overlaps region[{other.index}] ({other.name!r}): spans x [{x0:g}, {x1:g}],"
                    f" y [{y0:g}, {y1:g}]",
                )
        if region.name in names:
            raise t.error(
                "name", f"duplicate region name {region.name!r} (region[{names[region.name]}])"
            )
        names[region.name] = i
        regions.append(region)

    return Testbed(
        name=name,
        length=length,
        width=width,
        panel_width=panel_width,
        height=height,
        start_x=start_x,
        start_y=start_y,
        start_yaw=start_yaw,
        goal_x=goal_x,
        surface=surface,
        regions=tuple(regions),
        source=root.file,
    )


def _region(i: int, t: Table, materials: Mapping[str, Material]) -> Region:
    name = t.string("name", f"region[{i}]")
    if not name.strip():
        raise t.error("name", "must not be empty")
    x = t.number("x")
    y = t.number("y")
    size_x = t.number("size_x", positive=True)
    size_y = t.number("size_y", positive=True)
    material = _material(t, "material", materials)
    strength = material.strength
    if t.has("strength_n"):
        strength = t.number("strength_n", positive=True)
        if not material.collapsible:
            raise t.error(
                "strength_n",
                f"material {material.name!r} does not collapse; strength_n only tunes a "
                "collapsible material",
            )
    t.reject_unknown()
    return Region(
        index=i,
        name=name,
        x=x,
        y=y,
        size_x=size_x,
        size_y=size_y,
        material=material,
        strength=strength,
    )


def _material(
    t: Table, key: str, materials: Mapping[str, Material], default: Any = None
) -> Material:
    name = t.string(key) if default is None else t.string(key, default)
    if name not in materials:
        known = ", ".join(sorted(materials)) or "none"
        raise t.error(key, f"unknown material {name!r} (known: {known})")
    return materials[name]


def boxes_overlap(a: tuple[float, ...], b: tuple[float, ...], tolerance: float = TOLERANCE) -> bool:
    """Whether two (x0, y0, x1, y1) boxes share more than an edge (beyond `tolerance`): the
    rule a testbed's regions are held to."""
    dx = min(a[2], b[2]) - max(a[0], b[0])
    dy = min(a[3], b[3]) - max(a[1], b[1])
    return dx > tolerance and dy > tolerance


def box_on_platform(box: tuple[float, ...], length: float, width: float) -> bool:
    """Whether an (x0, y0, x1, y1) box lies on a platform of `length` x `width` (x from 0,
    y centred), to TOLERANCE: the rule a testbed's regions are held to."""
    half = width / 2
    return (
        box[0] >= -TOLERANCE
        and box[2] <= length + TOLERANCE
        and box[1] >= -half - TOLERANCE
        and box[3] <= half + TOLERANCE
    )


def _points(points: Any) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), got {p.shape}")
    return p


__all__ = [
    "DEFAULT_SURFACE",
    "TOLERANCE",
    "Region",
    "Testbed",
    "box_on_platform",
    "boxes_overlap",
    "load_testbed",
    "parse_testbed",
]


def testbed_toml(doc: Mapping[str, Any], generator: str) -> str:
    """A testbed document (the keys of a testbed file) as TOML, headed by who wrote it.

    Handles the few value kinds a testbed has: strings, numbers, inline tables (the start)
    and arrays of tables (the regions); floats keep every digit (`repr`)."""

    def value(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, Mapping):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = [f"# generated by {generator}"]
    tables = []
    for k, v in doc.items():
        if isinstance(v, list):
            tables += [(k, item) for item in v]
        else:
            lines.append(f"{k} = {value(v)}")
    for k, item in tables:
        lines += ["", f"[[{k}]]"] + [f"{a} = {value(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"
