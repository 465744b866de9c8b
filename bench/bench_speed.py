"""Bench: this checkout against a baseline commit, in one command on one machine.

Run from the repository root::

    python bench/bench_speed.py --baseline 643c592 [--repeats 3] [--parts walk,tree,svm,pybullet]

Both versions are installed side by side as a wheel installs them (`pip install --target`,
no dependencies: the same numpy, py_trees, scikit-learn and PyBullet serve both), and each
measurement runs in a fresh interpreter per version, alternating baseline and current so that
the machine's load falls on both alike. For each version it measures:

- walk: the wall time of a kinematic experiment-a walk (`runner.run`), the median of
  `--repeats` walks in one process after one warm-up walk (the SVM model is loaded once);
- tree: the mean and median `tree.tick()` of the walk tree over a whole walk against a plain
  py_trees tree of the same shape replaying the same leaf statuses (bench_tree's measure);
- svm: the shipped SVM's decision time per probe over every probe of the shipped datasets,
  and whether every decision is the same in both versions (bench/speed_probe.py holds what
  one interpreter measures);
- pybullet: the controller's overhead on PyBullet (bench_pybullet's `overhead`, after a
  warm-up walk): a whole experiment-a walk's wall time over the start pose held for the same
  physics steps (`overhead`), and the walk's stepping loop over its own commands replayed open
  loop on a fresh backend (`overhead_over_replay`: the same steps and motions, no controller).

It writes bench/results/speed.json and prints the ratios (baseline / current for times); the
parts not measured this time are kept from the last run against the same baseline, and each
part names the commit it was measured at.
Benches never assert times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Any

from bench_common import machine, write_result

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"


def install(source: Path, target: Path) -> None:
    """The package from `source` laid out as a wheel installs it, into `target`."""
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--no-index", "--target", str(target), str(source)],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def measure(site: Path, part: str, repeats: int) -> dict[str, Any]:
    """`part` measured by a fresh interpreter that sees only `site`'s bt_probe."""
    purelib = sysconfig.get_paths()["purelib"]
    env = {**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{purelib}"}
    # -S: no site hooks, so the checkout's editable install cannot shadow `site`
    proc = subprocess.run(
        [sys.executable, "-S", str(BENCH / "speed_probe.py"), part, str(repeats)],
        capture_output=True, text=True, env=env, cwd=tempfile.gettempdir(), check=False,
    )  # fmt: skip
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        raise SystemExit(f"{part} in {site}: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(line.removeprefix("RESULT "))


def earlier_result(baseline: str) -> dict[str, Any]:
    """The last speed.json against the same baseline, whose parts not measured now are kept
    (each part says at which commit it was measured); a fresh one otherwise."""
    path = BENCH / "results" / "speed.json"
    try:
        earlier = json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        earlier = {}
    if earlier.get("baseline") != baseline or not isinstance(earlier.get("parts"), dict):
        earlier = {"parts": {}}
    return {"baseline": baseline, "parts": dict(earlier["parts"])}


def main() -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="the commit to compare with")
    ap.add_argument("--repeats", type=int, default=3, help="walks (or passes) per version")
    ap.add_argument("--rounds", type=int, default=2, help="alternations baseline/current")
    ap.add_argument("--parts", default="walk,tree,svm,pybullet", help="what to measure")
    args = ap.parse_args()
    parts = [p for p in args.parts.split(",") if p]
    with tempfile.TemporaryDirectory(prefix="bench-speed-") as tmp:
        base_src, base_site, cur_site = Path(tmp, "src"), Path(tmp, "base"), Path(tmp, "cur")
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(base_src), args.baseline],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        try:
            install(base_src, base_site)
            install(ROOT, cur_site)
            runs: dict[str, dict[str, list[dict[str, Any]]]] = {
                p: {"baseline": [], "current": []} for p in parts
            }
            for _ in range(args.rounds):
                for part in parts:
                    for name, site in (("baseline", base_site), ("current", cur_site)):
                        runs[part][name].append(measure(site, part, args.repeats))
                        print(f"{part} {name} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_src)], cwd=ROOT)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    result = earlier_result(args.baseline)
    result["machine"] = machine()
    for part, by in runs.items():
        result["parts"][part] = {**summarise(part, by), "measured_at": commit}
    path = write_result("speed", result)
    print(json.dumps(result["parts"], indent=2))
    print(f"-> {path}")
    return result


def summarise(part: str, by: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """The figures of each version (medians over the rounds) and their ratio."""
    b, c = by["baseline"], by["current"]
    if part == "walk":
        bw = statistics.median(w for r in b for w in r["wall_s"])
        cw = statistics.median(w for r in c for w in r["wall_s"])
        return {"baseline_wall_s": round(bw, 3), "current_wall_s": round(cw, 3),
                "speedup": round(bw / cw, 2), "ticks": c[0]["ticks"],
                "same_outcome": b[0]["outcome"] == c[0]["outcome"],
                "same_sim_time": b[0]["sim_time_s"] == c[0]["sim_time_s"]}  # fmt: skip
    if part == "tree":
        out = {}
        for name, rs in (("baseline", b), ("current", c)):
            out[f"{name}_ratio_mean"] = round(statistics.median(r["ratio_mean"] for r in rs), 2)
            out[f"{name}_ratio_median"] = round(statistics.median(r["ratio_median"] for r in rs), 2)
            out[f"{name}_walk_tick_us_mean"] = round(
                statistics.median(r["walk_tick_us_mean"] for r in rs), 1
            )
        return out
    if part == "svm":
        bd, cd = b[0], c[0]
        return {"probes": cd["probes"],
                "baseline_decide_us": round(statistics.median(r["median_decide_us"] for r in b), 1),
                "current_decide_us": round(statistics.median(r["median_decide_us"] for r in c), 1),
                "same_decisions": bd["decisions"] == cd["decisions"],
                "largest_probability_difference": max(
                    abs(x - y)
                    for x, y in zip(bd["probabilities"], cd["probabilities"], strict=True)
                )}  # fmt: skip
    if part == "pybullet":
        return {f"{name}_{key}": round(statistics.median(r[key] for r in rs), 3)
                for name, rs in (("baseline", b), ("current", c))
                for key in ("overhead", "overhead_over_replay")}  # fmt: skip
    return {}


if __name__ == "__main__":
    main()
