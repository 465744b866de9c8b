"""Posing as it was in numpy before posing_kernel (bt_probe fbef6b0), the oracle that
tests/test_posing_kernel.py holds the kernel to, bit for bit. One change: an edge's distance
is computed in two roundings, as the kernel does."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_probe.walk.force_model import force_gradients, predicted_forces
from bt_probe.walk.geometry import convex_hull
from bt_probe.walk.posing import PosingGains, PosingLimits, PosingPath

_PATIENCE = 50
_MIN_STEP = 1e-6


@dataclass(frozen=True)
class _Edges:
    normals: np.ndarray  # inward unit normals (m x 2)
    offsets: np.ndarray  # n . c - offset = inward distance

    @classmethod
    def of(cls, feet_xy: np.ndarray) -> _Edges:
        hull = convex_hull(feet_xy)
        if len(hull) < 3:
            return cls(np.zeros((0, 2)), np.zeros(0))
        d = np.roll(hull, -1, axis=0) - hull
        normals = np.column_stack([-d[:, 1], d[:, 0]])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        return cls(normals, np.einsum("ij,ij->i", normals, hull))

    def distances(self, c: np.ndarray) -> np.ndarray:
        # two roundings, as the kernel (numpy's matrix-vector product fuses one)
        return self.normals[:, 0] * c[0] + self.normals[:, 1] * c[1] - self.offsets

    def margin(self, c: np.ndarray) -> float:
        return float(self.distances(c).min()) if len(self.offsets) else -np.inf


class _Loads:
    """Predicted loads at CoM positions for one `PosingLimits`, each position's computed once
    (a posing path asks for the same points again and again: its gradient, its constraint
    checks and its segment checks all start from the present point)."""

    def __init__(self, lim: PosingLimits) -> None:
        self.lim = lim
        self.both = lim.with_standing()
        self._support: dict[bytes, np.ndarray] = {}
        self._all: dict[bytes, np.ndarray] = {}
        self._gradients: dict[bytes, np.ndarray] = {}

    def support(self, c: np.ndarray) -> np.ndarray:
        key = c.tobytes()
        if key not in self._support:
            self._support[key] = predicted_forces(c, self.lim.feet_xy, self.lim.weight)
        return self._support[key]

    def with_standing(self, c: np.ndarray) -> np.ndarray:
        assert self.both is not None
        key = c.tobytes()
        if key not in self._all:
            self._all[key] = predicted_forces(c, self.both[0], self.lim.weight)
        return self._all[key]

    def gradients(self, c: np.ndarray) -> np.ndarray:
        key = c.tobytes()
        if key not in self._gradients:
            self._gradients[key] = force_gradients(c, self.lim.feet_xy, self.lim.weight)
        return self._gradients[key]


def _violations(
    c: np.ndarray, lim: PosingLimits, edges: _Edges, loads: _Loads | None = None
) -> np.ndarray:
    """How far each constraint is violated at c (<= 0 means satisfied), in N or m."""
    loads = loads or _Loads(lim)
    margin_v = lim.min_margin - edges.margin(c)
    with np.errstate(invalid="ignore"):
        force_v = np.where(np.isfinite(lim.limits), loads.support(c) - lim.effective_limits, -1.0)
    disc_v = np.linalg.norm(lim.centres - c, axis=1) - lim.radii if len(lim.radii) else []
    parts = [[margin_v], force_v, disc_v]
    if loads.both is not None:
        limits = loads.both[1]
        with np.errstate(invalid="ignore"):
            parts.append(np.where(np.isfinite(limits), loads.with_standing(c) - limits, -1.0))
    return np.concatenate(parts)


def _loaded_sets(c: np.ndarray, loads: _Loads) -> tuple[bytes, bytes]:
    """Which feet carry load at c, with and without the still-standing feet."""
    a = loads.support(c) > 0.0
    b = loads.with_standing(c) > 0.0 if loads.both is not None else a
    return a.tobytes(), b.tobytes()


def _segment_safe(
    a: np.ndarray,
    b: np.ndarray,
    va: np.ndarray,
    vb: np.ndarray,
    lim: PosingLimits,
    edges: _Edges,
    loads: _Loads,
    depth: int = 0,
) -> bool:
    """Whether the whole straight segment a-b keeps every constraint satisfied or no worse.

    The margin and the discs are convex, so their ends decide. Loads are linear in the CoM
    while the same feet stay loaded; where a foot unloads part-way the load of another can
    peak inside the segment, so such a segment is split until each piece keeps its set.
    """
    if _loaded_sets(a, loads) == _loaded_sets(b, loads) or depth >= 12:
        return True
    mid = 0.5 * (a + b)
    vm = _violations(mid, lim, edges, loads)
    bound = np.maximum(va, vb)
    if not np.all((vm <= 1e-12) | (vm <= bound + 1e-12)):
        return False
    return _segment_safe(a, mid, va, vm, lim, edges, loads, depth + 1) and _segment_safe(
        mid, b, vm, vb, lim, edges, loads, depth + 1
    )


def gradient(
    c: np.ndarray,
    goal: np.ndarray,
    lim: PosingLimits,
    gains: PosingGains,
    edges: _Edges,
    memo: _Loads | None = None,
) -> np.ndarray:
    """Phi at c: the sum of the four potentials' negative gradients."""
    memo = memo or _Loads(lim)
    phi = goal - c
    if len(edges.offsets):
        push = np.maximum(0.0, gains.polygon_range + lim.min_margin - edges.distances(c))
        phi = phi + gains.polygon * (push[:, None] * edges.normals).sum(axis=0)
    limited = np.isfinite(lim.limits)
    if limited.any():
        loads = memo.support(c)
        grads = memo.gradients(c)
        eff = lim.effective_limits
        for i in np.flatnonzero(limited):
            g = grads[i]
            gn = float(np.linalg.norm(g))
            if gn > 1e-12:
                d = (eff[i] - loads[i]) / gn
                phi = phi - gains.force * max(0.0, gains.force_range - d) * g / gn
            frac = loads[i] / eff[i] if eff[i] > 0 else np.inf
            if frac > gains.foottip_onset:
                away = c - lim.feet_xy[i]
                dist = float(np.linalg.norm(away))
                if dist > 1e-9:
                    level = min(1.0, (frac - gains.foottip_onset) / (1.0 - gains.foottip_onset))
                    phi = phi + gains.foottip * level * away / dist
    return phi


def pose_path(
    start: np.ndarray,
    goal: np.ndarray,
    lim: PosingLimits,
    step: float,
    gains: PosingGains | None = None,
    tol: float = 1e-3,
    max_iter: int = 4000,
) -> PosingPath:
    """CoM waypoints from `start` towards `goal`, each step at most `step` (the K of Eq. 2).

    Stops when the goal is within `tol`, or when no safe step makes progress (the goal lies
    beyond a constraint: the path ends as close as is safe).
    """
    gains = gains or PosingGains()
    edges = _Edges.of(lim.feet_xy)
    memo = _Loads(lim)
    c = np.asarray(start, dtype=float).copy()
    goal = np.asarray(goal, dtype=float)
    points = [c.copy()]
    viol = _violations(c, lim, edges, memo)
    k = step
    previous = np.zeros(2)
    best, since_best = float(np.linalg.norm(goal - c)), 0
    for _ in range(max_iter):
        distance = float(np.linalg.norm(goal - c))
        if distance <= tol:
            return PosingPath(np.array(points), True, "reached")
        if distance < best - 1e-6:
            best, since_best = distance, 0
        else:
            since_best += 1
            if since_best > _PATIENCE:
                return PosingPath(np.array(points), False, "stalled")
        phi = gradient(c, goal, lim, gains, edges, memo)
        norm = float(np.linalg.norm(phi))
        s = phi * (k / norm) if norm > k else phi
        if s @ previous < 0.0:
            # Attraction and a repulsion fighting across a wall: shrink K instead of zigzagging.
            k *= 0.5
            s *= 0.5
        accepted = False
        for _halving in range(12):
            if np.linalg.norm(s) < _MIN_STEP:
                break
            cand = c + s
            cand_viol = _violations(cand, lim, edges, memo)
            ok = np.all((cand_viol <= 1e-12) | (cand_viol <= viol + 1e-12))
            if ok and _segment_safe(c, cand, viol, cand_viol, lim, edges, memo):
                accepted = True
                break
            s = s * 0.5
        if not accepted:
            return PosingPath(np.array(points), False, "stalled")
        c, viol, previous = cand, cand_viol, s
        points.append(c.copy())
    return PosingPath(np.array(points), False, "max_iter")
