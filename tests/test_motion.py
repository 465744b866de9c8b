"""PolylineMove: the time-parametrised motions behaviours sample once per tick."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from bt_probe.walk.motion import TIME_TOLERANCE, PolylineMove, swing_path

DT = 0.02  # the hexapod's control period (s)


def ticks_to_finish(move: PolylineMove, dt: float, t0: float) -> int:
    """Ticks of a clock that accumulates `dt` from `t0` until the move says done."""
    t, n = t0, 0
    while not move.done(t - t0):
        t += dt
        n += 1
    return n


@given(
    periods=st.integers(min_value=1, max_value=400),
    t0_ticks=st.integers(min_value=0, max_value=20_000),
)
def test_a_whole_number_of_periods_ends_on_that_tick_whatever_the_rounding(
    periods: int, t0_ticks: int
) -> None:
    # the length that takes exactly `periods` periods at 0.05 m/s, computed as a path would
    speed = 0.05
    length = periods * DT * speed / 1.5
    move = PolylineMove(np.array([[0.0, 0.0], [length, 0.0]]), speed)
    t0 = sum([DT] * t0_ticks)  # a clock that has accumulated rounding for a while
    assert abs(move.duration - periods * DT) < 1e-12
    assert ticks_to_finish(move, DT, t0) == periods


def test_a_move_is_not_done_a_real_fraction_of_a_period_early() -> None:
    move = PolylineMove(np.array([[0.0, 0.0], [0.02, 0.0]]), 0.05)
    assert not move.done(move.duration - 1e-6)
    assert move.done(move.duration - 0.5 * TIME_TOLERANCE)


def test_at_follows_the_path_and_stops_at_its_end() -> None:
    path = swing_path(np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.0, 0.0]), 0.03)
    move = PolylineMove(path, 0.2)
    assert move.length == np.float64(0.03 + 0.1 + 0.03)
    np.testing.assert_allclose(move.at(0.0), path[0])
    np.testing.assert_allclose(move.at(move.duration + 1.0), path[-1])
    halfway = move.at(0.5 * move.duration)  # smoothstep is symmetric: half the length
    np.testing.assert_allclose(halfway, [0.05, 0.0, 0.03], atol=1e-12)
    heights = [move.at(t)[2] for t in np.linspace(0.0, move.duration, 50)]
    assert min(heights) >= 0.0 and max(heights) <= 0.03 + 1e-12


def numpy_at(move: PolylineMove, t: float) -> np.ndarray:
    """`at` as it was written in numpy (bt_probe fbef6b0), the oracle for the float version."""
    if move.done(t):
        return move.points[-1].copy()
    u = max(t, 0.0) / move.duration
    s = move.length * (u * u * (3.0 - 2.0 * u))
    i = int(np.searchsorted(move.cumulative, s, side="right")) - 1
    i = min(max(i, 0), len(move.points) - 2)
    span = move.cumulative[i + 1] - move.cumulative[i]
    w = 0.0 if span <= 0 else (s - move.cumulative[i]) / span
    return move.points[i] + w * (move.points[i + 1] - move.points[i])


@given(
    seed=st.integers(min_value=0, max_value=2**32 - 1),
    n=st.integers(min_value=1, max_value=6),
    dim=st.sampled_from([2, 3]),
    repeat=st.booleans(),
)
def test_at_gives_the_numpy_points_to_the_bit(seed: int, n: int, dim: int, repeat: bool) -> None:
    rng = np.random.default_rng(seed)
    points = rng.normal(0.0, 0.1, (n, dim))
    if repeat and n > 2:
        points[1] = points[0]  # a zero-length segment
    move = PolylineMove(points, rng.uniform(0.01, 0.2))
    for t in [0.0, *rng.uniform(0.0, 1.2 * move.duration + 0.05, 12), move.duration]:
        got, want = move.at(t), numpy_at(move, t)
        assert got.shape == want.shape and np.array_equal(got, want), (t, got, want)
