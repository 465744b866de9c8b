"""Support polygon, workspace circles, allowable region, favourable point, stability margin.

All points are 2D coordinates in the robot's support plane (metres): the XY plane of the body
frame with its z axis along gravity (paper, Sec. IV). The CoM moves within this plane.

- The *support polygon* (SP) is the convex hull of the feet that carry the robot, i.e. all feet
  but the next swing leg, so the robot stays supported if a probed foothold collapses.
- A *workspace circle* W_ci (centre ``c_i = f_i - b_i``, radius the leg's projected reach)
  bounds where the body origin may go while foot ``i`` stays planted.
- The *allowable region* AR = SP ∩ W_c1 ∩ ... ∩ W_cn (paper, Eq. 1) is convex: an intersection
  of convex sets. The *favourable point* is the point of AR nearest to a target (the SP
  centroid, or the probe point), found exactly by enumerating the points where the nearest
  point can lie (see :func:`favourable_point`).

Hot paths (:func:`favourable_point`, :func:`stability_margin`, :func:`in_allowable_region`) use
numpy only; shapely appears in :func:`allowable_region_polygon`, which is for drawing and tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

__all__ = [
    "allowable_region_polygon",
    "convex_hull",
    "favourable_point",
    "in_allowable_region",
    "polygon_centroid",
    "stability_margin",
    "support_polygon",
    "workspace_circles",
]

#: Relative tolerance (times the point set's extent) under which a hull vertex counts as lying
#: on the line through its neighbours and is dropped. Far below any physical length.
HULL_REL_TOL = 1e-13

#: Absolute feasibility tolerance (m) for candidate points in :func:`favourable_point`, scaled
#: up for coordinates larger than 1 m.
_FEAS_TOL = 1e-9


# --------------------------------------------------------------------------------------------
# input checking
# --------------------------------------------------------------------------------------------


def _points2d(points: np.ndarray, name: str) -> np.ndarray:
    """Return ``points`` as a float (n, 2) array, taking x, y of (n, >=2) input."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(f"{name} must be an (n, 2) or (n, 3) array, got shape {arr.shape}")
    arr = arr[:, :2]
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def _point2d(point: np.ndarray, name: str) -> np.ndarray:
    """Return ``point`` as a float (2,) array, taking x, y of a (>=2,) vector."""
    arr = np.asarray(point, dtype=float).reshape(-1)
    if arr.shape[0] < 2:
        raise ValueError(f"{name} must be a 2-vector, got shape {np.shape(point)}")
    x, y = float(arr[0]), float(arr[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite")
    return arr[:2]


def _discs(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (centres (m, 2), radii (m,)) as float arrays, checked for matching lengths."""
    c = np.asarray(centres, dtype=float)
    if c.size == 0:
        c = c.reshape(0, 2)
    c = _points2d(c, "centres")
    r = np.asarray(radii, dtype=float).reshape(-1)
    if r.shape[0] != c.shape[0]:
        raise ValueError(f"radii has {r.shape[0]} entries for {c.shape[0]} centres")
    if r.shape[0] and not (r >= 0.0).all():  # also rejects nan
        raise ValueError("radii must be non-negative")
    return c, r


# --------------------------------------------------------------------------------------------
# polygons
# --------------------------------------------------------------------------------------------


def _hull_list(pts: list[list[float]]) -> list[tuple[float, float]]:
    """Monotone-chain hull of a list of [x, y] points (see :func:`convex_hull`).

    Plain Python: for the handful of feet of a legged robot this beats any vectorised form.
    """
    srt: list[tuple[float, float]] = sorted({(p[0], p[1]) for p in pts})
    if len(srt) <= 1:
        return srt
    xs = [p[0] for p in srt]
    ys = [p[1] for p in srt]
    tol = HULL_REL_TOL * max(xs[-1] - xs[0], max(ys) - min(ys))

    def chain(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for px, py in seq:
            while len(out) >= 2:
                ox, oy = out[-2]
                ax, ay = out[-1]
                bx, by = px - ox, py - oy
                # Keep the middle point only if it lies left of o->p by more than tol
                # (its distance to the line o->p is cross / |o->p|).
                if (ax - ox) * by - (ay - oy) * bx <= tol * math.hypot(bx, by):
                    out.pop()
                else:
                    break
            out.append((px, py))
        return out

    lower = chain(srt)
    upper = chain(srt[::-1])
    return lower[:-1] + upper[:-1]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of a planar point set, as counter-clockwise vertices.

    Andrew's monotone chain. Duplicate points, and points within ``1e-13`` times the set's
    extent of the line through their hull neighbours, are dropped, so consecutive edges of
    the result turn strictly left: the half-plane form used elsewhere in this module then has
    one row per true edge.

    Args:
        points: (n, 2) points (extra columns, e.g. z, are ignored).

    Returns:
        (k, 2) vertices in counter-clockwise order starting at the lexicographically smallest
        point. For degenerate input the result is a degenerate polygon: the 2 extreme points of
        a collinear set, the single point of a set of coincident points, or (0, 2) for no
        points.
    """
    hull = _hull_list(_points2d(points, "points").tolist())
    return np.array(hull, dtype=float).reshape(-1, 2)


def support_polygon(feet_xy: np.ndarray, exclude: Sequence[int] = ()) -> np.ndarray:
    """Support polygon: convex hull of the feet that carry the robot.

    The paper computes the SP without the next swing leg (Sec. IV-A), so that the robot stays
    statically stable while that leg is in the air, and stays supported if the foothold it
    probes collapses.

    Args:
        feet_xy: (n, 2) foot positions in the support plane (x, y of (n, 3) are used).
        exclude: row indices of feet that do not support the robot (the swing leg);
            negative indices count from the end, as in numpy.

    Returns:
        (k, 2) counter-clockwise hull vertices (see :func:`convex_hull`).

    Raises:
        ValueError: if an index in ``exclude`` is out of range.
    """
    feet = _points2d(feet_xy, "feet_xy")
    n = feet.shape[0]
    mask = np.ones(n, dtype=bool)
    for i in exclude:
        if not -n <= int(i) < n:
            raise ValueError(f"exclude index {i} out of range for {n} feet")
        mask[int(i)] = False
    return convex_hull(feet[mask])


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid of a simple polygon (the non-probing steps' CoM goal, Sec. IV-A).

    Shoelace formula (Bourke): ``C = 1/(6A) * sum (v_i + v_{i+1}) * cross(v_i, v_{i+1})``,
    computed about the first vertex to limit round-off.

    Args:
        poly: (k, 2) vertices in order (either orientation).

    Returns:
        (2,) centroid. For a degenerate polygon (fewer than 3 vertices or zero area) the mean
        of the vertices, which is the midpoint of a segment or the point itself.

    Raises:
        ValueError: if ``poly`` has no vertices.
    """
    v = _points2d(poly, "poly")
    if v.shape[0] == 0:
        raise ValueError("polygon_centroid of an empty polygon")
    mean = v.mean(axis=0)
    if v.shape[0] < 3:
        return mean
    o = v[0]
    p = v - o
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    area2 = cross.sum()
    scale = float(np.ptp(v, axis=0).max()) ** 2
    if abs(area2) <= 1e-14 * scale:
        return mean
    return o + ((p + q) * cross[:, None]).sum(axis=0) / (3.0 * area2)


def stability_margin(com: np.ndarray, support: np.ndarray) -> float:
    """Signed distance from the CoM to the boundary of the support polygon.

    The static stability margin the paper reports (mean 15.1 cm): how far the CoM can be pushed
    in the worst direction before the robot tips over. Compiled (`margin_kernel`): the walk
    asks for it every control period.

    Args:
        com: (2,) CoM position in the support plane.
        support: (k, 2) support points in any order; their convex hull is used.

    Returns:
        Positive inside (distance to the nearest edge), zero on the boundary, negative outside
        (minus the distance to the polygon). For a degenerate hull (a segment or a point, which
        has no interior) minus the distance to it; ``-inf`` for no support points.
    """
    from bt_probe.walk import margin_kernel  # numba loads on first use, not on import

    px, py = _point2d(com, "com").tolist()
    pts = _points2d(support, "support")
    xs, ys = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    return float(margin_kernel.margin(px, py, xs, ys, HULL_REL_TOL))


# --------------------------------------------------------------------------------------------
# workspace circles and the allowable region
# --------------------------------------------------------------------------------------------


def workspace_circles(
    feet: np.ndarray, shoulders: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Workspace circles W_ci of the legs (paper, Sec. IV-A): centres ``c_i = f_i - b_i``.

    With the body translated (not rotated) so that its origin sits at ``p``, the shoulder of leg
    ``i`` sits at ``p + b_i``; the planted foot ``f_i`` stays within the leg's projected reach
    ``r_i`` of the shoulder iff ``|f_i - b_i - p| <= r_i``. So the disc (``c_i``, ``r_i``) is
    the set of body-origin (CoM) positions ``p`` for which foot ``i`` stays reachable, with
    ``p`` in the frame ``feet`` are given in.

    Args:
        feet: (n, 2) or (n, 3) foot tips, in a frame aligned with the support plane whose
            origin is the body origin's reference (e.g. the body frame of the current pose).
        shoulders: (n, 2) or (n, 3) body-origin-to-shoulder (coxa joint) vectors in the same
            orientation.
        radii: (n,) projected reach of each leg on the support plane, less a safety margin
            (a scalar is broadcast).

    Returns:
        (centres (n, 2), radii (n,)); only x and y are used.

    Raises:
        ValueError: on mismatched shapes or negative / non-finite radii.
    """
    f = _points2d(feet, "feet")
    b = _points2d(shoulders, "shoulders")
    if f.shape != b.shape:
        raise ValueError(f"feet {f.shape} and shoulders {b.shape} differ in shape")
    r = np.broadcast_to(np.asarray(radii, dtype=float), (f.shape[0],)).copy()
    if not np.all(np.isfinite(r)) or np.any(r < 0.0):
        raise ValueError("workspace radii must be finite and non-negative")
    return f - b, r


class _Scalar(NamedTuple):
    """An allowable-region problem as plain floats, for tests on single points.

    ``edges`` holds (ax, ay, ux, uy), start and unit direction, of each CCW polygon edge
    (k >= 3) or of the segment of a two-point SP (length ``seg_len``); ``discs`` holds
    (cx, cy, r).
    """

    hull: list[tuple[float, float]]
    edges: list[tuple[float, float, float, float]]
    seg_len: float
    discs: list[tuple[float, float, float]]


def _scalar(
    hull: list[tuple[float, float]], centres: list[list[float]], radii: list[float]
) -> _Scalar:
    """Build a :class:`_Scalar` from a hull list and disc lists."""
    k = len(hull)
    if k >= 3:
        pairs = list(zip(hull, hull[1:] + hull[:1], strict=True))
    else:
        pairs = [(hull[0], hull[1])] if k == 2 else []
    edges = []
    seg_len = 0.0
    for (ax, ay), (bx, by) in pairs:
        seg_len = math.hypot(bx - ax, by - ay)
        edges.append((ax, ay, (bx - ax) / seg_len, (by - ay) / seg_len))
    discs = [(cx, cy, r) for (cx, cy), r in zip(centres, radii, strict=True)]
    return _Scalar(hull, edges, seg_len, discs)


def _point_in_region(px: float, py: float, reg: _Scalar, tol: float) -> bool:
    """Whether (px, py) is in hull ∩ discs, every constraint relaxed by ``tol`` (scalar code).

    The point may be up to ``tol`` outside each SP edge line (within ``tol`` of a degenerate
    SP) and up to ``tol`` beyond each circle. Same test as :func:`_feasible`, for one point.
    """
    k = len(reg.hull)
    if k >= 3:
        for ax, ay, ux, uy in reg.edges:
            if ux * (py - ay) - uy * (px - ax) < -tol:  # signed distance, > 0 inside
                return False
    elif k == 2:
        ax, ay, ux, uy = reg.edges[0]
        s = min(max((px - ax) * ux + (py - ay) * uy, 0.0), reg.seg_len)
        if math.hypot(px - ax - s * ux, py - ay - s * uy) > tol:
            return False
    elif k == 1:
        if math.hypot(px - reg.hull[0][0], py - reg.hull[0][1]) > tol:
            return False
    else:
        return False
    return all(math.hypot(px - cx, py - cy) <= r + tol for cx, cy, r in reg.discs)


class _Region(NamedTuple):
    """An allowable-region problem as complex numpy arrays (x + iy), for the hot path.

    The base set is the hull (``k`` vertices ``verts``): a polygon (k >= 3) or a segment
    (k == 2; ``seg`` = (start, edge vector, squared length)). Its edge lines (k for a polygon,
    the segment's one line) are ``{q : Re(normal_c * q) = offset}``, with ``normal_c`` the
    conjugated unit normal (outward for a CCW polygon, whose inside is
    ``Re(normal_c * q) <= offset``) and ``tangent`` the line's unit direction. The ``*_col``
    arrays are column versions, with the tolerance ``tol`` folded in, for :func:`_feasible`.
    """

    k: int
    verts: np.ndarray
    normal_c: np.ndarray
    offset: np.ndarray
    tangent: np.ndarray
    seg: tuple[complex, complex, float]
    centres: np.ndarray
    radii: np.ndarray
    tol: float
    normal_col: np.ndarray
    offset_col: np.ndarray
    centres_col: np.ndarray
    radii_col: np.ndarray


def _tolerance(
    hull: list[tuple[float, float]], centres: list[list[float]], radii: list[float]
) -> float:
    """Feasibility tolerance: ``_FEAS_TOL`` times the coordinate scale (at least 1 m)."""
    scale = max(1.0, max(abs(v) for p in hull for v in p))
    for (x, y), r in zip(centres, radii, strict=True):
        scale = max(scale, abs(x) + r, abs(y) + r)
    return _FEAS_TOL * scale


def _region(
    hull: list[tuple[float, float]], centres: np.ndarray, radii: np.ndarray, tol: float
) -> _Region:
    """Build a :class:`_Region` from a hull list with k >= 2 and discs (complex centres)."""
    k = len(hull)
    verts = np.array(hull, dtype=float).view(np.complex128).ravel()
    if k >= 3:
        start = verts
        edge = np.concatenate((verts[1:], verts[:1])) - verts
        seg = (0j, 0j, 0.0)
    else:
        start = verts[:1]
        edge = verts[1:] - start
        e = complex(edge[0])
        seg = (complex(verts[0]), e, abs(e) ** 2)
    tangent = edge / np.abs(edge)
    # The outward normal of a CCW edge is -i * tangent; its conjugate is i * conj(tangent).
    normal_c = 1j * tangent.conj()
    offset = (normal_c * start).real
    return _Region(
        k,
        verts,
        normal_c,
        offset,
        tangent,
        seg,
        centres,
        radii,
        tol,
        normal_c[:, None],
        (offset + tol)[:, None],
        centres[:, None],
        (radii + tol)[:, None],
    )


def _feasible(q: np.ndarray, reg: _Region) -> np.ndarray:
    """Mask of points q (complex, K) in hull ∩ discs, each constraint relaxed by ``reg.tol``.

    Same test as :func:`_point_in_region`, vectorised over points.
    """
    if reg.k >= 3:
        ok = np.maximum.reduce((reg.normal_col * q).real - reg.offset_col, axis=0) <= 0.0
    elif reg.k == 2:
        a, e, ee = reg.seg
        w = q - a
        s = np.minimum(np.maximum((w * e.conjugate()).real / ee, 0.0), 1.0)
        ok = np.abs(w - s * e) <= reg.tol
    else:  # a single support point
        ok = np.abs(q - reg.verts[0]) <= reg.tol
    if reg.radii.shape[0]:
        ok &= np.maximum.reduce(np.abs(q - reg.centres_col) - reg.radii_col, axis=0) <= 0.0
    return ok


def in_allowable_region(
    point: np.ndarray,
    support: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    tol: float = 1e-9,
) -> bool:
    """Whether a point lies in AR = hull(support) ∩ discs(centres, radii) (paper, Eq. 1).

    Args:
        point: (2,) candidate CoM position.
        support: (k, 2) support points, any order.
        centres: (m, 2) workspace circle centres (m may be 0).
        radii: (m,) workspace circle radii.
        tol: slack (m) allowed on every constraint: the point may be up to ``tol`` outside an
            SP edge line (or from a degenerate SP) and up to ``tol`` beyond a circle.

    Returns:
        True if every constraint holds within ``tol``; False for an empty support.
    """
    px, py = _point2d(point, "point").tolist()
    hull = _hull_list(_points2d(support, "support").tolist())
    c, r = _discs(centres, radii)
    return _point_in_region(px, py, _scalar(hull, c.tolist(), r.tolist()), tol)


def _single_projection(
    tx: float, ty: float, reg: _Scalar, tol: float
) -> tuple[float, float] | None:
    """Stage 1 of :func:`favourable_point`: a feasible projection on one constraint set.

    Projects the target (known to lie outside AR) on each constraint set it violates: each
    disc, each edge half-plane of a polygon SP, or the segment of a two-point SP. The first
    projection that satisfies every constraint (within ``tol``) is the nearest point of AR,
    since it minimises the distance over a superset of AR; None if there is none.
    """
    if len(reg.hull) >= 3:
        for ax, ay, ux, uy in reg.edges:
            slack = ux * (ty - ay) - uy * (tx - ax)  # signed distance, > 0 inside
            if slack < 0.0:
                # Move by -slack along the inward normal (-uy, ux).
                px, py = tx + slack * uy, ty - slack * ux
                if _point_in_region(px, py, reg, tol):
                    return px, py
    else:
        ax, ay, ux, uy = reg.edges[0]
        s = min(max((tx - ax) * ux + (ty - ay) * uy, 0.0), reg.seg_len)
        px, py = ax + s * ux, ay + s * uy
        if _point_in_region(px, py, reg, tol):
            return px, py
    for cx, cy, r in reg.discs:
        d = math.hypot(tx - cx, ty - cy)
        if d > r:
            px, py = cx + (tx - cx) * (r / d), cy + (ty - cy) * (r / d)
            if _point_in_region(px, py, reg, tol):
                return px, py
    return None


@lru_cache(maxsize=32)
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays (i, j) of all pairs i < j among m discs."""
    i, j = np.triu_indices(m, 1)
    return i, j


def _nearest(q: np.ndarray, ok: np.ndarray, t: complex) -> np.ndarray | None:
    """The feasible point of q nearest to t as a (2,) array, or None if none is feasible."""
    dist = np.where(ok, np.abs(q - t), np.inf)
    best = int(dist.argmin())
    if not ok[best]:
        return None
    return np.array((q[best].real, q[best].imag))


def favourable_point(
    target: np.ndarray, support: np.ndarray, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray | None:
    """Point of the allowable region nearest to a target (paper, Sec. IV-A).

    AR = hull(support) ∩ discs(centres, radii) is convex, so the nearest point ``p*`` is unique.
    Implemented: an exhaustive candidate enumeration in two stages, which covers the paper's
    cases A (nearest point on a circle), B (circle-circle intersections) and C (on a clipping
    SP edge) and more:

    0. the target itself: returned unchanged (a copy) if it lies in AR;
    1. the projections of the target on each single constraint set: each disc, each SP edge's
       half-plane (the segment itself for a two-point SP). If any is feasible it is ``p*``,
       because it minimises the distance over a superset of AR and lies in AR;
    2. otherwise ``p*`` lies on two constraint boundaries at once (were only one tight, AR
       would coincide with that convex set near ``p*``, so ``p*``, a local and hence global
       minimiser over it, would be its projection from stage 1): two circles, a circle and an
       edge, or two edges, which in a strictly convex polygon (collinear vertices are dropped)
       meet only at a vertex. So the candidates are the SP vertices and all circle-circle and
       circle-edge-line intersection points (identical circles count as one constraint; their
       pair gives nan and drops out), and ``p*`` is the nearest feasible one.

    "Feasible" means every constraint holds within ``1e-9`` m (scaled up for coordinates
    beyond 1 m), so a result may sit that far outside AR. AR is empty iff no candidate is
    feasible; two cheap tests (two disjoint discs, before stage 1; a disc wholly outside an
    edge's half-plane, before stage 2) return None early for most empty regions.

    The paper's staged order (case B's best if case A found nothing, before looking at C) can
    return a lens corner when a point on an SP edge is nearer; taking the nearest over all
    corner candidates cannot. Near a tangency (two discs that barely touch) the answer is only
    as well conditioned as the problem.

    A degenerate support (a segment or a point, e.g. two support feet) works the same way with
    the segment or the point as the base set; zero-radius discs reduce to their centre. An
    empty support gives None. Stage 1 (at most k + m projections, returning at the first
    feasible one) is scalar code, faster than numpy at these sizes; stage 2's O((k + m)^2)
    corner candidates are computed and tested at once with complex numpy arrays (x + iy),
    with no Python loop over candidates or pairs.

    Args:
        target: (2,) point to approach (the SP centroid, or the probe point).
        support: (k, 2) support feet, any order (the hull is taken).
        centres: (m, 2) workspace circle centres, see :func:`workspace_circles`.
        radii: (m,) workspace circle radii (>= 0).

    Returns:
        (2,) nearest point of AR (a copy of ``target`` if it is already in AR), or None when AR
        is empty.
    """
    t2 = _point2d(target, "target")
    tx, ty = t2.tolist()
    hull = _hull_list(_points2d(support, "support").tolist())
    if not hull:
        return None
    c, r = _discs(centres, radii)
    cl, rl = c.tolist(), r.tolist()
    tol = _tolerance(hull, cl, rl)
    sreg = _scalar(hull, cl, rl)
    if _point_in_region(tx, ty, sreg, tol):
        return t2.copy()
    if len(hull) == 1:
        # AR is the single support point, if every disc holds it.
        px, py = hull[0]
        return np.array(hull[0]) if _point_in_region(px, py, sreg, tol) else None

    # Quick emptiness test, on quantities stage 2 needs anyway: two discs disjoint even when
    # relaxed by tol. It catches most empty regions in practice.
    m = r.shape[0]
    cz = np.ascontiguousarray(c).view(np.complex128).ravel()
    if m >= 2:
        i, j = _pairs(m)
        ci = cz[i]
        u = cz[j] - ci
        d2 = (u * u.conj()).real
        if (d2 > (r[i] + r[j] + 2.0 * tol) ** 2).any():
            return None

    # Stage 1, in scalar code: for the dozen constraints of a legged robot this beats numpy.
    proj = _single_projection(tx, ty, sreg, tol)
    if proj is not None:
        return np.array(proj)

    t = complex(tx, ty)
    reg = _region(hull, cz, r, tol)
    with np.errstate(divide="ignore", invalid="ignore"):
        if m:
            # Second quick test: a disc wholly outside an edge's half-plane (off the line of a
            # two-point SP), even with both relaxed by tol.
            delta = (reg.normal_c * cz[:, None]).real - reg.offset  # (m, lines), + outward
            gap = delta if reg.k >= 3 else np.abs(delta)
            if (gap > (r + 2.0 * tol)[:, None]).any():
                return None

        # Stage 2: points where two constraint boundaries meet.
        parts = [reg.verts]
        r2 = r * r
        if m >= 2:
            along = 0.5 + (r2[i] - r2[j]) / (2.0 * d2)  # chord midpoint, as a fraction of u
            # Intersections ci + u * (along +/- i h), h the half chord over |u|; coincident
            # centres give nan, which fails the feasibility test.
            w = along + 1j * np.sqrt(np.maximum(r2[i] / d2 - along * along, 0.0))
            parts += [ci + u * w, ci + u * w.conj()]
        if m:
            # Circle-line intersections: the foot of the centre on the line +/- the half chord.
            foot = cz[:, None] - delta * reg.normal_c.conj()
            chord = np.sqrt(np.maximum(r2[:, None] - delta * delta, 0.0)) * reg.tangent
            parts += [(foot + chord).ravel(), (foot - chord).ravel()]
        corners = np.concatenate(parts)
        ok = _feasible(corners, reg)
    return _nearest(corners, ok, t)


def allowable_region_polygon(
    support: np.ndarray, centres: np.ndarray, radii: np.ndarray, segments: int = 64
) -> BaseGeometry:
    """Shapely approximation of AR = hull(support) ∩ discs, for drawing and tests.

    Each disc becomes the regular ``segments``-gon inscribed in its circle, so the result is a
    subset of the true AR (its boundary is within ``r (1 - cos(pi / segments))`` of it); pass
    ``radii / cos(pi / segments)`` for a superset.

    Args:
        support: (k, 2) support points, any order.
        centres: (m, 2) workspace circle centres.
        radii: (m,) radii; a zero radius gives the centre point.
        segments: vertices per circle (>= 3).

    Returns:
        A Polygon for a proper SP (possibly empty); for a degenerate SP the intersection of the
        segment (LineString) or Point with the discs, possibly empty.
    """
    if segments < 3:
        raise ValueError("segments must be at least 3")
    hull = convex_hull(support)
    c, r = _discs(centres, radii)
    k = hull.shape[0]
    geom: BaseGeometry
    if k == 0:
        return Polygon()
    if k >= 3:
        geom = Polygon(hull)
    elif k == 2:
        geom = LineString(hull)
    else:
        geom = Point(hull[0])
    ang = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.stack((np.cos(ang), np.sin(ang)), axis=1)
    for ci, ri in zip(c, r, strict=True):
        disc = Point(ci) if ri == 0.0 else Polygon(ci + ri * ring)
        geom = geom.intersection(disc)
        if geom.is_empty:
            break
    return geom
