"""Random terrains: testbeds with collapsible patches where nobody put them on purpose.

`random_terrain(i, seed)` makes terrain number `i` of the set `seed`: a wooden platform, a
random start for the robot, and 0 to `max_patches` collapsible patches of the materials
table's collapsible materials (styrofoam, balsa, peat, thin ice), each a rectangle whose
sides are drawn log-uniformly from `min_size` up to the platform's width (as many patches a
few centimetres across as a metre across), anywhere ahead of the start stance, never under a
start foot, never overlapping another. Terrain `i` depends only on (seed, i), so
`random:N:SEED` is a prefix of `random:M:SEED` for N < M, and a campaign can regenerate any
one terrain from its name.

A terrain set is named in one of two ways (`terrain_set`): a directory of testbed TOML files,
or `random:N:SEED`. `bt-probe terrain random --n N --seed S --out DIR` writes a set as files.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.errors import RunError
from bt_probe.files.toml_check import Table
from bt_probe.model.materials import Material, load_materials
from bt_probe.model.robot_description import RobotDescription, load_robot
from bt_probe.model.testbed import (
    Testbed,
    box_on_platform,
    boxes_overlap,
    load_testbed,
    parse_testbed,
    testbed_toml,
)
from bt_probe.model.urdf import FOOT_RADIUS
from bt_probe.walk.gait import initial_stance

#: Decimal places of a patch's centre and size in the testbed file (0.1 mm).
DECIMALS = 4


@dataclass(frozen=True)
class TerrainParameters:
    """What random terrains are drawn from (lengths in m, angles in rad).

    Attributes:
        length, width: the platform (x along the walk, y across).
        goal_margin: the goal line lies this far before the far edge, so that the front
            feet, which lead the body, still find platform under their probes.
        max_patches: each terrain has 0 to this many patches (uniformly many).
        min_size: the smallest patch side; the largest is the platform's width (sides are
            log-uniform in between).
        materials: the patch materials (default: every collapsible one in the table; any
            of the table's may be given, e.g. sand, which gives under a foot but holds).
        start_x: the range of the body's start along x (a start whose feet would not all
            stand on the platform, foot discs included, is drawn again).
        start_y: the largest start offset across (either side of the centre line).
        start_yaw: the largest start heading either side of straight ahead.
        clearance: how far a patch stays from every start foot's edge (besides the foot's
            own radius).
        attempts: draws per patch before a crowded terrain gets fewer patches.
    """

    length: float = 2.0
    width: float = 1.0
    goal_margin: float = 0.55
    max_patches: int = 4
    min_size: float = 0.03
    materials: tuple[str, ...] = ()
    start_x: tuple[float, float] = (0.38, 0.48)
    start_y: float = 0.05
    start_yaw: float = 0.05
    clearance: float = 0.02
    attempts: int = 200
    panel_width: float = 0.09
    height: float = 0.3

    def describe(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Terrain:
    """One terrain of a set: its name, the testbed, and its TOML document."""

    name: str
    testbed: Testbed
    doc: dict[str, Any] = field(repr=False)


def random_terrain(
    index: int,
    seed: int,
    params: TerrainParameters | None = None,
    robot: RobotDescription | None = None,
    materials: dict[str, Material] | None = None,
) -> Terrain:
    """Terrain number `index` of the random set `seed` (see the module docstring)."""
    p = params or TerrainParameters()
    robot = robot or load_robot("hexapod")
    materials = materials or load_materials()
    kinds = p.materials or tuple(sorted(n for n, m in materials.items() if m.collapsible))
    rng = np.random.default_rng([seed, index])
    x0, y0, yaw, feet = _start(rng, p, robot, FOOT_RADIUS)  # every start foot's disc on it
    keep_out = FOOT_RADIUS + p.clearance
    ahead = float(feet[:, 0].max()) + keep_out
    n = int(rng.integers(0, p.max_patches + 1))
    drawn: list[tuple[float, float, float, float]] = []  # x0, y0, x1, y1
    written: list[tuple[float, float, float, float]] = []  # the same, as the file gives it
    regions = []
    for k in range(n):
        for _ in range(p.attempts):
            lo, hi = math.log(p.min_size), math.log(p.width)
            sx, sy = (float(v) for v in np.exp(rng.uniform(lo, hi, 2)))
            if ahead + sx > p.length:
                continue
            cx = float(rng.uniform(ahead + sx / 2, p.length - sx / 2))
            cy = float(rng.uniform(-(p.width - sy) / 2, (p.width - sy) / 2))
            box = (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)
            if any(boxes_overlap(box, other, 0.0) for other in drawn):
                continue
            if any(_near(box, float(f[0]), float(f[1]), keep_out) for f in feet):
                continue  # (ahead of the stance already; kept for other stances)
            # and as the file will give it (to 0.1 mm): two patches that touched could
            # overlap by a rounding, or one reach past the platform's edge, and the loader
            # refuse the terrain (a terrain that loaded before this check is unchanged)
            cx, cy, sx, sy = (round(v, DECIMALS) for v in (cx, cy, sx, sy))
            box_in_file = (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)
            if not box_on_platform(box_in_file, p.length, p.width) or any(
                boxes_overlap(box_in_file, other) for other in written
            ):
                continue
            drawn.append(box)
            written.append(box_in_file)
            material = kinds[int(rng.integers(0, len(kinds)))]
            regions.append(
                {
                    "name": f"patch-{k}",
                    "x": cx,
                    "y": cy,
                    "size_x": sx,
                    "size_y": sy,
                    "material": material,
                }
            )
            break
    name = f"random-{seed}-{index:05d}"
    doc: dict[str, Any] = {
        "name": name,
        "length": p.length,
        "width": p.width,
        "panel_width": p.panel_width,
        "height": p.height,
        "surface": "wood",
        "start": {"x": round(x0, DECIMALS), "y": round(y0, DECIMALS), "yaw": round(yaw, DECIMALS)},
        "goal_x": round(p.length - p.goal_margin, DECIMALS),
    }
    if regions:
        doc["region"] = regions
    testbed = parse_testbed(Table(doc, Path(f"{name}.toml"), ""), materials)
    return Terrain(name, testbed, doc)


def _start(
    rng: np.random.Generator, p: TerrainParameters, robot: RobotDescription, keep_out: float
) -> tuple[float, float, float, np.ndarray]:
    """A random start (x, y, yaw) whose start feet all stand at least `keep_out` inside the
    platform's edges (drawn again until they do), and those feet (n x 2, m)."""
    for _ in range(p.attempts):
        x0 = float(rng.uniform(*p.start_x))
        y0 = float(rng.uniform(-p.start_y, p.start_y))
        yaw = float(rng.uniform(-p.start_yaw, p.start_yaw))
        stance = robot.gait.default, robot.gait.stance
        feet = initial_stance(robot, np.array([x0, y0]), yaw, *stance)
        inside_x = (feet[:, 0] >= keep_out) & (feet[:, 0] <= p.length - keep_out)
        inside_y = np.abs(feet[:, 1]) <= p.width / 2 - keep_out
        if bool(np.all(inside_x & inside_y)):
            return x0, y0, yaw, feet
    raise RunError(
        f"random terrain: no start within start_x {p.start_x}, start_y {p.start_y}, "
        f"start_yaw {p.start_yaw} keeps every start foot on a {p.length} x {p.width} m "
        "platform; widen the platform or move start_x"
    )


def _near(box: tuple[float, ...], x: float, y: float, distance: float) -> bool:
    """Whether the point (x, y) is within `distance` of the rectangle `box`."""
    dx = max(box[0] - x, 0.0, x - box[2])
    dy = max(box[1] - y, 0.0, y - box[3])
    return math.hypot(dx, dy) < distance


def terrain_set(spec: str, params: TerrainParameters | None = None) -> Iterator[Terrain]:
    """The terrains `spec` names: `random:N:SEED`, or a directory of testbed TOML files
    (sorted by name). A one-line RunError for anything else."""
    if spec.startswith("random:"):
        parts = spec.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            n, seed = int(parts[1]), int(parts[2])
            if n < 0:
                raise ValueError
        except ValueError:
            raise RunError(f"{spec}: expected random:N:SEED (N >= 0, SEED an integer)") from None
        robot, materials = load_robot("hexapod"), load_materials()
        for i in range(n):
            yield random_terrain(i, seed, params, robot, materials)
        return
    folder = Path(spec)
    if not folder.is_dir():
        raise RunError(f"{spec}: not a directory of testbeds, nor random:N:SEED")
    files = sorted(folder.glob("*.toml"))
    if not files:
        raise RunError(f"{spec}: no testbed (.toml) files in it")
    for f in files:
        testbed = load_testbed(f)
        yield Terrain(f.stem, testbed, {})


def write_terrains(
    out: Path, n: int, seed: int, params: TerrainParameters | None = None
) -> list[Path]:
    """`n` random terrains of set `seed` as testbed files in `out`, and terrains.json."""
    from bt_probe.files import atomic

    p = params or TerrainParameters()
    written = []
    with atomic.directory(out) as tmp:
        for terrain in terrain_set(f"random:{n}:{seed}", p):
            path = tmp / f"{terrain.name}.toml"
            path.write_text(testbed_toml(terrain.doc, "bt-probe terrain random"), "utf-8")
            written.append(out / path.name)
        names = [w.name for w in written]
        index = {"seed": seed, "n": n, "parameters": p.describe(), "files": names}
        (tmp / "terrains.json").write_text(atomic.json_text(index), encoding="utf-8")
    return written
