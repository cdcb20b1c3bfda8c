"""No-fit polygons of non-convex polygons with holes (DESIGN §4).

NFP(A, B) = A ⊕ (−B): the translations of B's reference point (its input origin) at which B
overlaps A. Its boundary is where B touches A; its holes are pockets where B fits inside a hole
of A without touching.

Method (measured the fastest exact route here: ~8x fewer Clipper edges than a convex-piece
decomposition of coastline outlines, whose zig-zags make ~r pieces): the full convolution of
A's rings with −B (Guibas, Ramshaw & Stolfi: every edge of one ring at every vertex of the other
whose turn sweeps the edge's direction, backwards at reflex vertices), chained into closed
cycles in numba, then ONE Clipper union with the positive fill rule. Degenerate inputs whose
cycles cannot be chained fall back to convolving with convex pieces of B (always exact, slower).
Holes of the moving polygon are handled by symmetry: NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pyclipper
import shapely

from .decompose import convex_pieces
from .geometry import Ring, from_clipper, rotate, signed_area, to_clipper
from .verify import pair_problem


@numba.njit(cache=True)
def _support_index(rel_q, theta, base):
    rel = (theta - base) % (2 * math.pi)
    return np.searchsorted(rel_q, rel) % rel_q.shape[0]


@numba.njit(cache=True)
def convolution_cycle(ring, q):
    """Convolution of a closed ring (any orientation, any shape) with a convex CCW polygon q."""
    n, m = ring.shape[0], q.shape[0]
    qe = np.empty(m)
    for k in range(m):
        qe[k] = math.atan2(q[(k + 1) % m, 1] - q[k, 1], q[(k + 1) % m, 0] - q[k, 0])
    base = qe[0]
    rel_q = (qe - base) % (2 * math.pi)
    rel_q[0] = 0.0
    theta = np.empty(n)
    for i in range(n):
        theta[i] = math.atan2(ring[(i + 1) % n, 1] - ring[i, 1], ring[(i + 1) % n, 0] - ring[i, 0])
    sup = np.empty(n, dtype=np.int64)
    for i in range(n):
        sup[i] = _support_index(rel_q, theta[i], base)
    # count the points first so the output is one allocation
    total = 0
    steps = np.empty(n, dtype=np.int64)
    for i in range(n):
        j = (i + 1) % n
        turn = (theta[j] - theta[i] + math.pi) % (2 * math.pi) - math.pi
        if turn >= 0:
            steps[i] = (sup[j] - sup[i]) % m
        else:
            steps[i] = -((sup[i] - sup[j]) % m)
        total += 2 + abs(steps[i]) - 1 if steps[i] != 0 else 2
    out = np.empty((total, 2))
    c = 0
    for i in range(n):
        j = (i + 1) % n
        k = sup[i]
        out[c, 0] = ring[i, 0] + q[k, 0]
        out[c, 1] = ring[i, 1] + q[k, 1]
        out[c + 1, 0] = ring[j, 0] + q[k, 0]
        out[c + 1, 1] = ring[j, 1] + q[k, 1]
        c += 2
        s = steps[i]
        d = 1 if s > 0 else -1
        for _ in range(abs(s) - 1):
            k = (k + d) % m
            out[c, 0] = ring[j, 0] + q[k, 0]
            out[c, 1] = ring[j, 1] + q[k, 1]
            c += 1
    return out[:c]



@numba.njit(cache=True)
def _directions(ring):
    n = ring.shape[0]
    th = np.empty(n)
    for i in range(n):
        j = (i + 1) % n
        th[i] = math.atan2(ring[j, 1] - ring[i, 1], ring[j, 0] - ring[i, 0])
    return th

@numba.njit(cache=True)
def _in_sweep(phi, alpha, turn, closed_end):
    """Is direction phi swept when turning from alpha by `turn` (signed)?  closed_end: the sweep
    is (alpha, alpha+turn]; otherwise [alpha, alpha+turn)."""
    two_pi = 2 * math.pi
    if turn > 0:
        d = (phi - alpha) % two_pi
        if closed_end:
            return d > 0 and d <= turn
        return d < turn
    else:
        d = (alpha - phi) % two_pi
        if closed_end:
            return d > 0 and d <= -turn
        return d < -turn

@numba.njit(cache=True)
def convolution(P, Q):
    """Full convolution of two closed rings; returns (points, cycle_starts) or an empty start
    array when the segments could not be chained."""
    n, m = P.shape[0], Q.shape[0]
    tp, tq = _directions(P), _directions(Q)
    turn_p = np.empty(n); turn_q = np.empty(m)
    for i in range(n):
        turn_p[i] = (tp[i] - tp[i - 1] + math.pi) % (2 * math.pi) - math.pi
    for j in range(m):
        turn_q[j] = (tq[j] - tq[j - 1] + math.pi) % (2 * math.pi) - math.pi
    # segments: from node a to node b, node = i*m + j; at most one of each type per (i, j)
    src = np.empty(2 * n * m, np.int64)
    dst = np.empty(2 * n * m, np.int64)
    cnt = 0
    for j in range(m):          # type 1: edge i of P at vertex j of Q
        for i in range(n):
            if _in_sweep(tp[i], tq[j - 1], turn_q[j], True):
                a, b = i * m + j, ((i + 1) % n) * m + j
                src[cnt], dst[cnt] = (a, b) if turn_q[j] > 0 else (b, a)
                cnt += 1
    for i in range(n):          # type 2: edge j of Q at vertex i of P
        for j in range(m):
            if _in_sweep(tq[j], tp[i - 1], turn_p[i], False):
                a, b = i * m + j, i * m + (j + 1) % m
                src[cnt], dst[cnt] = (a, b) if turn_p[i] > 0 else (b, a)
                cnt += 1
    src = src[:cnt]; dst = dst[:cnt]
    order = np.argsort(src)
    s_sorted = src[order]
    used = np.zeros(cnt, np.bool_)
    pts = np.empty((cnt, 2))
    starts = np.empty(cnt + 1, np.int64)
    ncyc = 0; c = 0
    for e0 in range(cnt):
        if used[e0]:
            continue
        starts[ncyc] = c; ncyc += 1
        e = e0
        while True:
            used[e] = True
            node = src[e]
            pts[c, 0] = P[node // m, 0] + Q[node % m, 0]
            pts[c, 1] = P[node // m, 1] + Q[node % m, 1]
            c += 1
            target = dst[e]
            if target == src[e0]:  # back at the cycle's first node
                break
            lo = np.searchsorted(s_sorted, target)
            nxt = -1
            k = lo
            while k < cnt and s_sorted[k] == target:
                if not used[order[k]]:
                    nxt = order[k]; break
                k += 1
            if nxt < 0:
                return pts[:0], starts[:0]
            e = nxt
    starts[ncyc] = c
    return pts[:c], starts[:ncyc + 1]


class Shape:
    """A collision shape prepared for no-fit polygons: its rings (outline CCW, holes CW); the
    convex pieces of its filled outline are made on first need (degenerate fallback)."""

    __slots__ = ("rings", "_pieces")

    def __init__(self, rings: list[Ring]):
        self.rings = [np.ascontiguousarray(r, dtype=np.float64) for r in rings]
        self._pieces: list[Ring] | None = None

    @property
    def has_holes(self) -> bool:
        return len(self.rings) > 1

    @property
    def pieces(self) -> list[Ring]:
        if self._pieces is None:
            self._pieces = [np.ascontiguousarray(p) for p in convex_pieces(self.rings[0])]
        return self._pieces

    def rotated(self, degrees: float) -> "Shape":
        return Shape([rotate(r, degrees) for r in self.rings])


def _clip(subject: list[np.ndarray], clip: list[np.ndarray], op: int, fill: int, scale: float) -> list[Ring]:
    pc = pyclipper.Pyclipper()
    pc.AddPaths([to_clipper(c, scale) for c in subject], pyclipper.PT_SUBJECT, True)
    if clip:
        pc.AddPaths([to_clipper(c, scale) for c in clip], pyclipper.PT_CLIP, True)
    return [from_clipper(p, scale) for p in pc.Execute(op, fill, fill)]


def _sum_cycles(a: Shape, b: Shape) -> list[np.ndarray]:
    """Closed cycles whose positive-winding region is A ⊕ (−fill B).

    The winding number of the convolution of two tracings at x is the Euler characteristic of
    A ∩ (B + x); components of the intersection of simply connected plane sets are simply
    connected, so it is positive exactly on the Minkowski sum, except where B + x swallows a
    hole of A whole: the cycles h − B for one vertex h of each hole cover those.
    """
    neg_b = np.ascontiguousarray(-b.rings[0])
    cycles: list[np.ndarray] = []
    for ring in a.rings:
        pts, starts = convolution(ring, neg_b)
        if len(starts) == 0:  # degenerate parallel edges broke the chaining: exact slow path
            cycles += [convolution_cycle(ring, np.ascontiguousarray(-p)) for p in b.pieces]
        else:
            cycles += [pts[starts[k]:starts[k + 1]] for k in range(len(starts) - 1)]
    cycles += [hole[0] + neg_b for hole in a.rings[1:]]
    return cycles


def _true_pockets(rings: list[Ring], a: Shape, b: Shape) -> list[Ring]:
    """Drop holes that are not free placements. Real pockets exist (B trapped in a closed-off
    cavity of A, or inside a hole of A), but nearly coincident convolution edges of opposite
    direction can round to zero-winding slivers inside the sum: test one interior point of each
    hole exactly."""
    out = []
    for r in rings:
        if signed_area(r) < 0:
            hole = shapely.Polygon(r).buffer(0)
            if hole.is_empty:
                continue
            p = np.asarray(hole.representative_point().coords[0])
            if pair_problem(a.rings, [x + p for x in b.rings], 0.0, 0.0) is not None:
                continue
        out.append(r)
    return out


def no_fit_polygon(a: Shape, b: Shape, scale: float) -> list[Ring]:
    """NFP(A fixed, B moving) as rings: outlines CCW, pocket holes CW. `scale` maps lengths to
    Clipper's integer grid."""
    n1 = _clip(_sum_cycles(a, b), [], pyclipper.CT_UNION, pyclipper.PFT_POSITIVE, scale)
    if b.has_holes:
        # A may also sit inside a hole of B: NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
        n2 = _clip(_sum_cycles(b, a), [], pyclipper.CT_UNION, pyclipper.PFT_POSITIVE, scale)
        n1 = _clip(n1, [-r for r in n2], pyclipper.CT_INTERSECTION, pyclipper.PFT_NONZERO, scale)
    return _true_pockets(n1, a, b)
