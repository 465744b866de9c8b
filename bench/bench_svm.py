"""Bench: the collapse SVM's decision time per probe, against the threshold rule.

Run from the repository root: `python bench/bench_svm.py` -> bench/results/svm.json.

Profiles are real ones: a few probes of each paper surface generated on the kinematic robot
and on PyBullet (`bt_probe.run.probe_generation.Prober`). Each is
decided many times by the shipped SVM (`SVMDetector.decide`: the four features from the
profile, then the pipeline's `predict_proba` on one row: scaling, the SVC's decision value,
the sigmoid) and by `ThresholdDetector.decide` in the same process; the ratio is the SVM's
cost over the rule's. A probe takes seconds of robot time, so either is far below what
matters; benches never assert times.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
from bench_common import write_result

from bt_probe.collapse.dataset import sample_plan
from bt_probe.collapse.profile import ProbeProfile
from bt_probe.collapse.svm import load
from bt_probe.collapse.threshold import ThresholdDetector
from bt_probe.collapse.training import versions
from bt_probe.run.probe_generation import Prober


def profiles(prober: Prober, n: int = 14) -> list[ProbeProfile]:
    """The force/displacement profiles of `n` seeded probes (every paper surface twice)."""
    return [prober.push(p)[0] for p in sample_plan(n, seed=11)]


def per_call_us(fn, items: list, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x in items:
            fn(x)
        times.append(1e6 * (time.perf_counter() - t0) / len(items))
    return times


def main() -> dict:
    kin = profiles(Prober("kinematic"))
    with Prober("pybullet") as pb:
        pyb = profiles(pb)
    profs = kin + pyb
    svm = load()
    rule = ThresholdDetector()
    for p in profs[:3]:
        svm.decide(p)
    t_svm = per_call_us(svm.decide, profs, 30)
    t_rule = per_call_us(rule.decide, profs, 30)
    t_feat = per_call_us(lambda p: p.features(), profs, 30)
    X = svm.select(np.array([p.features() for p in profs]))
    t0 = time.perf_counter()
    for _ in range(20):
        svm.probability(np.repeat(X, 50, axis=0))
    batch_us = 1e6 * (time.perf_counter() - t0) / (20 * 50 * len(X))
    t_svm_pb = per_call_us(svm.decide, pyb, 30)
    res = {
        "profiles": len(profs),
        "profiles_kinematic": len(kin),
        "profiles_pybullet": len(pyb),
        "samples_per_profile_median": statistics.median(len(p) for p in profs),
        "svm_decide_us_median": round(statistics.median(t_svm), 2),
        "svm_decide_us_min": round(min(t_svm), 2),
        "svm_decide_us_median_pybullet_profiles": round(statistics.median(t_svm_pb), 2),
        "features_us_median": round(statistics.median(t_feat), 2),
        "threshold_decide_us_median": round(statistics.median(t_rule), 2),
        "ratio_svm_over_threshold": round(statistics.median(t_svm) / statistics.median(t_rule), 1),
        "svm_batched_us_per_probe": round(batch_us, 3),
        "support_vectors": int(svm.svc.support_vectors_.shape[0]),
        "model": svm.card.get("model", ""),
        "machine": platform.processor() or platform.machine(),
        **versions(),
    }
    write_result("svm", res)
    for k, v in res.items():
        print(f"{k:32s} {v}")
    return res


if __name__ == "__main__":
    main()
