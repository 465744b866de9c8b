"""What recording the time series (series.npz) costs a kinematic walk.

Run ``python bench/bench_series.py [--testbed experiment-a] [--repeats 5]`` from the
repository root. It walks the same testbed with ``runner.run(..., record_series=False)`` (the
baseline) and with the series recorded (the default), alternating the two in one process so
that load on the machine falls on both alike, and gives the median wall times, their ratio,
and the size of the compressed series.npz the walk writes. Writes ``bench/results/series.json``.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import time

import numpy as np
from bench_common import machine, write_result

from bt_probe.run import runner
from bt_probe.run.runner import RunSpec


def _walk(spec: RunSpec, record: bool) -> tuple[float, dict]:
    t0 = time.perf_counter()
    result, record_ = runner.run(spec, progress=False, record_series=record)
    return time.perf_counter() - t0, {"result": result, "record": record_}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--testbed", default="experiment-a")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    load = os.getloadavg()
    spec = RunSpec(testbed=args.testbed)
    _walk(spec, True)  # numba and model loading out of the way
    plain: list[float] = []
    recorded: list[float] = []
    last: dict = {}
    for _ in range(args.repeats):
        plain.append(_walk(spec, False)[0])
        wall, last = _walk(spec, True)
        recorded.append(wall)
    series = last["record"]["series"]
    buf = io.BytesIO()
    np.savez_compressed(buf, **series)
    ticks = int(series["t"].size)
    p, r = statistics.median(plain), statistics.median(recorded)
    out = {
        "testbed": args.testbed,
        "repeats": args.repeats,
        "ticks": ticks,
        "baseline_wall_s_median": round(p, 4),
        "recorded_wall_s_median": round(r, 4),
        "ratio": round(r / p, 4),
        "per_tick_us": round(1e6 * (r - p) / ticks, 2),
        "series_npz_bytes": buf.getbuffer().nbytes,
        "machine": machine(load),
    }
    path = write_result("series", out)
    print(
        f"{args.testbed}: {ticks} ticks; wall median {p:.3f} s without the series, "
        f"{r:.3f} s with it: ratio {r / p:.3f} ({out['per_tick_us']} µs a tick); "
        f"series.npz {out['series_npz_bytes'] / 1e6:.2f} MB -> {path}"
    )


if __name__ == "__main__":
    main()
