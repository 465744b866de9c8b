"""The compiled posing kernel gives the numbers the numpy posing code gave: the same waypoints
and the same ending, on random crawl stances (test_posing's cases) and on stances where the
first-guess split fails and the kernel must ask Python for the general one.

The waypoints agree to 1e-12 m, not to the last bit: they were bit for bit the same where
this test was written, but with numpy 2.4.6 and numba 0.68.1 on an AMD EPYC they differ by
up to 1.4e-17 m (rounding in the last bit, neither numba's CPU target nor numpy's SIMD
loops)."""

from __future__ import annotations

import numpy as np
import pytest
from posing_oracle import _Edges, _Loads, _violations
from posing_oracle import pose_path as oracle_path
from test_posing import STEP, posing_case

from bt_probe.walk import posing, posing_kernel
from bt_probe.walk.posing import PosingGains, PosingLimits, pose_path, violations

CASES = 300


def _same(lim: PosingLimits, start: np.ndarray, goal: np.ndarray, **kw: object) -> None:
    got = pose_path(start, goal, lim, STEP, **kw)  # type: ignore[arg-type]
    want = oracle_path(start, goal, lim, STEP, **kw)  # type: ignore[arg-type]
    assert (got.reason, got.reached) == (want.reason, want.reached)
    assert got.points.shape == want.points.shape
    np.testing.assert_allclose(got.points, want.points, rtol=0.0, atol=1e-12)


def test_paths_are_the_numpy_paths() -> None:
    rng = np.random.default_rng(20261220)
    reasons = set()
    for _ in range(CASES):
        case = posing_case(rng)
        _same(case.lim, case.start, case.goal)
        reasons.add(pose_path(case.start, case.goal, case.lim, STEP).reason)
    assert reasons == {"reached", "stalled"}


def test_violations_are_the_numpy_violations() -> None:
    rng = np.random.default_rng(7)
    for _ in range(100):
        case = posing_case(rng)
        c = case.start + rng.normal(0.0, 0.05, 2)
        want = _violations(c, case.lim, _Edges.of(case.lim.feet_xy), _Loads(case.lim))
        assert np.array_equal(violations(c, case.lim), want)


@pytest.mark.parametrize("gains", [PosingGains(), PosingGains(force=0.5, foottip=0.1)])
def test_the_general_split_and_new_loaded_sets(gains: PosingGains, monkeypatch) -> None:
    """Starts outside the support polygon, where no non-negative split exists and the first
    guess cannot give one: the kernel has to ask Python for the general split, and for the
    gradients of each new set of loaded feet, and still gives the numpy path."""
    asked: list[int] = []
    answer = posing._Answers.answer

    def counted(self: posing._Answers, code: int) -> None:
        asked.append(code)
        answer(self, code)

    monkeypatch.setattr(posing._Answers, "answer", counted)
    feet = np.array([[0.3, 0.25], [0.0, 0.3], [-0.3, 0.25], [0.3, -0.25], [-0.3, -0.25]])
    lim = PosingLimits(
        feet_xy=feet,
        limits=np.array([40.0, 25.0, np.inf, 30.0, 60.0]),
        weight=93.3,
        centres=np.zeros((5, 2)),
        radii=np.full(5, 0.6),
        min_margin=0.03,
        limit_margin=0.1,
        standing_xy=np.array([[0.0, -0.3]]),
        standing_limits=np.array([35.0]),
    )
    for start, goal in [
        ((0.4, 0.0), (0.0, 0.0)),
        ((0.0, -0.4), (0.1, 0.1)),
        ((0.1, 0.0), (0.5, 0.3)),
    ]:
        _same(lim, np.array(start), np.array(goal), gains=gains)
        want = _violations(np.array(start), lim, _Edges.of(feet), _Loads(lim))
        assert np.array_equal(violations(np.array(start), lim), want)
    assert asked.count(posing_kernel.NEED_LOADS) > 0
    assert asked.count(posing_kernel.NEED_GRADIENTS) > 1
