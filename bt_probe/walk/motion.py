"""Time-parametrised motions that behaviours sample once per tick (they never block).

Each motion knows its duration from a speed, so the same behaviour walks at the same pace on
every backend; `at(t)` gives the commanded point t seconds after the motion started.
"""

from __future__ import annotations

import bisect

import numpy as np

#: A motion counts as finished this close before its duration (s). Posing paths are whole
#: numbers of posing steps and swings whole centimetres, so many durations are a whole number
#: of control periods; without the tolerance, 1e-15 s of rounding in the clock or the path
#: length decides whether such a motion ends on that tick or one period later.
TIME_TOLERANCE = 1e-9


class PolylineMove:
    """Constant-speed travel along a polyline, with a smooth (smoothstep) start and stop."""

    def __init__(self, points: np.ndarray, speed: float) -> None:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        self.points = pts
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
        self.cumulative = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.cumulative[-1])
        # A smoothstep profile peaks at 1.5x the mean speed: stretch so the peak is `speed`.
        self.duration = 1.5 * self.length / speed if speed > 0 and self.length > 0 else 0.0
        # plain floats for `at`, sampled every tick: the same arithmetic, without numpy's
        # per-call cost on a handful of numbers
        self._cum: list[float] = self.cumulative.tolist()
        self._pts: list[list[float]] = pts.tolist()

    def at(self, t: float) -> np.ndarray:
        """The point reached t seconds after the start (the end point once done)."""
        if self.done(t):
            return self.points[-1].copy()
        u = max(t, 0.0) / self.duration
        s = self.length * (u * u * (3.0 - 2.0 * u))
        cum = self._cum
        i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(cum) - 2)
        span = cum[i + 1] - cum[i]
        w = 0.0 if span <= 0 else (s - cum[i]) / span
        a, b = self._pts[i], self._pts[i + 1]
        return np.array([ai + w * (bi - ai) for ai, bi in zip(a, b, strict=True)])

    def done(self, t: float) -> bool:
        """Whether t seconds after the start is the end (to within `TIME_TOLERANCE`)."""
        return t >= self.duration - TIME_TOLERANCE


def swing_path(start: np.ndarray, end: np.ndarray, height: float) -> np.ndarray:
    """Lift straight up, travel level, lower straight down: no drag, and a vertical touch-down."""
    top = max(start[2], end[2]) + height
    return np.array([start, [start[0], start[1], top], [end[0], end[1], top], end], dtype=float)
