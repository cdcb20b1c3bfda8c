"""No-fit polygons of non-convex polygons with holes (DESIGN §4).

NFP(A, B) = A ⊕ (−B): the translations of B's reference point (its input origin) at which B
overlaps A. Its boundary is where B touches A; its holes are pockets where B fits inside a hole
of A without touching.

Method (measured the fastest route here, scripts/bench_engine.py): the reduced convolution of
A's rings with −B (every edge of one ring at each convex vertex of the other whose turn sweeps
the edge's direction) and the faces of its arrangement, in numba (hybridnest/arrangement.py):
the unbounded face's boundary is the outline, and bounded faces whose edges all run against
their segments are pockets once one collision test says B is free there. ~2x faster than the
exact route it replaced, which stays as the fallback for the rare float arrangements that fail
their Euler check (exactly symmetric pairs, such as an outline against itself turned 180°): the
full convolution (Guibas, Ramshaw & Stolfi; backwards at reflex vertices) chained into closed
cycles whose positive-winding region is the sum, extracted by Clipper2's union (via manifold3d)
with the longer outline first cut into slabs (the union's cost grows with the convolution's
self-crossings, the sum distributes over union); inputs whose cycles cannot be chained convolve
with convex pieces of B instead. Holes of the moving polygon are handled by symmetry:
NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import shapely
from manifold3d import CrossSection, OpType

from .constants import MAX_SLABS, POCKET_AREA, SLAB_DEGREES, SLAB_VERTICES
from .arrangement import boundary_cycles, grouped, interior_point
from .decompose import convex_pieces
from .geometry import Ring, _segments_cross, packed_rings, region, region_rings, rotate, signed_area
from .verify import _in_material, _in_ring, pair_problem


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
def convolution_segments(P, Q, forward_only):
    """Segments of the full convolution of two closed rings as node pairs src -> dst (node
    i*m + j is P[i] + Q[j]): every edge of one ring at each vertex of the other whose turn sweeps
    the edge's direction, backwards at right turns. `forward_only` keeps the left turns (the
    convex vertices of a ring with its material on the left): the reduced convolution."""
    n, m = P.shape[0], Q.shape[0]
    tp, tq = _directions(P), _directions(Q)
    order_p, order_q = np.argsort(tp), np.argsort(tq)
    sp, sq = tp[order_p], tq[order_q]
    # at most one segment of each kind per (i, j)
    src = np.empty(2 * n * m, np.int64)
    dst = np.empty(2 * n * m, np.int64)
    cnt = 0
    for kind in range(2):       # 0: edges of P at the vertices of Q; 1: edges of Q at those of P
        dirs, other_sorted, other_order = (tq, sp, order_p) if kind == 0 else (tp, sq, order_q)
        for v in range(dirs.shape[0]):
            turn = _turn(dirs[v - 1], dirs[v])
            if turn == 0 or (forward_only and turn < 0):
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
    return src[:cnt], dst[:cnt]


@numba.njit(inline="always")
def _xorshift(state):
    state ^= state << np.uint64(13)
    state ^= state >> np.uint64(7)
    return state ^ (state << np.uint64(17))


@numba.njit(cache=True)
def convolution_crossings(P, Q, samples):
    """About how many pairs of the reduced convolution's segments of rings P and Q cross: the
    share of `samples` pairs drawn that cross, times all pairs. A no-fit polygon's time follows
    its arrangement's size, and so this count, more than the vertices (a gear against itself:
    every tooth's edges cross every other tooth's). The draws are a fixed sequence (xorshift),
    so collision shapes do not depend on a seed."""
    src, dst = convolution_segments(P, Q, True)
    n, m = src.shape[0], Q.shape[0]
    if n < 2:
        return 0.0
    state = np.uint64(88172645463325252)
    hits = 0
    for _ in range(samples):
        state = _xorshift(state)
        i = np.int64(state % np.uint64(n))
        state = _xorshift(state)
        j = np.int64(state % np.uint64(n))
        a, b, c, d = src[i], dst[i], src[j], dst[j]
        if i != j and _segments_cross(P[a // m, 0] + Q[a % m, 0], P[a // m, 1] + Q[a % m, 1],
                                      P[b // m, 0] + Q[b % m, 0], P[b // m, 1] + Q[b % m, 1],
                                      P[c // m, 0] + Q[c % m, 0], P[c // m, 1] + Q[c % m, 1],
                                      P[d // m, 0] + Q[d % m, 0], P[d // m, 1] + Q[d % m, 1]):
            hits += 1
    return hits / samples * n * (n - 1) / 2


@numba.njit(cache=True)
def convolution(P, Q):
    """Full convolution of two closed rings; returns (points, cycle_starts) or an empty start
    array when the segments could not be chained."""
    n, m = P.shape[0], Q.shape[0]
    src, dst = convolution_segments(P, Q, False)
    cnt = src.shape[0]
    first, out_edges = grouped(src, n * m)   # out-edges of every node (nodes are dense)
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


@numba.njit(cache=True)
def _node_points(P, Q, src, dst, first_id):
    """The nodes of a convolution's segments as points, renumbered densely from `first_id`."""
    m = Q.shape[0]
    index = np.full(P.shape[0] * m, -1, np.int64)
    xy = np.empty((2 * src.shape[0], 2))
    ends = np.empty((src.shape[0], 2), np.int64)
    c = 0
    for k in range(src.shape[0]):
        for side in range(2):
            v = src[k] if side == 0 else dst[k]
            if index[v] < 0:
                index[v] = c
                xy[c, 0] = P[v // m, 0] + Q[v % m, 0]
                xy[c, 1] = P[v // m, 1] + Q[v % m, 1]
                c += 1
            ends[k, side] = first_id + index[v]
    return xy[:c], ends


@numba.njit(cache=True)
def _overlaps(a_pts, a_starts, b, x, y, first):
    """Whether B + (x, y) overlaps A's material (A: rings packed as a_pts[a_starts[r]:...],
    outline first; B: a filled outline), for (x, y) off every contact (inside a face of the
    arrangement), where neither boundary touches the other. Nearly always some vertex of B lies
    in A: returns (overlap, that vertex), trying B's vertices from `first` on."""
    m, nr = b.shape[0], a_starts.shape[0] - 1
    for k in range(m):
        j = (first + k) % m
        if _in_material(b[j, 0] + x, b[j, 1] + y, a_pts, a_starts, 0.0, 0.0, False):
            return True, j
    for i in range(a_pts.shape[0]):
        if _in_ring(a_pts[i, 0], a_pts[i, 1], b, 0, m, x, y, False):
            return True, first
    for r in range(nr):
        s, e = a_starts[r], a_starts[r + 1]
        for i in range(s, e):
            i2 = i + 1 if i + 1 < e else s
            for j in range(m):
                j2 = (j + 1) % m
                if _segments_cross(a_pts[i, 0], a_pts[i, 1], a_pts[i2, 0], a_pts[i2, 1],
                                   b[j, 0] + x, b[j, 1] + y, b[j2, 0] + x, b[j2, 1] + y):
                    return True, first
    return False, first


def _sum_rings(a: Shape, b: Shape) -> list[Ring] | None:
    """A ⊕ (−fill B) as rings (outline CCW, pockets CW) from the faces of the reduced
    convolution's arrangement (hybridnest/arrangement.py); None when the float arrangement
    fails its checks."""
    neg_b = np.ascontiguousarray(-b.rings[0])
    points, ends = [], []
    count = 0
    for ring in a.rings:
        src, dst = convolution_segments(ring, neg_b, True)
        xy, e = _node_points(ring, neg_b, src, dst, count)
        points.append(xy)
        ends.append(e)
        count += len(xy)
    xy, e = np.concatenate(points), np.concatenate(ends)
    pts, starts, area, against, ok = boundary_cycles(xy, np.ascontiguousarray(e[:, 0]), np.ascontiguousarray(e[:, 1]))
    if not ok or len(area) == 0:
        return None
    outer = int(np.argmin(area))
    # Brunn-Minkowski: |A ⊕ −B| >= (sqrt|A| + sqrt|B|)^2. A float arrangement that missed a
    # crossing can pass the Euler check with its unbounded face leaking inside (an outline
    # traced there and back, of almost no area: trousers' pieces 0 and 16)
    least = (math.sqrt(sum(a.areas)) + math.sqrt(b.areas[0])) ** 2
    if -area[outer] < least * (1 - 1e-6):
        return None
    rings = [pts[starts[outer]:starts[outer + 1]][::-1]]
    a_pts, a_starts = packed_rings(a.rings)
    for c in _pockets(pts, starts, area, against, POCKET_AREA * -area[outer], a_pts, a_starts, b.rings[0]):
        rings.append(pts[starts[c]:starts[c + 1]][::-1])
    return rings


@numba.njit(cache=True)
def _pockets(pts, starts, area, against, least, a_pts, a_starts, b):
    """The candidate faces (bounded, every edge against its segment, area above `least`) where B
    is free."""
    keep = []
    hit = 0     # neighbouring faces overlap at the same vertex of B: try it first
    for c in range(area.shape[0]):
        if against[c] and area[c] > least:
            x, y = interior_point(pts[starts[c]:starts[c + 1]])
            overlap, hit = _overlaps(a_pts, a_starts, b, x, y, hit)
            if not overlap:
                keep.append(c)
    return keep


class Shape:
    """A collision shape prepared for no-fit polygons: its rings (outline CCW, holes CW); the
    convex pieces of its filled outline (degenerate fallback) and its slabs are made on first
    need and follow the shape through `rotated`, as its rings' signed areas do (read by every
    no-fit polygon: numpy's rolls and dots took a tenth of a P8 worker's time)."""

    __slots__ = ("rings", "_pieces", "_slabs", "_areas")

    def __init__(self, rings: list[Ring], slabs: list[Ring] | None = None, areas: list[float] | None = None):
        self.rings = [np.ascontiguousarray(r, dtype=np.float64) for r in rings]
        self._pieces: list[Ring] | None = None
        self._slabs = slabs
        self._areas = areas

    @property
    def areas(self) -> list[float]:
        """The rings' signed areas (outline positive, holes negative), as at first need."""
        if self._areas is None:
            self._areas = [signed_area(r) for r in self.rings]
        return self._areas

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
        return Shape([rotate(r, degrees) for r in self.rings], slabs, self.areas)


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


def no_fit_polygon(a: Shape, b: Shape, scale: float, clipper_route: bool = False) -> list[Ring]:
    """NFP(A fixed, B moving) as rings: outlines CCW, pocket holes CW. `scale` maps lengths to
    Clipper2's working range (CLIPPER_RANGE per length scale). `clipper_route` skips the
    arrangement and takes the exact fallback route (for benchmarks and tests)."""
    rings = None if clipper_route else _sum_rings(a, b)
    if rings is not None and not b.has_holes:
        return rings
    nfp = region(rings, scale) if rings is not None else _sum_region(a, b, scale)
    if b.has_holes:
        # A may also sit inside a hole of B: NFP(A, B) = N(A, fill B) ∩ −N(B, fill A).
        back = None if clipper_route else _sum_rings(b, a)
        back = region(back, scale) if back is not None else _sum_region(b, a, scale)
        nfp = nfp ^ back.scale((-1.0, -1.0))
    return _true_pockets(region_rings(nfp, scale), a, b)
