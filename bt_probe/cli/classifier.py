"""`bt-probe classifier ...`: make a probe dataset, train the collapse SVM, evaluate it.

    bt-probe classifier dataset --backend pybullet --n 2100 --seed 7 --out probes_pybullet.csv
    bt-probe classifier train --data probes_pybullet.csv --data probes.csv --out collapse_svm.skops
    bt-probe classifier evaluate --model collapse_svm.skops --data probes_pybullet.csv --out eval/

Any backend with ground truth, snapshots and region materials can make a dataset
(`bt_probe.run.probe_generation`); the backend table says which.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import shlex
import sys
import time
from pathlib import Path

from bt_probe.cli import common
from bt_probe.collapse.dataset import EDGE_SHARE
from bt_probe.collapse.features import DEFAULT_FEATURE_SET, FEATURE_SETS
from bt_probe.files import atomic
from bt_probe.robot.backend import Capability

#: What a backend must have to make a probe dataset.
NEEDS = (Capability.GROUND_TRUTH, Capability.SNAPSHOT, Capability.REGION_MATERIAL)

COMMAND = "classifier"

#: What the JSON beside a dataset says about where its numbers come from, per backend.
NOTES = {
    "kinematic": "kinematic-backend data: the ideal robot on a static spring contact model "
    "(damping has no effect; a collapse drops the load to zero at once). Not PyBullet, not "
    "hardware: the shipped model is trained on it together with PyBullet probes "
    "(docs/classifier.md).",
    "pybullet": "PyBullet data: the hexapod multibody posed once per kind of tile (ProbeStep's "
    "own posing pieces), snapshotted, and each probe restored from it and pushed (ProbeStep's "
    "push piece) on a tile with the probe's scaled contact stiffness, damping and strength; "
    "label: the tile's release (bt_probe.run.probe_generation.Prober). Simulation, not "
    "hardware.",
}
OTHER_NOTE = (
    "data from the {backend} backend, posed and pushed by ProbeStep's own pieces from a "
    "snapshot (bt_probe.run.probe_generation.Prober); label: the backend's ground truth."
)


def add_arguments(c: argparse.ArgumentParser) -> None:
    c.description = "The SVM collapse detector (paper Sec. IV-C): datasets, training, reports."
    sub = c.add_subparsers(dest="classifier_command", required=True, parser_class=type(c))
    d = sub.add_parser("dataset", help="probe materials in simulation and write a CSV")
    common.add_backend_arguments(d, NEEDS, "backends with ground truth, snapshots and materials")
    d.add_argument("--n", type=int, default=2100, help="number of probes")
    d.add_argument("--seed", type=int, default=0, help="random seed (recorded beside the CSV)")
    d.add_argument(
        "--speed",
        type=_positive,
        metavar="M/S",
        help="push speed (default: the robot's motion.probe_speed; its spot_speed is what a "
        "region-aware probe pushes the spots around the point at)",
    )
    d.add_argument(
        "--edge-share",
        type=_share,
        default=None,
        metavar="FRACTION",
        help="share of probes pushed with the foot across the region's edge, where it gets "
        f"partial support (default {EDGE_SHARE:g}; 0 makes the plan of datasets before edge "
        "probes)",
    )
    d.add_argument("--out", type=Path, required=True, help="CSV file; FILE.json beside it")
    common.add_engine_arguments(d)
    t = sub.add_parser("train", help="train the SVM on datasets; MODEL + MODEL card JSON")
    t.add_argument(
        "--data",
        type=Path,
        required=True,
        action="append",
        help="probe CSV; give it again to train on several datasets together",
    )
    t.add_argument("--out", type=Path, required=True, help="model file (.skops)")
    t.add_argument(
        "--features",
        choices=sorted(FEATURE_SETS),
        default=DEFAULT_FEATURE_SET,
        help="the features to train on: the paper's four, or those and give_way (partial "
        f"support); default {DEFAULT_FEATURE_SET}",
    )
    t.add_argument("--seed", type=int, default=0, help="random seed (recorded in the card)")
    e = sub.add_parser("evaluate", help="confusion matrix, feature scatter, leave-one-material-out")
    e.add_argument("--model", type=Path, help="model file (.skops); default: the shipped one")
    e.add_argument("--data", type=Path, required=True, help="probe CSV")
    e.add_argument("--out", type=Path, required=True, help="report directory")
    e.add_argument("--seed", type=int, default=0, help="seed of the leave-one-out training")


def main(args: argparse.Namespace) -> int:
    sub = args.classifier_command
    if sub == "dataset":
        return cmd_dataset(args)
    if sub == "train":
        return cmd_train(args)
    return cmd_evaluate(args)


def _dataset_command(args: argparse.Namespace) -> str:
    """The command that makes this dataset again (the same rows for any --workers)."""
    return shlex.join(
        [
            "bt-probe",
            COMMAND,
            "dataset",
            "--backend",
            args.backend,
            "--n",
            str(args.n),
            "--seed",
            str(args.seed),
            *(["--speed", f"{args.speed:g}"] if args.speed is not None else []),
            "--edge-share",
            f"{_edge_share(args):g}",
            "--out",
            str(args.out),
        ]
    )


def _edge_share(args: argparse.Namespace) -> float:
    return EDGE_SHARE if args.edge_share is None else float(args.edge_share)


def _share(text: str) -> float:
    """An argparse type: a number from 0 to 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be from 0 to 1, got {text}")
    return value


def _positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text}")
    return value


def _probe_speed() -> float:
    """The shipped robot's probe speed (m/s): what a push goes at without --speed."""
    from bt_probe.model.robot_description import load_robot

    return load_robot("hexapod").motion.probe_speed


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cmd_dataset(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from bt_probe.collapse.dataset import EDGE_INSETS, counts, sample_plan, write_dataset
    from bt_probe.files.resources import resolve
    from bt_probe.model.materials import default_materials_path
    from bt_probe.run.probe_generation import generate

    plan = sample_plan(args.n, args.seed, edge_share=_edge_share(args))
    # the inputs as they are when the probes start (the workers read them then)
    inputs = {
        "robot hexapod.toml": _sha256(resolve("robots", "hexapod")),
        "materials.toml": _sha256(default_materials_path()),
    }
    t0 = time.perf_counter()
    engine = common.engine_spec(args)
    workers = engine.workers
    with tqdm(total=len(plan), desc=f"{args.backend} probes", unit="probe", file=sys.stderr) as bar:
        rows = generate(
            plan,
            args.backend,
            workers=workers,
            progress=lambda k: bar.update(k - bar.n),
            scheduler=engine.scheduler,
            speed=args.speed,
        )
    wall = time.perf_counter() - t0
    path = write_dataset(rows, args.out)
    meta = {
        "command": _dataset_command(args),
        "seed": args.seed,
        "backend": args.backend,
        "n": len(rows),
        "push_speed_m_s": args.speed if args.speed is not None else _probe_speed(),
        "collapsed": sum(r.collapsed for r in rows),
        "counts": counts(rows),
        "edge_share": _edge_share(args),
        "edge_probes": {
            "probes": sum(r.params.edge_inset is not None for r in rows),
            "collapsed": sum(r.collapsed and r.params.edge_inset is not None for r in rows),
            "insets_m": list(EDGE_INSETS),
        },
        "sha256": _sha256(path),
        "label": "ground truth: the backend's record of whether the region gave way",
        "inputs_sha256": inputs,
        "generation_wall_s": round(wall, 1),
        "engine": engine.describe(),
    }
    meta["note"] = NOTES.get(args.backend, OTHER_NOTE.format(backend=args.backend))
    meta_path = path.with_suffix(".json")
    atomic.write_json(meta_path, meta)
    print(f"{len(rows)} probes ({meta['collapsed']} collapsed) -> {path}, {meta_path}")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from bt_probe.collapse.dataset import read_dataset
    from bt_probe.collapse.svm import save
    from bt_probe.collapse.training import train

    data = [read_dataset(d) for d in args.data]
    model, card = train(data, seed=args.seed, feature_set=args.features)
    card["command"] = shlex.join(
        ["bt-probe", COMMAND, "train"]
        + [a for d in args.data for a in ("--data", str(d))]
        + ["--out", str(args.out), "--seed", str(args.seed), "--features", args.features]
    )
    model_path, card_path = save(model, card, args.out)
    cv = card["cv_accuracy"]
    per = ", ".join(
        f"{name} {100 * v['mean']:.2f} %" for name, v in cv.get("per_source", {}).items()
    )
    held = card["held_out"]
    print(
        f"CV accuracy {100 * cv['mean']:.2f} % +/- {100 * cv['std']:.2f} ({per}); held-out "
        f"{100 * held['accuracy']:.2f} %, collapses classed safe "
        f"{held['collapsed_classed_safe']} (C={card['params']['C']}, "
        f"gamma={card['params']['gamma']}) -> {model_path}, {card_path}"
    )
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from bt_probe.collapse.dataset import read_dataset
    from bt_probe.collapse.evaluation import evaluate_report
    from bt_probe.collapse.svm import load

    detector = load(args.model)
    data = read_dataset(args.data)
    written = evaluate_report(detector, data, args.out, seed=args.seed)
    print((args.out / "evaluation.md").read_text(encoding="utf-8"), end="")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
