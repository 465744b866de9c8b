"""Posing (Eq. 2-3): move the CoM to a goal by bounded gradient steps within safety limits.

Each step is S = K * Phi/|Phi| when |Phi| > K, else Phi, with

    Phi = G_goal + G_polygon + G_foottip + G_polygonF

The paper gives no closed forms; the potentials here (see docs/posing.md) are:

- G_goal: the negative gradient of 1/2 |goal - c|^2, i.e. goal - c (metres, like S).
- G_polygon: for each edge of the support polygon (SP) with inward normal n and inward
  distance d, k_p * max(0, rho_p - d) * n: a quadratic wall that starts rho_p from the edge.
- G_polygonF: the force-feasible region is a polygon too, because predicted loads are linear
  in the CoM: f_i(c) <= L_i is a half-plane. Its edges repel like the SP's, by
  k_f * max(0, rho_f - d_i) along -grad f_i / |grad f_i|, d_i = (L_i - f_i) / |grad f_i|.
- G_foottip: a radial push away from each force-limited foot tip once its predicted load
  passes a fraction beta of its limit, growing linearly to k_t at the limit.

The potentials shape the path; a guard makes the safety property hold by construction: a step
is taken only if, for every constraint (CoM margin inside the SP, each foot's predicted load
under its reduced limit, each workspace disc), the new point satisfies it or is no worse than
the present one. A rejected step is halved until it passes or becomes negligible (stall).

The iteration itself is compiled (`posing_kernel`); this module holds its inputs and results.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bt_probe.walk.force_model import loaded_gradients, predicted_forces
from bt_probe.walk.geometry import convex_hull


@dataclass(frozen=True)
class PosingLimits:
    """What a posing path must respect: support feet, their force limits, the workspace."""

    feet_xy: np.ndarray
    limits: np.ndarray
    weight: float
    centres: np.ndarray
    radii: np.ndarray
    min_margin: float
    limit_margin: float
    #: Feet that still stand during this manoeuvre but will lift after it (the swing leg):
    #: loads are checked with them standing too, since a foot's share differs either way.
    standing_xy: np.ndarray | None = None
    standing_limits: np.ndarray | None = None

    @property
    def effective_limits(self) -> np.ndarray:
        return self.limits * (1.0 - self.limit_margin)

    def with_standing(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Feet and effective limits of the support feet plus the still-standing ones."""
        if self.standing_xy is None or len(self.standing_xy) == 0:
            return None
        assert self.standing_limits is not None
        feet = np.vstack([self.feet_xy, self.standing_xy])
        limits = np.concatenate([self.limits, self.standing_limits]) * (1.0 - self.limit_margin)
        return feet, limits


@dataclass(frozen=True)
class PosingGains:
    """Gains (dimensionless) and influence distances (m) of the repulsive potentials."""

    polygon: float = 2.0
    polygon_range: float = 0.03
    force: float = 2.0
    force_range: float = 0.03
    foottip: float = 0.02
    foottip_onset: float = 0.85


@dataclass
class PosingPath:
    """The CoM waypoints of one posing manoeuvre, and how it ended."""

    points: np.ndarray
    reached: bool
    reason: str

    @property
    def end(self) -> np.ndarray:
        return self.points[-1]


_REASONS = {0: "reached", 1: "stalled", 2: "max_iter"}


def _edges(feet_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The support polygon's inward unit edge normals (m x 2) and offsets: n . c - offset is
    the inward distance of c from an edge."""
    hull = convex_hull(feet_xy)
    if len(hull) < 3:
        return np.zeros((0, 2)), np.zeros(0)
    d = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([-d[:, 1], d[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, hull)


def _problem(lim: PosingLimits, gains: PosingGains) -> Any:
    """The kernel's flat form of one posing problem."""
    from bt_probe.walk import posing_kernel  # numba loads on first use, not on import

    def flat(a: np.ndarray | None, cols: int = 0) -> np.ndarray:
        shape = (0, cols) if cols else (0,)
        return np.ascontiguousarray(np.zeros(shape) if a is None else a, dtype=float)

    feet = flat(lim.feet_xy, 2)
    both = lim.with_standing()
    both_feet, both_eff = (np.zeros((0, 2)), np.zeros(0)) if both is None else both
    normals, offsets = _edges(feet)
    centres = flat(lim.centres, 2).reshape(-1, 2)
    return posing_kernel.Problem(
        xs=np.ascontiguousarray(feet[:, 0]),
        ys=np.ascontiguousarray(feet[:, 1]),
        feet=feet,
        finite=np.isfinite(np.asarray(lim.limits, dtype=float)),
        eff=flat(lim.effective_limits),
        weight=float(lim.weight),
        disc_x=np.ascontiguousarray(centres[:, 0]),
        disc_y=np.ascontiguousarray(centres[:, 1]),
        radii=flat(lim.radii),
        min_margin=float(lim.min_margin),
        has_both=both is not None,
        both_xs=np.ascontiguousarray(both_feet[:, 0], dtype=float),
        both_ys=np.ascontiguousarray(both_feet[:, 1], dtype=float),
        both_feet=np.ascontiguousarray(both_feet, dtype=float),
        both_finite=np.isfinite(both_eff),
        both_eff=np.ascontiguousarray(both_eff, dtype=float),
        edge_nx=np.ascontiguousarray(normals[:, 0]),
        edge_ny=np.ascontiguousarray(normals[:, 1]),
        edge_off=np.ascontiguousarray(offsets),
        polygon=float(gains.polygon),
        polygon_range=float(gains.polygon_range),
        force=float(gains.force),
        force_range=float(gains.force_range),
        foottip=float(gains.foottip),
        foottip_onset=float(gains.foottip_onset),
    )


class _Answers:
    """The kernel's memo for one problem, and Python's answers to what the kernel asks."""

    def __init__(self, p: Any, lim: PosingLimits) -> None:
        from bt_probe.walk import posing_kernel

        self.kernel = posing_kernel
        self.p, self.lim = p, lim
        n, nb = len(p.xs), len(p.both_xs) if p.has_both else 0
        self.memo = posing_kernel.Memo(
            grad_sets=np.zeros((4, n), dtype=bool),
            grad_vals=np.zeros((4, n, 2)),
            load_keys=np.zeros((4, 3)),
            load_vals=np.zeros((4, max(n, nb))),
            counts=np.zeros(2, dtype=np.int64),
            asked=np.zeros(3),
            asked_set=np.zeros(n, dtype=bool),
        )

    def answer(self, code: int) -> None:
        """Add to the memo what the kernel stopped for (NEED_LOADS or NEED_GRADIENTS)."""
        p = self.p
        if code == self.kernel.NEED_GRADIENTS:
            row = self._row(0, ("grad_sets", "grad_vals"))
            m = self.memo
            m.grad_sets[row] = m.asked_set
            m.grad_vals[row] = loaded_gradients(p.feet, m.asked_set.copy(), p.weight)
        else:
            row = self._row(1, ("load_keys", "load_vals"))
            m = self.memo
            which, cx, cy = m.asked.tolist()
            feet = p.feet if which == 0.0 else p.both_feet
            m.load_keys[row] = m.asked
            m.load_vals[row, : len(feet)] = predicted_forces(np.array([cx, cy]), feet, p.weight)

    def _row(self, kind: int, names: tuple[str, str]) -> int:
        """The next free row of a table, the table doubled first when full."""
        m = self.memo
        row = int(m.counts[kind])
        if row == len(getattr(m, names[0])):
            grown = {
                k: np.concatenate([getattr(m, k), np.zeros_like(getattr(m, k))]) for k in names
            }
            self.memo = m = m._replace(**grown)
        m.counts[kind] += 1
        return row


def violations(c: np.ndarray, lim: PosingLimits) -> np.ndarray:
    """How far each constraint is violated at c (<= 0 means satisfied), in N or m: the CoM
    margin, each support foot's load, each workspace disc, then each load with the
    still-standing feet."""
    answers = _Answers(_problem(lim, PosingGains()), lim)
    p, kernel = answers.p, answers.kernel
    c = np.asarray(c, dtype=float)
    out = np.empty(kernel.violation_count(p))
    sup, both = np.empty(len(p.xs)), np.empty(len(p.both_xs) if p.has_both else 0)
    while not kernel.violations(p, float(c[0]), float(c[1]), answers.memo, out, sup, both):
        answers.answer(kernel.NEED_LOADS)
    return out


def is_safe(c: np.ndarray, lim: PosingLimits, tol: float = 1e-9) -> bool:
    """Whether a CoM position satisfies every posing constraint."""
    return bool(np.all(violations(c, lim) <= tol))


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
    answers = _Answers(_problem(lim, gains or PosingGains()), lim)
    p, kernel = answers.p, answers.kernel
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    args = (float(s[0]), float(s[1]), float(g[0]), float(g[1]), float(step), float(tol))
    points = np.empty((max_iter + 1, 2))
    nv = kernel.violation_count(p)
    while True:
        count, code = kernel.pose_path(p, answers.memo, *args, int(max_iter), nv, points)
        if code not in (kernel.NEED_LOADS, kernel.NEED_GRADIENTS):
            break
        answers.answer(code)
    return PosingPath(points[:count].copy(), code == kernel.REACHED, _REASONS[code])
