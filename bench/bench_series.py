"""What recording the time series (series.npz) costs a kinematic walk.

Run ``python bench/bench_series.py [--testbed experiment-a] [--repeats 5]`` from the
repository root. It walks the same testbed with ``runner.run(..., record_series=False)`` (the
baseline) and with the series recorded (the default), alternating the two in one process so
that load on the machine falls on both alike, and gives the median wall and CPU times, their ratios,
and the size of the compressed series.npz the walk writes. Those ratios move by several per
cent from run to run on a shared 2-core machine, so the time spent in the recorder's own
code (its row per tick, and the columns derived at the end) is also summed directly, per
tick. Writes ``bench/results/series.json``.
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

SPENT = {"ns": 0}


def _instrument() -> None:
    """Sum the time spent in the recorder: its row per tick and its columns at the end."""
    for name in ("tick", "arrays"):
        inner = getattr(runner._TickSeries, name)

        def timed(self, *a, _inner=inner):  # type: ignore[no-untyped-def]
            t = time.perf_counter_ns()
            try:
                return _inner(self, *a)
            finally:
                SPENT["ns"] += time.perf_counter_ns() - t

        setattr(runner._TickSeries, name, timed)


def _walk(spec: RunSpec, record: bool) -> tuple[float, float, dict]:
    """Wall time, CPU time, and the run."""
    t0, c0 = time.perf_counter(), time.process_time()
    _result, record_ = runner.run(spec, progress=False, record_series=record)
    return time.perf_counter() - t0, time.process_time() - c0, {"record": record_}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--testbed", default="experiment-a")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    load = os.getloadavg()
    spec = RunSpec(testbed=args.testbed)
    _instrument()
    _walk(spec, True)  # numba and model loading out of the way
    plain: list[float] = []
    recorded: list[float] = []
    plain_cpu: list[float] = []
    recorded_cpu: list[float] = []
    last: dict = {}
    direct: list[float] = []
    for _ in range(args.repeats):
        wall, cpu, _run = _walk(spec, False)
        plain.append(wall)
        plain_cpu.append(cpu)
        SPENT["ns"] = 0
        wall, cpu, last = _walk(spec, True)
        direct.append(SPENT["ns"] / 1e9)
        recorded.append(wall)
        recorded_cpu.append(cpu)
    series = last["record"]["series"]
    buf = io.BytesIO()
    np.savez_compressed(buf, **series)
    ticks = int(series["t"].size)
    p, r = statistics.median(plain), statistics.median(recorded)
    pc, rc = statistics.median(plain_cpu), statistics.median(recorded_cpu)
    out = {
        "testbed": args.testbed,
        "repeats": args.repeats,
        "ticks": ticks,
        "baseline_wall_s_median": round(p, 4),
        "recorded_wall_s_median": round(r, 4),
        "ratio": round(r / p, 4),
        "per_tick_us": round(1e6 * (r - p) / ticks, 2),
        "baseline_cpu_s_median": round(pc, 4),
        "recorded_cpu_s_median": round(rc, 4),
        "cpu_ratio": round(rc / pc, 4),
        "recorder_s_median": round(statistics.median(direct), 4),
        "recorder_us_per_tick": round(1e6 * statistics.median(direct) / ticks, 2),
        "recorder_share_of_walk": round(statistics.median(direct) / p, 4),
        "series_npz_bytes": buf.getbuffer().nbytes,
        "machine": machine(load),
    }
    path = write_result("series", out)
    print(
        f"{args.testbed}: {ticks} ticks; wall median {p:.3f} s without the series, "
        f"{r:.3f} s with it: ratio {r / p:.3f} ({out['per_tick_us']} µs a tick), CPU ratio "
        f"{rc / pc:.3f}; in the recorder's code {out['recorder_us_per_tick']} µs a tick, "
        f"{100 * out['recorder_share_of_walk']:.2f} % of the walk; "
        f"series.npz {out['series_npz_bytes'] / 1e6:.2f} MB -> {path}"
    )


if __name__ == "__main__":
    main()
