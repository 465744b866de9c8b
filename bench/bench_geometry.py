"""Time favourable_point against general convex solvers on random hexapod stances.

Run ``python bench/bench_geometry.py [--cases N] [--repeats R]``. It uses the same 2,000 seeded
cases as ``tests/test_geometry.py`` (stance, swing leg, workspace discs, target) and times, per
call:

- ``favourable_point`` (the exact candidate enumeration): per case the best of R calls;
- cvxpy + Clarabel on a parametrised (DPP, compiled once) problem: loading the parameters and
  solving, as a controller would re-solve each step (best of 2 per case);
- scipy's SLSQP from the target, with analytic gradients (best of 2 per case).

Per-case minima keep other processes' interference out of the figures; the ratios are the
meaningful numbers.

It writes ``bench/results/geometry.json`` and prints a table. A bench never asserts times.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from bench_common import machine, write_result  # noqa: E402
from test_geometry import (  # noqa: E402
    ConvexReference,
    classify,
    half_planes,
    hexapod_cases,
    slsqp,
)

from bt_probe.walk.geometry import favourable_point, in_allowable_region  # noqa: E402


def time_favourable_point(cases, repeats: int) -> tuple[float, dict[str, float]]:
    """Mean over cases of the best-of-``repeats`` µs per call, overall and per outcome.

    The per-case minimum keeps other processes' interference out of the figure.
    """
    per: dict[str, list[float]] = {"inside": [], "one constraint": [], "corner": [], "empty": []}
    for c in cases:
        args = (c.target, c.support, c.centres, c.radii)
        dt = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            got = favourable_point(*args)
            dt = min(dt, time.perf_counter() - t0)
        if got is None:
            kind = "empty"  # AR empty
        elif in_allowable_region(c.target, c.support, c.centres, c.radii, tol=0.0):
            kind = "inside"  # target returned at once
        else:  # on one constraint (stage 1) or where two meet (stage 2)
            tight = classify(got, c, *half_planes(c.support), tol=1e-9)
            kind = "one constraint" if tight in ("disc", "edge") else "corner"
        per[kind].append(dt)
    every = [t for ts in per.values() for t in ts]
    by_kind = {k: float(np.mean(v)) * 1e6 for k, v in per.items() if v}
    return float(np.mean(every)) * 1e6, by_kind


def time_cvxpy(cases, repeats: int) -> tuple[float, Counter[str]]:
    """Mean µs per parametrised cvxpy/Clarabel solve (parameters set + solve), best of R."""
    ref = ConvexReference(max_edges=5, n_discs=6)
    ref.set(cases[0])
    ref.solve_cvxpy()  # compile once, outside the timing
    statuses: Counter[str] = Counter()
    total = 0.0
    for c in cases:
        dt = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            ref.set(c)
            status, _ = ref.solve_cvxpy()
            dt = min(dt, time.perf_counter() - t0)
        total += dt
        statuses[status] += 1
    return total / len(cases) * 1e6, statuses


def time_slsqp(cases, repeats: int) -> float:
    """Mean µs per SLSQP solve started at the target (half-planes built untimed), best of R."""
    probs = [(c.target, *half_planes(c.support), c.centres, c.radii) for c in cases]
    total = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for t, a, b, c, r in probs:
            dt = float("inf")
            for _ in range(repeats):
                t0 = time.perf_counter()
                slsqp(t, a, b, c, r, t)
                dt = min(dt, time.perf_counter() - t0)
            total += dt
    return total / len(cases) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7, help="calls per case, best kept")
    parser.add_argument("--solver-repeats", type=int, default=2)
    args = parser.parse_args()
    cases = hexapod_cases(args.cases)

    fp_us, fp_per = time_favourable_point(cases, args.repeats)
    cvx_us, statuses = time_cvxpy(cases, args.solver_repeats)
    sl_us = time_slsqp(cases, args.solver_repeats)

    result = {
        "favourable_point_us": round(fp_us, 2),
        "cvxpy_us": round(cvx_us, 1),
        "ratio": round(cvx_us / fp_us, 1),
        "cases": len(cases),
        "slsqp_us": round(sl_us, 1),
        "ratio_slsqp": round(sl_us / fp_us, 1),
        "favourable_point_us_by_outcome": {k: round(v, 2) for k, v in fp_per.items()},
        "cvxpy_statuses": dict(statuses),
        "repeats": {"favourable_point": args.repeats, "solvers": args.solver_repeats},
        "machine": machine(),
    }
    out = write_result("geometry", result)

    print(f"favourable point on {len(cases)} hexapod cases (µs per call)")
    print(f"  {'favourable_point':<22}{fp_us:>10.1f}")
    for kind, us in fp_per.items():
        print(f"    {kind:<20}{us:>10.1f}")
    print(f"  {'cvxpy + Clarabel':<22}{cvx_us:>10.1f}   x{cvx_us / fp_us:.0f}")
    print(f"  {'scipy SLSQP':<22}{sl_us:>10.1f}   x{sl_us / fp_us:.0f}")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
