"""What serving Groot2's monitor costs a walk's tick, with a client polling at 10 Hz.

Run ``python bench/bench_groot2.py [--testbed experiment-a] [--repeats 3]`` from the
repository root. It walks the testbed on the kinematic robot without the publisher (the
baseline) and with ``groot2=PORT`` while another process polls it as Groot2's monitor does
(the statuses 10 times a second, and the main tree's blackboard every tenth poll), the two
alternated in one process. The tick overhead is the difference in wall time per tick, and
the ratio of the medians, for wall time and for this process's CPU time (all its threads,
the server's included). On a shared 2-core machine both move by several per cent from run to
run, so the time spent in the publisher's own code is also summed directly: its `update`
after every tick (in the control loop) and its replies (in its thread), per tick of the walk.
Writes ``bench/results/groot2.json``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import socket
import statistics
import struct
import time

from bench_common import machine, write_result

from bt_probe.run import runner
from bt_probe.run.runner import RunSpec


def _poll(port: int, hz: float, stop: mp.Event, counts: mp.Value) -> None:
    """Groot2's monitor, roughly: statuses at `hz`, a blackboard every tenth request."""
    import zmq

    ctx = zmq.Context()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, 2000)
    sock.connect(f"tcp://127.0.0.1:{port}")
    n = 0
    try:
        while not stop.is_set():
            kind = b"B" if n % 10 == 9 else b"S"
            head = struct.pack("<B", 2) + kind + struct.pack("<I", n)
            sock.send_multipart([head, b"ProbeWalk"] if kind == b"B" else [head])
            try:
                sock.recv_multipart()
            except zmq.Again:  # not listening yet: start again on a new socket
                sock.close()
                sock = ctx.socket(zmq.REQ)
                sock.setsockopt(zmq.LINGER, 0)
                sock.setsockopt(zmq.RCVTIMEO, 2000)
                sock.connect(f"tcp://127.0.0.1:{port}")
                continue
            n += 1
            counts.value = n
            time.sleep(1.0 / hz)
    finally:
        ctx.destroy(linger=0)


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


SPENT = {"update_ns": 0, "reply_ns": 0}


def _instrument() -> None:
    """Sum the time spent in the publisher's update (control loop) and replies (server)."""
    from bt_probe.run.groot2_publisher import Groot2Publisher

    for name, key in (("update", "update_ns"), ("_reply", "reply_ns")):
        inner = getattr(Groot2Publisher, name)

        def timed(self, *a, _inner=inner, _key=key):  # type: ignore[no-untyped-def]
            t = time.perf_counter_ns()
            try:
                return _inner(self, *a)
            finally:
                SPENT[_key] += time.perf_counter_ns() - t

        setattr(Groot2Publisher, name, timed)


def _walk(spec: RunSpec, groot2: int | None) -> tuple[float, float, int]:
    """Wall time, this process's CPU time (every thread: the server's too), ticks."""
    t0, c0 = time.perf_counter(), time.process_time()
    _, record = runner.run(spec, progress=False, groot2=groot2)
    return time.perf_counter() - t0, time.process_time() - c0, len(record["ticks"]["statuses"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--testbed", default="experiment-a")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--hz", type=float, default=10.0)
    args = ap.parse_args()
    load = os.getloadavg()
    spec = RunSpec(testbed=args.testbed)
    _instrument()
    _walk(spec, None)  # compile and load once
    plain, served, polls = [], [], []
    plain_cpu, served_cpu = [], []
    update_us, reply_us = [], []
    ticks = 0
    for _ in range(args.repeats):
        wall, cpu, ticks = _walk(spec, None)
        plain.append(wall)
        plain_cpu.append(cpu)
        port = _port()
        stop, count = mp.Event(), mp.Value("i", 0)
        client = mp.Process(target=_poll, args=(port, args.hz, stop, count), daemon=True)
        client.start()
        SPENT.update(update_ns=0, reply_ns=0)
        try:
            wall, cpu, ticks = _walk(spec, port)
        finally:
            stop.set()
            client.join(5)
        served.append(wall)
        served_cpu.append(cpu)
        update_us.append(SPENT["update_ns"] / 1e3 / ticks)
        reply_us.append(SPENT["reply_ns"] / 1e3 / ticks)
        polls.append(count.value)
    p, s = statistics.median(plain), statistics.median(served)
    pc, sc = statistics.median(plain_cpu), statistics.median(served_cpu)
    out = {
        "testbed": args.testbed,
        "ticks": ticks,
        "poll_hz": args.hz,
        "polls_answered": polls,
        "baseline_wall_s_median": round(p, 4),
        "served_wall_s_median": round(s, 4),
        "ratio": round(s / p, 4),
        "tick_us_baseline": round(1e6 * p / ticks, 1),
        "tick_overhead_us": round(1e6 * (s - p) / ticks, 1),
        "baseline_cpu_s_median": round(pc, 4),
        "served_cpu_s_median": round(sc, 4),
        "cpu_ratio": round(sc / pc, 4),
        "cpu_overhead_us_per_tick": round(1e6 * (sc - pc) / ticks, 1),
        "update_us_per_tick_median": round(statistics.median(update_us), 2),
        "reply_us_per_tick_median": round(statistics.median(reply_us), 2),
        "direct_share_of_tick": round(
            (statistics.median(update_us) + statistics.median(reply_us)) / (1e6 * p / ticks), 4
        ),
        "machine": machine(load),
    }
    path = write_result("groot2", out)
    print(
        f"{args.testbed}: {ticks} ticks; {1e6 * p / ticks:.0f} µs a tick alone, "
        f"{1e6 * s / ticks:.0f} µs served to a client polling at {args.hz:g} Hz "
        f"({polls} answers): wall ratio {s / p:.3f}; CPU {1e6 * pc / ticks:.0f} -> "
        f"{1e6 * sc / ticks:.0f} µs a tick, ratio {sc / pc:.3f}; in the publisher's code "
        f"{out['update_us_per_tick_median']} µs a tick in the loop + "
        f"{out['reply_us_per_tick_median']} µs in its thread = "
        f"{100 * out['direct_share_of_tick']:.2f} % of the tick -> {path}"
    )


if __name__ == "__main__":
    main()
