"""No-fit polygons of non-convex polygons with holes (DESIGN §4).

NFP(A, B) = A ⊕ (−B): the translations of B's reference point (its input origin) at which B
overlaps A. Its boundary is where B touches A; its holes are pockets where B fits inside a hole
of A without touching.

Method (measured the fastest exact route here, scripts/bench_engine.py): the full convolution of
A's rings with −B (Guibas, Ramshaw & Stolfi: every edge of one ring at every vertex of the other
whose turn sweeps the edge's direction, backwards at reflex vertices), chained into closed
cycles in numba, whose positive-winding region is the sum; Clipper2's union (via manifold3d)
extracts it. The union's cost is dominated by the convolution's self-crossings, so the longer
outline is first cut into a few slabs and the slabs' sums are united (the sum distributes over
union): ~2.5x faster than one union on coastline outlines; a convex-piece decomposition is the
far end of that trade and loses (~8x more edges: coastline zig-zags make ~r pieces). Degenerate
inputs whose cycles cannot be chained fall back to convolving with convex pieces of B (always
exact, slower). Holes of the moving polygon are handled by symmetry:
NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import shapely
from manifold3d import CrossSection, OpType

from .constants import MAX_SLABS, SLAB_DEGREES, SLAB_VERTICES
from .decompose import convex_pieces
from .geometry import Ring, region, region_rings, rotate, signed_area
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
def _turn(a, b):
    """Signed turn from direction a to direction b, in (-pi, pi]; 0 only when a == b."""
    turn = (b - a + math.pi) % (2 * math.pi) - math.pi
    return b - a if turn == 0 else turn   # a tiny turn lost to rounding keeps its sign


@numba.njit(cache=True)
def _swept(sorted_dirs, a, b, turn, lo_closed):
    """Index ranges [s0, e0) and [s1, e1) of `sorted_dirs` (ascending, in [-pi, pi]) that the
    turn from direction a to direction b sweeps: the arc that runs ccw from lo to hi (lo = a
    for a left turn, b for a right one), [lo, hi) when `lo_closed`, else (lo, hi]. Ties are
    decided by comparing the atan2 values themselves, as if one ring's directions were turned
    by +epsilon (its edges count at the arcs they start, the other's at the arcs they end), so
    parallel edges still give an Eulerian segment graph."""
    lo, hi = (a, b) if turn > 0 else (b, a)
    if lo_closed:
        s = np.searchsorted(sorted_dirs, lo, side="left")
        e = np.searchsorted(sorted_dirs, hi, side="left")
    else:
        s = np.searchsorted(sorted_dirs, lo, side="right")
        e = np.searchsorted(sorted_dirs, hi, side="right")
    if lo <= hi:
        return s, e, 0, 0
    return s, sorted_dirs.shape[0], 0, e               # the arc wraps past pi


@numba.njit(cache=True)
def convolution(P, Q):
    """Full convolution of two closed rings; returns (points, cycle_starts) or an empty start
    array when the segments could not be chained."""
    n, m = P.shape[0], Q.shape[0]
    tp, tq = _directions(P), _directions(Q)
    order_p, order_q = np.argsort(tp), np.argsort(tq)
    sp, sq = tp[order_p], tq[order_q]
    # segments: from node a to node b, node = i*m + j; at most one of each type per (i, j)
    src = np.empty(2 * n * m, np.int64)
    dst = np.empty(2 * n * m, np.int64)
    cnt = 0
    for kind in range(2):       # 0: edges of P at the vertices of Q; 1: edges of Q at those of P
        dirs, other_sorted, other_order = (tq, sp, order_p) if kind == 0 else (tp, sq, order_q)
        for v in range(dirs.shape[0]):
            turn = _turn(dirs[v - 1], dirs[v])
            if turn == 0:
                continue
            s0, e0, s1, e1 = _swept(other_sorted, dirs[v - 1], dirs[v], turn, kind == 0)
            for k in range(e0 - s0 + e1 - s1):
                e = other_order[s0 + k if k < e0 - s0 else s1 + k - (e0 - s0)]
                if kind == 0:   # edge e of P at vertex v of Q
                    a, b = e * m + v, ((e + 1) % n) * m + v
                else:           # edge e of Q at vertex v of P
                    a, b = v * m + e, v * m + (e + 1) % m
                src[cnt], dst[cnt] = (a, b) if turn > 0 else (b, a)
                cnt += 1
    # out-edges of every node, grouped (counting sort: nodes are dense, at most n*m)
    first = np.zeros(n * m + 1, np.int64)
    for e in range(cnt):
        first[src[e] + 1] += 1
    for v in range(n * m):
        first[v + 1] += first[v]
    fill = first[:-1].copy()
    out_edges = np.empty(cnt, np.int64)
    for e in range(cnt):
        out_edges[fill[src[e]]] = e
        fill[src[e]] += 1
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
            nxt = -1
            for k in range(first[target], first[target + 1]):
                if not used[out_edges[k]]:
                    nxt = out_edges[k]; break
            if nxt < 0:
                return pts[:0], starts[:0]
            e = nxt
    starts[ncyc] = c
    return pts[:c], starts[:ncyc + 1]


class Shape:
    """A collision shape prepared for no-fit polygons: its rings (outline CCW, holes CW); the
    convex pieces of its filled outline (degenerate fallback) and its slabs are made on first
    need and follow the shape through `rotated`."""

    __slots__ = ("rings", "_pieces", "_slabs")

    def __init__(self, rings: list[Ring], slabs: list[Ring] | None = None):
        self.rings = [np.ascontiguousarray(r, dtype=np.float64) for r in rings]
        self._pieces: list[Ring] | None = None
        self._slabs = slabs

    @property
    def has_holes(self) -> bool:
        return len(self.rings) > 1

    @property
    def pieces(self) -> list[Ring]:
        if self._pieces is None:
            self._pieces = [np.ascontiguousarray(p) for p in convex_pieces(self.rings[0])]
        return self._pieces

    def slabs(self, scale: float) -> list["Shape"]:
        """The filled outline cut into hole-free pieces by parallel oblique lines, about
        SLAB_VERTICES vertices each (`scale` as for `region`)."""
        if self._slabs is None:
            outline = self.rings[0]
            count = min(MAX_SLABS, max(1, len(outline) // SLAB_VERTICES))
            self._slabs = [outline] if count == 1 else _cut_into_slabs(outline, count, scale)
        return [Shape([s]) for s in self._slabs]

    def rotated(self, degrees: float) -> "Shape":
        slabs = None if self._slabs is None else [rotate(s, degrees) for s in self._slabs]
        return Shape([rotate(r, degrees) for r in self.rings], slabs)


def _cut_into_slabs(outline: Ring, count: int, scale: float) -> list[Ring]:
    """Pieces of the simple polygon bounded by `outline` between `count - 1` parallel cuts at
    SLAB_DEGREES, placed at vertex quantiles so the slabs carry equal shares of the outline. The
    pieces of a simply connected polygon cut by a slab are simply connected (no holes); the
    oblique angle keeps the cut edges off the axis-parallel edges of CAD outlines, whose exact
    parallels would break the chaining of the convolution."""
    flat = rotate(outline, -SLAB_DEGREES)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    pad = 0.01 * float(np.max(hi - lo))
    cuts = [lo[0] - pad, *np.quantile(flat[:, 0], np.linspace(0.0, 1.0, count + 1)[1:-1]), hi[0] + pad]
    whole = region([flat], scale)
    pieces = []
    for x0, x1 in zip(cuts, cuts[1:]):
        band = np.array([[x0, lo[1] - pad], [x1, lo[1] - pad], [x1, hi[1] + pad], [x0, hi[1] + pad]])
        pieces += [rotate(p, SLAB_DEGREES) for p in region_rings(whole ^ region([band], scale), scale)]
    return [p for p in pieces if len(p) >= 3]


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


def _sum_region(a: Shape, b: Shape, scale: float) -> CrossSection:
    """A ⊕ (−fill B) = ∪ of the sums of one side's slabs with the other side. The union of a few
    small convolutions is much cheaper than that of one big one: most of Clipper's time goes to
    the self-crossings of the convolution, which grow with the product of its pieces' sizes.
    The longer outline is cut (A only when it has no holes, whose cycles need all of A)."""
    if not a.has_holes and len(a.rings[0]) >= len(b.rings[0]):
        parts = [region(_sum_cycles(p, b), scale) for p in a.slabs(scale)]
    else:
        parts = [region(_sum_cycles(a, q), scale) for q in b.slabs(scale)]
    return parts[0] if len(parts) == 1 else CrossSection.batch_boolean(parts, OpType.Add)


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
    Clipper2's working range (CLIPPER_RANGE per length scale)."""
    nfp = _sum_region(a, b, scale)
    if b.has_holes:
        # A may also sit inside a hole of B: NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
        nfp = nfp ^ _sum_region(b, a, scale).scale((-1.0, -1.0))
    return _true_pockets(region_rings(nfp, scale), a, b)
