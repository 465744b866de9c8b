"""`bt-probe terrain random --n N --seed S --out DIR`: random testbeds as files.

Terrain i of set S is the same whatever N (bt_probe.run.terrains), so a directory written here
and `--terrains random:N:S` in a campaign name the same ground.
"""

from __future__ import annotations

import argparse

from bt_probe.cli import common


def add_arguments(p: argparse.ArgumentParser) -> None:
    from bt_probe.run.terrains import TerrainParameters

    d = TerrainParameters()
    p.description = (
        "Write random testbeds: a wooden platform with 0 to --max-patches patches of the "
        "materials table's collapsible materials (or of --materials), from --min-size to "
        "the platform's width on a side, anywhere ahead of a random start stance, never "
        "under a start foot and never overlapping (bt_probe.run.terrains)."
    )
    sub = p.add_subparsers(dest="terrain_command", required=True, parser_class=type(p))
    r = sub.add_parser("random", help="random terrains as testbed TOML files")
    r.add_argument("--n", type=int, required=True, help="how many terrains")
    r.add_argument("--seed", type=int, default=0, help="which set (terrain i depends on it)")
    common.add_out(r, "terrain set", None)
    r.add_argument("--max-patches", type=int, default=d.max_patches, help="most patches")
    r.add_argument("--min-size", type=float, default=d.min_size, help="smallest patch side (m)")
    r.add_argument("--length", type=float, default=d.length, help="platform length (m)")
    r.add_argument("--width", type=float, default=d.width, help="platform width (m)")
    r.add_argument(
        "--materials",
        default="",
        help="patch materials, comma-separated, any of the materials table's (default: every "
        "collapsible one); ground that gives but holds (sand, gravel, hard_ice) checks that "
        "a walk does not take it for a collapse",
    )


def parameters(args: argparse.Namespace) -> object:
    """The TerrainParameters the flags ask for, checked."""
    import dataclasses

    from bt_probe.errors import RunError
    from bt_probe.model.materials import load_materials
    from bt_probe.run.terrains import TerrainParameters

    kinds = tuple(m for m in args.materials.split(",") if m)
    table = load_materials()
    for m in kinds:
        if m not in table:
            raise RunError(
                f"--materials: no material {m!r} in the table ({', '.join(sorted(table))})"
            )
    if args.max_patches < 0:
        raise RunError("--max-patches must be at least 0")
    if not 0.0 < args.min_size <= args.width:
        raise RunError("--min-size must be positive and at most --width")
    p = dataclasses.replace(
        TerrainParameters(),
        max_patches=args.max_patches,
        min_size=args.min_size,
        length=args.length,
        width=args.width,
        materials=kinds,
    )
    if p.length - p.goal_margin <= p.start_x[1] + 0.2:
        raise RunError(f"--length {p.length:g} m leaves no walk between the start and the goal")
    return p


def main(args: argparse.Namespace) -> int:
    from bt_probe.errors import RunError
    from bt_probe.files import atomic
    from bt_probe.run.terrains import write_terrains

    if args.n < 0:
        raise RunError("--n must be at least 0")
    params = parameters(args)
    atomic.claim_dir(args.out, "terrains.json", "terrain set", force=args.force)
    files = write_terrains(args.out, args.n, args.seed, params)  # type: ignore[arg-type]
    print(f"{len(files)} terrains (set {args.seed}) -> {args.out}")
    return 0
