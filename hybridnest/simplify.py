"""Conservative simplification: fewer vertices, and the shape only ever grows (DESIGN §4).

A dense outline (a full-resolution coastline, finely flattened CAD arcs) costs its no-fit
polygons in proportion to its vertices. `inflated` takes vertices away one at a time, each time
where it adds the least material, and only ever adds it, so the simplified rings contain the
true shape: collision shapes simplified after the grow by half the spacing still keep the true
outlines `spacing` apart. Three steps add material (rings with the material on their left:
outlines CCW, holes CW):

- a right turn (a notch) is cut off: its vertex goes, the triangle it spanned is filled;
- an edge between two left turns (a flat tip) is replaced by the point where its neighbouring
  edges, extended, meet: the triangle beyond the edge is filled;
- a hole is filled whole (growing an outline by the spacing closes narrow inlets into many
  tiny holes).

It stops at a vertex target, or before the added area passes `max_area_ratio` x the shape's
area; a step is taken only where its new edges stay within `max_distance` of the true shape (a
bound kept per edge, summed over the steps that moved it) and cross no other edge of any ring,
so the rings stay simple and apart. As jagua-rs's polygon simplification (sparrow's
`poly_simpl_tolerance`: the largest inflation allowed) does, it trades a bounded, local loss of
free space for speed; unlike a uniform grow after Douglas-Peucker it costs nothing where the
outline is coarse.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

from .arrangement import _orient
from .edge_grid import add_edge, edges_near, new_grid
from .geometry import Ring, signed_area
from .verify import _point_segment_d2

MIN_RING = 4   # a ring keeps at least this many vertices
_NOTCH, _TIP = 0, 1


@numba.njit(cache=True)
def _step(v, pts, nxt, prv, out):
    """The cheapest step at vertex v into out[v] = (area, kind, qx, qy); area inf where none."""
    a, n1 = prv[v], nxt[v]
    n2 = nxt[n1]
    px, py = pts[v, 0], pts[v, 1]
    turn = _orient(pts[a, 0], pts[a, 1], px, py, pts[n1, 0], pts[n1, 1])
    out[v, 0], out[v, 1] = math.inf, _NOTCH
    if turn < 0:
        out[v, 0] = -turn / 2
    elif _orient(px, py, pts[n1, 0], pts[n1, 1], pts[n2, 0], pts[n2, 1]) > 0:
        # edge v -> n1 between left turns: lines a -> v and n2 -> n1 meet at q beyond both ends
        d1x, d1y = px - pts[a, 0], py - pts[a, 1]
        d2x, d2y = pts[n1, 0] - pts[n2, 0], pts[n1, 1] - pts[n2, 1]
        denom = d1x * d2y - d1y * d2x
        if denom != 0:
            ex, ey = pts[n2, 0] - pts[a, 0], pts[n2, 1] - pts[a, 1]
            t, s = (ex * d2y - ey * d2x) / denom, (ex * d1y - ey * d1x) / denom
            qx, qy = pts[a, 0] + t * d1x, pts[a, 1] + t * d1y
            area = _orient(px, py, qx, qy, pts[n1, 0], pts[n1, 1]) / 2
            if t > 1 and s > 1 and area > 0:
                out[v, 0], out[v, 1], out[v, 2], out[v, 3] = area, _TIP, qx, qy


@numba.njit(cache=True)
def _skipped(u, skip):
    for w in skip:
        if u == w:
            return True
    return False


@numba.njit(cache=True)
def _crosses(ax, ay, bx, by, pts, nxt, alive, skip, grid):
    """Whether segment a-b crosses or touches an edge u -> nxt[u] of a live vertex u not in skip
    (those near it: `grid`, edge_grid)."""
    lox, hix, loy, hiy = min(ax, bx), max(ax, bx), min(ay, by), max(ay, by)
    frame, head, pool, _ = grid
    for u in edges_near(frame, head, pool, lox, loy, hix, hiy):
        if not alive[u] or _skipped(u, skip):
            continue
        w = nxt[u]
        cx, cy, dx, dy = pts[u, 0], pts[u, 1], pts[w, 0], pts[w, 1]
        if max(cx, dx) < lox or min(cx, dx) > hix or max(cy, dy) < loy or min(cy, dy) > hiy:
            continue
        d1, d2 = _orient(cx, cy, dx, dy, ax, ay), _orient(cx, cy, dx, dy, bx, by)
        d3, d4 = _orient(ax, ay, bx, by, cx, cy), _orient(ax, ay, bx, by, dx, dy)
        if d1 * d2 <= 0 and d3 * d4 <= 0:
            return True
    return False


@numba.njit(cache=True)
def _moved(u, pts, nxt, grid):
    """`grid` with edge u -> nxt[u] entered where it now lies."""
    frame, head, pool, used = grid
    pool, used = add_edge(u, pts, nxt, frame, head, pool, used)
    return frame, head, pool, used


@numba.njit(cache=True)
def _simplify(pts, nxt, prv, ring_of, area, max_vertices, budget, max_distance, min_ring):
    """The loop of `inflated` on rings as linked lists; edits pts, nxt, prv in place and returns
    which vertices are left."""
    n, rings = len(pts), len(area)
    alive = np.ones(n, np.bool_)
    blocked = np.zeros(n, np.bool_)
    hole_blocked = np.zeros(rings, np.bool_)
    dev = np.zeros(n)                                 # bound on edge v -> nxt[v]'s distance
    size = np.zeros(rings, np.int64)
    for v in range(n):
        size[ring_of[v]] += 1
    steps = np.empty((n, 4))
    # the cheapest step first (ties: the least vertex): a heap of (area, vertex), an entry
    # pushed whenever a vertex's step is worked out; stale ones are dropped when on top
    queue = [(math.inf, -1)]
    queue.pop()
    for v in range(n):
        _step(v, pts, nxt, prv, steps)
        if steps[v, 0] < math.inf:
            queue.append((steps[v, 0], v))
    heapq.heapify(queue)
    grid = new_grid(pts, nxt, alive)
    total = n
    while total > max_vertices:
        while queue:
            area_v, v = queue[0]
            if alive[v] and not blocked[v] and size[ring_of[v]] > min_ring and steps[v, 0] == area_v:
                break
            heapq.heappop(queue)
        best, bv, bh = (queue[0][0], queue[0][1], -1) if queue else (math.inf, -1, -1)
        for r in range(1, rings):
            if size[r] > 0 and not hole_blocked[r] and -area[r] < best:
                best, bv, bh = -area[r], -1, r
        if best > budget:
            break
        if bh >= 0:     # fill hole bh: its points lie within half its box's narrower side of its edges
            lox, loy, hix, hiy, far = math.inf, math.inf, -math.inf, -math.inf, 0.0
            for u in range(n):
                if alive[u] and ring_of[u] == bh:
                    lox, hix = min(lox, pts[u, 0]), max(hix, pts[u, 0])
                    loy, hiy = min(loy, pts[u, 1]), max(hiy, pts[u, 1])
                    far = max(far, dev[u])
            if min(hix - lox, hiy - loy) / 2 + far > max_distance:
                hole_blocked[bh] = True
                continue
            for u in range(n):
                if ring_of[u] == bh:
                    alive[u] = False
            total -= size[bh]
            size[bh] = 0
            budget -= best
            continue
        v = bv
        a, n1 = prv[v], nxt[v]
        if steps[v, 1] == _NOTCH:     # a -> n1 replaces a -> v -> n1
            h = 2 * best / max(math.hypot(pts[n1, 0] - pts[a, 0], pts[n1, 1] - pts[a, 1]), 1e-300)
            dev_a = max(dev[a], dev[v]) + h
            skip = np.array([prv[a], a, v, n1])
            if dev_a > max_distance or _crosses(pts[a, 0], pts[a, 1], pts[n1, 0], pts[n1, 1], pts, nxt, alive, skip,
                                                grid):
                blocked[v] = True
                continue
            nxt[a], prv[n1], dev[a], alive[v] = n1, a, dev_a, False
            grid = _moved(a, pts, nxt, grid)
        else:                         # a -> q -> n2 replaces a -> v -> n1 -> n2
            n2 = nxt[n1]
            qx, qy = steps[v, 2], steps[v, 3]
            dq = math.sqrt(_point_segment_d2(qx, qy, pts[v, 0], pts[v, 1], pts[n1, 0], pts[n1, 1])) + dev[v]
            dev_a, dev_q = max(dev[a], dq), max(dev[n1], dq)
            skip = np.array([prv[a], a, v, n1, n2])
            if (max(dev_a, dev_q) > max_distance
                    or _crosses(pts[a, 0], pts[a, 1], qx, qy, pts, nxt, alive, skip, grid)
                    or _crosses(qx, qy, pts[n2, 0], pts[n2, 1], pts, nxt, alive, skip, grid)):
                blocked[v] = True
                continue
            pts[v, 0], pts[v, 1] = qx, qy
            nxt[v], prv[n2], dev[a], dev[v], alive[n1] = n2, v, dev_a, dev_q, False
            grid = _moved(v, pts, nxt, _moved(a, pts, nxt, grid))   # a -> q and q -> n2
        r = ring_of[v]
        size[r] -= 1
        total -= 1
        area[r] += best
        budget -= best
        u = a                         # a keeps its place in both kinds of step
        for _ in range(3):
            u = prv[u]
        for _ in range(7):            # the steps whose vertices changed
            _step(u, pts, nxt, prv, steps)
            blocked[u] = False
            if steps[u, 0] < math.inf:
                heapq.heappush(queue, (steps[u, 0], u))
            u = nxt[u]
    return alive


def inflated(rings: list[Ring], max_vertices: int, max_area_ratio: float, max_distance: float) -> list[Ring]:
    """`rings` (an outline CCW, then holes CW) simplified by adding material only, cheapest step
    first, until they have at most `max_vertices` in all or the next step would pass
    `max_area_ratio` x the shape's area added in all; no step strays more than `max_distance`
    from the input shape, which the result contains."""
    pts = np.concatenate([np.asarray(r, dtype=float) for r in rings])
    sizes = np.array([len(r) for r in rings])
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    ring_of = np.repeat(np.arange(len(rings)), sizes)
    idx = np.arange(len(pts))
    nxt = np.where(idx + 1 == starts[ring_of] + sizes[ring_of], starts[ring_of], idx + 1)
    prv = np.where(idx == starts[ring_of], starts[ring_of] + sizes[ring_of] - 1, idx - 1)
    area = np.array([signed_area(pts[s:s + z]) for s, z in zip(starts, sizes)])
    alive = _simplify(pts, nxt, prv, ring_of, area, max_vertices, max_area_ratio * area.sum(), max_distance, MIN_RING)
    out = []
    for k in range(len(rings)):
        start = next((int(v) for v in range(starts[k], starts[k] + sizes[k]) if alive[v]), None)
        if start is None:
            continue
        ring, v = [start], int(nxt[start])
        while v != start:
            ring.append(v)
            v = int(nxt[v])
        out.append(pts[ring])
    return out
